# OpenCV's module scan looks one level below OPENCV_EXTRA_MODULES_PATH; this
# forwards <repo>/modules/recog3d to the module at the repository root.
include("${CMAKE_CURRENT_LIST_DIR}/../../CMakeLists.txt")
# The scan (first pass) records this folder as the module's location; point it at the
# root, where include/, src/, test/ and misc/python/ are, so that the second pass and
# the Python generator and test runner (<location>/misc/python) all find them.
if(OPENCV_INITIAL_PASS)
  get_filename_component(recog3d_root "${CMAKE_CURRENT_LIST_DIR}/../.." ABSOLUTE)
  set(OPENCV_MODULE_opencv_recog3d_LOCATION "${recog3d_root}" CACHE INTERNAL "Location of opencv_recog3d module sources")
endif()
