#!/usr/bin/env bash
# Builds recog3d as an extra module of Debian's OpenCV 4.6 source package and runs
# opencv_test_recog3d and opencv_perf_recog3d there (against opencv_ts), then builds the Python bindings and
# runs misc/python/test, then OpenCV's documentation with the module's pages. The source comes from apt-get
# source through a private sources list: /etc/apt is never touched. Work happens
# in a fixed folder so that ccache hits across runs.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
work="${RECOG3D_OPENCV_WORK:-/var/tmp/recog3d-opencv}"
mkdir -p "$work/apt/lists/partial" "$work/src"
cat > "$work/apt/sources.list" <<LIST
deb-src [signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] http://deb.debian.org/debian bookworm main
LIST
apt_opts=(-o "Dir::Etc::SourceList=$work/apt/sources.list" -o "Dir::Etc::SourceParts=/dev/null"
          -o "Dir::State::Lists=$work/apt/lists")
if ! ls "$work/src"/opencv_4.6.0*.orig.tar.xz >/dev/null 2>&1; then
  apt-get "${apt_opts[@]}" update -qq
  (cd "$work/src" && apt-get "${apt_opts[@]}" source --download-only opencv)
fi
srcdir="$work/opencv-4.6.0"
if [ ! -f "$srcdir/CMakeLists.txt" ]; then
  tar -xf "$work/src"/opencv_4.6.0+dfsg.orig.tar.xz -C "$work"
fi
export CCACHE_DIR="${CCACHE_DIR:-/var/tmp/recog3d-ccache}"
export CCACHE_BASEDIR="$work"
cmake -S "$srcdir" -B "$work/build" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache \
  -DBUILD_LIST=core,imgproc,imgcodecs,features2d,flann,calib3d,ts,python_bindings_generator,python3,python_tests,recog3d \
  -DOPENCV_EXTRA_MODULES_PATH="$root/modules" \
  -DBUILD_TESTS=ON -DBUILD_PERF_TESTS=ON -DBUILD_DOCS=ON -DBUILD_EXAMPLES=OFF -DBUILD_opencv_apps=OFF \
  -DBUILD_opencv_python3=ON -DPYTHON3_EXECUTABLE=/usr/bin/python3 -DBUILD_JAVA=OFF -DWITH_IPP=OFF -DWITH_ADE=OFF -DWITH_PROTOBUF=OFF \
  -DWITH_FFMPEG=OFF -DWITH_GSTREAMER=OFF -DWITH_GTK=OFF -DWITH_QT=OFF -DWITH_OPENCL=OFF \
  -DWITH_V4L=OFF -DWITH_1394=OFF -DWITH_OPENEXR=OFF -DWITH_WEBP=OFF -DWITH_TIFF=OFF -DWITH_JASPER=OFF \
  -DWITH_OPENJPEG=OFF -DWITH_EIGEN=OFF -DWITH_LAPACK=OFF -DOPENCV_GENERATE_PKGCONFIG=OFF \
  -DWITH_QUIRC=OFF -DWITH_ITT=OFF -DBUILD_ZLIB=OFF -DBUILD_PNG=OFF -DBUILD_JPEG=OFF -DWITH_IMGCODEC_HDR=OFF \
  -DWITH_IMGCODEC_SUNRASTER=OFF -DWITH_IMGCODEC_PXM=OFF -DWITH_IMGCODEC_PFM=OFF -DPYTHON2_EXECUTABLE= -DBUILD_opencv_python2=OFF >"$work/configure.log"
grep -q "recog3d" "$work/build/CMakeCache.txt"
cmake --build "$work/build" --target opencv_test_recog3d opencv_perf_recog3d -j"$(nproc)"
"$work/build/bin/opencv_test_recog3d"
# The OpenCV-style perf tests (perf/opencv), a few samples each: they must run and hold
# their quality checks; the timings are in their output.
"$work/build/bin/opencv_perf_recog3d" --perf_force_samples=3 --perf_min_samples=3
# The Python bindings (cv2 with recog3d), tested with OpenCV's own Python test runner,
# which finds misc/python/test of every wrapped module through opencv_python_tests.cfg.
cmake --build "$work/build" --target opencv_python3 -j"$(nproc)"
(cd "$work/build" && OPENCV_PYTEST_FILTER=test_recog3d PYTHONPATH="$work/build/python_loader" \
   LD_LIBRARY_PATH="$work/build/lib" /usr/bin/python3 "$srcdir/modules/python/test/test.py" --repo "$srcdir" -v) \
  2>&1 | tee "$work/python-test.log"
# A run that finds no test, or skips one, passes unittest: neither may pass here.
py_ran="$(sed -n 's/^Ran \([0-9]*\) tests\? in .*/\1/p' "$work/python-test.log")"
py_defined="$(grep -c '^    def test_' "$root/misc/python/test/test_recog3d.py")"
if [ "${py_ran:-0}" != "$py_defined" ] || ! grep -qx "OK" "$work/python-test.log"; then
  echo "Python tests: ran ${py_ran:-0} of $py_defined, or not all passed (skips count as failures)" >&2
  exit 1
fi
# OpenCV's own documentation build (target doxygen) with the module in it: no Doxygen
# warning may point into this repository, and the module's pages must be there.
# BSTINPUTS/BIBINPUTS: Debian's bibtex without texlive-base has no search path.
BSTINPUTS=.: BIBINPUTS=.: cmake --build "$work/build" --target doxygen >"$work/doxygen.log" 2>&1
if grep "warning" "$work/doxygen.log" | grep -F "$root/"; then
  echo "Doxygen warnings in recog3d (above)" >&2
  exit 1
fi
html="$work/build/doc/doxygen/html"
for page in group__recog3d.html tutorial_recog3d.html classcv_1_1HoughRecognizer.html \
            classcv_1_1HomographyHoughVerifier.html classcv_1_1TwoPlaneEpipolarConsistency.html; do
  [ -n "$(find "$html" -name "$page")" ] || { echo "OpenCV docs: $page missing" >&2; exit 1; }
done
grep -qi "enforcing 3d constraints" "$(find "$html" -name citelist.html)" || { echo "OpenCV docs: recog3d.bib not cited" >&2; exit 1; }
echo "OpenCV docs: recog3d pages built without warnings"
