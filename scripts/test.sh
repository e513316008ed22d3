#!/usr/bin/env bash
# Builds recog3d standalone and runs every test (unit tests and the install/consumer test).
set -euo pipefail
# The setup installs every test input (opencv-doc's images): here a test that would skip
# for want of one fails instead (test_precomp.hpp, test/tools/common.cmake).
export RECOG3D_REQUIRE_TEST_DATA=1
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/build.sh"
cd "$root/build"
ctest --output-on-failure
