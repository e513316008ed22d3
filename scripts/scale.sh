#!/usr/bin/env bash
# Scale runs: each recognition dev set on its own views, then with distractor views added
# (seeded 200-400 px crops of COCO photos and of other sets' images, never of the measured
# set: scripts/make_distractors.py), one example_recog3d_evaluate run each, under
# /usr/bin/time for the peak memory. Writes doc/scale.md; outputs go to out/scale/.
#   bash scripts/scale.sh              # 1000 and 10000 distractors
#   bash scripts/scale.sh 1000         # the sizes given
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
data="${RECOG3D_DATA:-$root/../shared/data}"
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(1000 10000)
bash "$root/scripts/build.sh" >/dev/null
out="$root/out/scale"
mkdir -p "$out"
for set in grocery-dev scenes3d-dev; do
  for n in 0 "${sizes[@]}"; do
    echo "== $set + $n distractors" >&2
    extra=()
    if [ "$n" -gt 0 ]; then
      views="$root/out/distractors/$set-$n"
      [ -f "$views/views.csv" ] || /usr/bin/python3 "$root/scripts/make_distractors.py" --data="$data" --set="$set" \
        --count="$n" --out="$views" 2>/dev/null
      extra=(--distractors="$views/views.csv")
    fi
    /usr/bin/time -v "$root/build/bin/example_recog3d_evaluate" --dataset="$data/recognition/$set" \
      --out="$out/$set-$n" "${extra[@]}" >"$out/$set-$n.log" 2>"$out/$set-$n.err"
  done
done
/usr/bin/python3 "$root/scripts/scale_table.py" "$out" "$root/doc/scale.md" "${sizes[@]}"
echo "wrote $root/doc/scale.md" >&2
