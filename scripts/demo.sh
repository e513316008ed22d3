#!/usr/bin/env bash
# The main job: recognise box.png in box_in_scene.png (opencv-doc sample images),
# print the detection and write the annotated image and JSON to out/.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/build.sh"
data=/usr/share/doc/opencv-doc/examples/data
mkdir -p "$root/out"
"$root/build/bin/example_recog3d_recognize" --out="$root/out" --json="$root/out/detections.json" \
  "$data/box.png" "$data/box_in_scene.png"
