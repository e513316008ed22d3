# The Python module `recog3d` (pybind11) for the system's python3, beside its cv2 (Debian's
# python3-opencv): built when pybind11 is found, installed into that interpreter's
# dist-packages by `cmake --install` and by the Debian package.
option(RECOG3D_WITH_PYTHON "Build the Python module recog3d (needs pybind11-dev)" ON)
if(NOT RECOG3D_WITH_PYTHON)
  return()
endif()
# Debian's interpreter, where python3-numpy and python3-opencv are; -DPython_EXECUTABLE picks another.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "recog3d: Python module off (install pybind11-dev)")
  return()
endif()
message(STATUS "recog3d: Python module for ${Python_EXECUTABLE} (${Python_VERSION})")

# NO_EXTRAS: no link-time optimisation (a serial LTO step on every build, for a thin binding layer).
pybind11_add_module(recog3d_python NO_EXTRAS recog3d_module.cpp)
target_link_libraries(recog3d_python PRIVATE opencv_recog3d)
set_target_properties(recog3d_python PROPERTIES OUTPUT_NAME recog3d
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
# dist-packages under /usr/local (cmake --install) and under /usr (the Debian package) alike.
set(RECOG3D_PYTHON_INSTALL_DIR "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where the Python module is installed, relative to the prefix")
file(RELATIVE_PATH recog3d_python_to_lib "/prefix/${RECOG3D_PYTHON_INSTALL_DIR}" "/prefix/${CMAKE_INSTALL_LIBDIR}")
set_target_properties(recog3d_python PROPERTIES INSTALL_RPATH "$ORIGIN/${recog3d_python_to_lib}")
install(TARGETS recog3d_python LIBRARY DESTINATION ${RECOG3D_PYTHON_INSTALL_DIR})
set(RECOG3D_PYTHON_EXECUTABLE ${Python_EXECUTABLE} PARENT_SCOPE)
set(RECOG3D_PYTHON_DEB_DEPENDS ", python3 (>= ${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}), python3-numpy"
    PARENT_SCOPE)

if(RECOG3D_BUILD_TESTS)
  add_test(NAME python_module
           COMMAND ${Python_EXECUTABLE} -m unittest discover -v -s ${CMAKE_CURRENT_SOURCE_DIR}/test -p "test_*.py")
  set(recog3d_python_test_env "PYTHONPATH=${CMAKE_BINARY_DIR}/python" "RECOG3D_BIN=${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
      "RECOG3D_README=${CMAKE_SOURCE_DIR}/README.md")
  set_tests_properties(python_module PROPERTIES ENVIRONMENT "${recog3d_python_test_env}")
endif()
