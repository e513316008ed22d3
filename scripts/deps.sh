#!/usr/bin/env bash
# Installs the Debian packages recog3d needs, only when something is missing.
set -euo pipefail
packages=(build-essential cmake pkg-config ccache libopencv-dev opencv-doc libeigen3-dev
          libgtest-dev libbenchmark-dev libceres-dev libopengv-dev libfaiss-dev dpkg-dev xz-utils zlib1g-dev libpng-dev
          libjpeg-dev python3 python3-dev python3-numpy pybind11-dev python3-opencv doxygen texlive-binaries)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "recog3d: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
