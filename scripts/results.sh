#!/usr/bin/env bash
# Runs both evaluation tools on every set in ../shared/data (or $RECOG3D_DATA) and
# writes doc/results.md (and the README's results table) from their summaries,
# doc/images/roc_<set>.png, and the samples' pictures (scripts/tutorial_images.sh). Outputs of the runs go to out/results/.
#   bash scripts/results.sh            # all sets
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
data="${RECOG3D_DATA:-$root/../shared/data}"
out="$root/out/results"
bash "$root/scripts/build.sh" >/dev/null
bin="$root/build/bin"
[ -d "$data" ] || { echo "no dataset folder at $data (set RECOG3D_DATA)" >&2; exit 1; }
mkdir -p "$out"
for set in "$data"/recognition/*/; do
  name="$(basename "$set")"
  echo "== recognition/$name" >&2
  "$bin/example_recog3d_evaluate" --dataset="$set" --out="$out/recognition/$name"
  cp "$out/recognition/$name/roc.png" "$root/doc/images/roc_$name.png"
  cp "$out/recognition/$name/reliability.png" "$root/doc/images/reliability_$name.png"
  # The object-level ratio test (HoughRecognizer::setAmbiguityRatio, off by default) at 0.8.
  "$bin/example_recog3d_evaluate" --dataset="$set" --out="$out/ambiguity/$name" --ambiguity-ratio=0.8 \
    --methods=lowe,homography,homography3d,combined
  # The training-side ratio test (ViewDatabase::setDistinctiveness, off by default) at 0.8.
  "$bin/example_recog3d_evaluate" --dataset="$set" --out="$out/distinctiveness/$name" --distinctiveness=0.8
  # No second-plane search (TwoPlaneEpipolarConsistency::setSecondPlaneSearch(false)).
  "$bin/example_recog3d_evaluate" --dataset="$set" --out="$out/no_second_plane/$name" --second-plane=0 \
    --methods=lowe,homography3d,combined,opencv_magsac
done
for set in "$data"/geometry/*/; do
  name="$(basename "$set")"
  echo "== geometry/$name" >&2
  "$bin/example_recog3d_evaluate_geometry" --dataset="$set" --out="$out/geometry/$name"
done
python3 "$root/scripts/results_table.py" "$out" "$root/doc/results.md"
echo "wrote $root/doc/results.md" >&2
# The README's and the tutorial's pictures from the samples (the two planes of verify_pair).
bash "$root/scripts/tutorial_images.sh"
