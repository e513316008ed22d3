#!/usr/bin/env bash
# Runs the perf suite (opencv_perf_recog3d, Google Benchmark) and writes doc/perf.md:
# ratios of recog3d to every peer on the same inputs, measured in this one run.
#   bash scripts/perf.sh [extra benchmark flags, e.g. --benchmark_filter=Verify]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/build.sh" >/dev/null
mkdir -p "$root/out"
"$root/build/bin/opencv_perf_recog3d" --benchmark_format=console --benchmark_out_format=json \
  --benchmark_out="$root/out/perf.json" "$@"
python3 "$root/scripts/perf_table.py" "$root/out/perf.json" "$root/doc/perf.md"
echo "wrote $root/doc/perf.md" >&2
