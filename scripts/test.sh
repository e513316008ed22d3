#!/usr/bin/env bash
# Builds recog3d standalone and runs every test (unit tests and the install/consumer test).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/build.sh"
cd "$root/build"
ctest --output-on-failure
