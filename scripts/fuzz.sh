#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan+UBSan) and runs each for a bounded time
# from its seed corpus in fuzz/corpus/ (copied: the repository's corpus is not
# changed). Any crash, sanitizer report, timeout or out-of-memory fails the run;
# the reproducer is left in build-fuzz/findings/.
#   bash scripts/fuzz.sh [seconds per target, default 60]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
seconds="${1:-60}"
bash "$root/scripts/deps.sh"
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$root" -B "$root/build-fuzz" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
  -DRECOG3D_BUILD_FUZZERS=ON -DRECOG3D_BUILD_TESTS=OFF -DRECOG3D_BUILD_PERF=OFF -DRECOG3D_BUILD_SAMPLES=OFF \
  "${launcher[@]}" >/dev/null
cmake --build "$root/build-fuzz" -j"$(nproc)"
findings="$root/build-fuzz/findings"
mkdir -p "$findings"
status=0
for target in model_load verifier two_plane; do
  work="$root/build-fuzz/corpus/$target"
  rm -rf "$work" && mkdir -p "$work"
  cp "$root/fuzz/corpus/$target"/* "$work/"
  echo "== fuzz_$target for ${seconds}s" >&2
  log="$root/build-fuzz/fuzz_$target.log"
  if ! UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" ASAN_OPTIONS="detect_leaks=1" \
       "$root/build-fuzz/bin/fuzz_$target" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 \
       -artifact_prefix="$findings/$target-" -print_final_stats=1 "$work" >"$log" 2>&1; then
    echo "fuzz_$target: FINDING (see $log and $findings)" >&2
    tail -40 "$log" >&2
    status=1
  fi
  # Executions and coverage of the run, for the record.
  grep -E "^#[0-9]+.*(DONE|INITED)" "$log" | tail -2 >&2 || true
  grep -E "stat::number_of_executed_units|stat::peak_rss_mb" "$log" >&2 || true
done
exit $status
