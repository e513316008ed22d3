#!/usr/bin/env bash
# Builds the unit tests with sanitizers and runs them:
#  - AddressSanitizer + UndefinedBehaviorSanitizer: the whole suite (build-asan/);
#  - ThreadSanitizer: the concurrency tests (build-tsan/).
# Any report fails the run. OpenCV itself is Debian's, not instrumented: races and
# overflows inside it are out of reach, calls into it are checked.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/deps.sh"
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
common=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DRECOG3D_BUILD_PERF=OFF -DRECOG3D_BUILD_SAMPLES=OFF "${launcher[@]}")

build() { # dir flags
  cmake -S "$root" -B "$root/$1" "${common[@]}" -DCMAKE_CXX_FLAGS="$2" >/dev/null
  cmake --build "$root/$1" --target opencv_test_recog3d -j"$(nproc)"
}

build build-asan "-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
# LeakSanitizer's stop-the-world tracer itself sometimes crashes at process exit
# ("Tracer caught signal 11", google/sanitizers#1353): not a leak report, and the
# tests have passed by then. Only that exact case is run once more; a leak report,
# a sanitizer error or a failed test fails at once.
asan_log="$root/build-asan/asan-test.log"
for attempt in 1 2; do
  rc=0
  ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1" \
  UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
    "$root/build-asan/bin/opencv_test_recog3d" 2>&1 | tee "$asan_log" || rc=$?
  [ "$rc" = 0 ] && break
  if [ "$attempt" = 1 ] && grep -q "^Tracer caught signal" "$asan_log" &&
     grep -q "LeakSanitizer has encountered a fatal error" "$asan_log" &&
     grep -q "^\[  PASSED  \]" "$asan_log" && ! grep -qE "^\[  FAILED  \]|ERROR: (Address|LeakSanitizer: detected|UndefinedBehavior)|runtime error:" "$asan_log"; then
    echo "sanitize.sh: LeakSanitizer's tracer crashed after all tests passed; running the suite once more" >&2
    continue
  fi
  exit "$rc"
done

build build-tsan "-fsanitize=thread -fno-omit-frame-pointer"
# A filter that matches nothing would pass: the run must have run every listed test.
tsan_filter='*concurrent*'
tsan_expected="$("$root/build-tsan/bin/opencv_test_recog3d" --gtest_filter="$tsan_filter" --gtest_list_tests | grep -c '^  ')"
[ "$tsan_expected" -ge 3 ] || { echo "sanitize.sh: the filter $tsan_filter selects $tsan_expected tests" >&2; exit 1; }
tsan_log="$root/build-tsan/tsan-test.log"
# FAISS (Debian's static build, not instrumented) searches on OpenMP threads, whose libgomp
# barriers ThreadSanitizer cannot see: one OpenMP thread, so that only recog3d's own threads
# (the test's, calling into FAISS at once) are checked.
RECOG3D_TEST_OPENCV_THREADS=0 OMP_NUM_THREADS=1 \
TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$root/scripts/tsan.supp" \
  "$root/build-tsan/bin/opencv_test_recog3d" --gtest_filter="$tsan_filter" 2>&1 | tee "$tsan_log"
grep -q "^\[  PASSED  \] $tsan_expected tests\?\.$" "$tsan_log" ||
  { echo "sanitize.sh: ThreadSanitizer run did not pass all $tsan_expected tests" >&2; exit 1; }
