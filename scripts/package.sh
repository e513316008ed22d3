#!/usr/bin/env bash
# Builds the Debian package with cpack, installs it with dpkg, builds and runs the
# consumer in cmake/install_consumer against the installed package (CMake
# find_package and pkg-config, from the system paths alone) and imports the Python
# module, then removes it again.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/build.sh"
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
(cd "$root/build" && cpack -G DEB -B "$work/pkg" >/dev/null)
deb="$(ls "$work"/pkg/librecog3d-dev_*.deb)"
echo "package: $(basename "$deb")"
dpkg-deb --info "$deb" | grep -E "Package|Version|Depends"
if dpkg-query -W -f='${Status}' librecog3d-dev 2>/dev/null | grep -q "install ok installed"; then
  echo "librecog3d-dev is already installed; remove it first" >&2
  exit 1
fi
$SUDO dpkg -i "$deb"
trap '$SUDO dpkg -P librecog3d-dev >/dev/null; rm -rf "$work"' EXIT
dpkg -L librecog3d-dev | grep -E "libopencv_recog3d|recog3dConfig.cmake|recog3d.pc|opencv2/recog3d.hpp"
cmake -S "$root/cmake/install_consumer" -B "$work/consumer" >/dev/null
cmake --build "$work/consumer" >/dev/null
"$work/consumer/consumer"
c++ -std=c++17 "$root/cmake/install_consumer/consumer.cpp" $(pkg-config --cflags --libs recog3d) -o "$work/consumer_pc"
"$work/consumer_pc"
example_recog3d_verify_pair /usr/share/doc/opencv-doc/examples/data/box.png \
  /usr/share/doc/opencv-doc/examples/data/box_in_scene.png | grep "H1 inliers"
# The Python module, from the system's dist-packages alone, beside Debian's cv2.
dpkg -L librecog3d-dev | grep -E "dist-packages/recog3d\."
(cd "$work" && /usr/bin/python3 -c "
import cv2, recog3d
D = '/usr/share/doc/opencv-doc/examples/data/'
rec = recog3d.HoughRecognizer.create()
rec.addView(cv2.imread(D + 'box.png', cv2.IMREAD_GRAYSCALE), 'box')
rec.train()
print('python:', rec.recognize(cv2.imread(D + 'box_in_scene.png'))[0])")
echo "package test: passed"
