%YAML:1.
 m:e
 :