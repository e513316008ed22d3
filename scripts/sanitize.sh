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
ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1" \
UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
  "$root/build-asan/bin/opencv_test_recog3d"

build build-tsan "-fsanitize=thread -fno-omit-frame-pointer"
RECOG3D_TEST_OPENCV_THREADS=0 \
TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$root/scripts/tsan.supp" \
  "$root/build-tsan/bin/opencv_test_recog3d" --gtest_filter='*concurrent*'
