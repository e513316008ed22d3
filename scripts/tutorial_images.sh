#!/usr/bin/env bash
# Regenerates the pictures of doc/tutorial.markdown (doc/images/) with the samples, on
# the opencv-doc images.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/build.sh"
data=/usr/share/doc/opencv-doc/examples/data
bin="$root/build/bin"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$root/doc/images"
"$bin/example_recog3d_recognize" --method=homography --out="$tmp" "$data/box.png" "$data/box_in_scene.png"
cp "$tmp/box_in_scene_0.png" "$root/doc/images/box_in_scene.png"
"$bin/example_recog3d_verify_pair" --focal=605 --refine=ceres --out="$root/doc/images/leuven_two_planes.jpg" \
  "$data/leuvenA.jpg" "$data/leuvenB.jpg"
