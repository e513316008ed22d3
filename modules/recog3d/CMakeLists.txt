# OpenCV's module scan looks one level below OPENCV_EXTRA_MODULES_PATH; this
# forwards <repo>/modules/recog3d to the module at the repository root.
include("${CMAKE_CURRENT_LIST_DIR}/../../CMakeLists.txt")
