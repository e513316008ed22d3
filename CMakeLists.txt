# recog3d: Lowe-style SIFT recognition with homography and two-plane 3D checks.
#
# Two modes share this file:
#  - inside an OpenCV source build (-DOPENCV_EXTRA_MODULES_PATH=<repo> or
#    <repo>/modules), where OpenCV's module macros exist;
#  - standalone, against an installed OpenCV (Debian's 4.6), GoogleTest and
#    Google Benchmark.
if(COMMAND ocv_add_module)
  set(the_description "Object and scene recognition with 3D constraints")
  ocv_add_module(recog3d opencv_core opencv_imgproc opencv_features2d opencv_flann opencv_calib3d
                 OPTIONAL opencv_xfeatures2d WRAP python)
  # modules/recog3d/CMakeLists.txt includes this file; the sources stay at the root.
  set(OPENCV_MODULE_${the_module}_LOCATION "${CMAKE_CURRENT_LIST_DIR}" CACHE INTERNAL "Location of ${the_module} module sources")
  ocv_glob_module_sources()
  ocv_module_include_directories()
  ocv_create_module()
  include("${CMAKE_CURRENT_LIST_DIR}/cmake/backends.cmake")
  recog3d_add_backends(${the_module})
  ocv_add_accuracy_tests()
  # OpenCV-style perf tests (opencv_ts); perf/*.cpp at the top are the Google Benchmark suite.
  file(GLOB recog3d_opencv_perf "${CMAKE_CURRENT_LIST_DIR}/perf/opencv/*.cpp" "${CMAKE_CURRENT_LIST_DIR}/perf/opencv/*.hpp")
  ocv_add_perf_tests(FILES Src ${recog3d_opencv_perf})
  ocv_add_samples(opencv_imgcodecs opencv_videoio opencv_highgui)
  return()
endif()

cmake_minimum_required(VERSION 3.16)
project(recog3d VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/lib")
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/lib")

option(RECOG3D_BUILD_TESTS "Build opencv_test_recog3d" ON)
option(RECOG3D_BUILD_PERF "Build opencv_perf_recog3d (Google Benchmark)" ON)
option(RECOG3D_BUILD_SAMPLES "Build example_recog3d_* programs" ON)

find_package(OpenCV 4.2 REQUIRED COMPONENTS core imgproc features2d flann calib3d imgcodecs)

include(GNUInstallDirs)
file(GLOB RECOG3D_HEADERS CONFIGURE_DEPENDS include/opencv2/recog3d/*.hpp)
file(GLOB RECOG3D_SOURCES CONFIGURE_DEPENDS src/*.cpp)

add_library(opencv_recog3d SHARED ${RECOG3D_SOURCES})
target_include_directories(opencv_recog3d
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/opencv4>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(opencv_recog3d PUBLIC ${OpenCV_LIBS})
target_include_directories(opencv_recog3d PUBLIC ${OpenCV_INCLUDE_DIRS})
set_target_properties(opencv_recog3d PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
                      CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_compile_definitions(opencv_recog3d PRIVATE CVAPI_EXPORTS)
target_compile_options(opencv_recog3d PRIVATE -Wall -Wextra)

message(STATUS "recog3d: OpenCV ${OpenCV_VERSION}")
include(cmake/backends.cmake)
recog3d_add_backends(opencv_recog3d)

option(RECOG3D_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (clang; instruments the library with ASan+UBSan)" OFF)
if(RECOG3D_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "RECOG3D_BUILD_FUZZERS needs clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  set(RECOG3D_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_compile_options(opencv_recog3d PRIVATE ${RECOG3D_SANITIZERS} -fsanitize=fuzzer-no-link)
  target_link_options(opencv_recog3d PRIVATE -fsanitize=address,undefined)
  file(GLOB RECOG3D_FUZZ_SOURCES CONFIGURE_DEPENDS fuzz/fuzz_*.cpp)
  foreach(source ${RECOG3D_FUZZ_SOURCES})
    get_filename_component(name "${source}" NAME_WE)
    add_executable(${name} "${source}")
    target_compile_options(${name} PRIVATE ${RECOG3D_SANITIZERS} -fsanitize=fuzzer)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(${name} PRIVATE opencv_recog3d)
  endforeach()
  add_executable(fuzz_make_seeds fuzz/make_seeds.cpp)
  target_compile_options(fuzz_make_seeds PRIVATE ${RECOG3D_SANITIZERS})
  target_link_options(fuzz_make_seeds PRIVATE -fsanitize=address,undefined)
  target_link_libraries(fuzz_make_seeds PRIVATE opencv_recog3d)
endif()

if(RECOG3D_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  file(GLOB RECOG3D_TEST_SOURCES CONFIGURE_DEPENDS test/*.cpp)
  add_executable(opencv_test_recog3d ${RECOG3D_TEST_SOURCES})
  target_compile_definitions(opencv_test_recog3d PRIVATE RECOG3D_STANDALONE_TESTS)
  target_include_directories(opencv_test_recog3d PRIVATE test)
  target_link_libraries(opencv_test_recog3d PRIVATE opencv_recog3d GTest::gtest)
  add_test(NAME opencv_test_recog3d COMMAND opencv_test_recog3d)
endif()

add_subdirectory(python)

if(RECOG3D_BUILD_TESTS)
  add_test(NAME install_consumer
           COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR} -DBUILD_DIR=${CMAKE_BINARY_DIR}
                   -DPYTHON=${RECOG3D_PYTHON_EXECUTABLE}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/test_install_consumer.cmake)
endif()

if(RECOG3D_BUILD_PERF)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    file(GLOB RECOG3D_PERF_SOURCES CONFIGURE_DEPENDS perf/*.cpp)
    if(RECOG3D_PERF_SOURCES)
      add_executable(opencv_perf_recog3d ${RECOG3D_PERF_SOURCES})
      target_link_libraries(opencv_perf_recog3d PRIVATE opencv_recog3d benchmark::benchmark)
    endif()
  endif()
endif()

if(RECOG3D_BUILD_SAMPLES)
  # samples/: short programs on the public API; tools/: the evaluation tools behind doc/results.md.
  file(GLOB RECOG3D_SAMPLE_SOURCES CONFIGURE_DEPENDS samples/*.cpp tools/*.cpp)
  foreach(source ${RECOG3D_SAMPLE_SOURCES})
    get_filename_component(name "${source}" NAME_WE)
    add_executable(example_recog3d_${name} "${source}")
    target_link_libraries(example_recog3d_${name} PRIVATE opencv_recog3d)
    install(TARGETS example_recog3d_${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endforeach()
  # The video loop reads frames and may show them in a window.
  target_link_libraries(example_recog3d_video PRIVATE opencv_videoio opencv_highgui)
  if(RECOG3D_BUILD_TESTS)
    set(RECOG3D_DOC_DATA "/usr/share/doc/opencv-doc/examples/data")
    if(DEFINED ENV{RECOG3D_TEST_DATA})
      set(RECOG3D_DOC_DATA "$ENV{RECOG3D_TEST_DATA}")
    endif()
    add_test(NAME evaluation_tools
             COMMAND ${CMAKE_COMMAND} -DBIN=${CMAKE_RUNTIME_OUTPUT_DIRECTORY} -DDATA=${RECOG3D_DOC_DATA}
                     -DWORK=${CMAKE_BINARY_DIR}/evaluation_tools_test
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/test/tools/test_evaluation_tools.cmake)
    add_test(NAME samples
             COMMAND ${CMAKE_COMMAND} -DBIN=${CMAKE_RUNTIME_OUTPUT_DIRECTORY} -DDATA=${RECOG3D_DOC_DATA}
                     -DWORK=${CMAKE_BINARY_DIR}/samples_test -P ${CMAKE_CURRENT_SOURCE_DIR}/test/tools/test_samples.cmake)
    set_tests_properties(evaluation_tools samples PROPERTIES SKIP_REGULAR_EXPRESSION "SKIP:")
  endif()
endif()

# Documentation: Doxygen over the public headers and doc/tutorial.markdown, with the
# citations of doc/recog3d.bib. The ctest 'docs' builds it and fails on any warning
# (an undocumented public member among them). BSTINPUTS/BIBINPUTS: Debian's bibtex
# without texlive-base has no search path of its own; doxygen's style and the
# bibliography are in its working folder.
find_package(Doxygen QUIET)
if(DOXYGEN_FOUND)
  set(RECOG3D_SOURCE "${CMAKE_CURRENT_SOURCE_DIR}")
  set(RECOG3D_DOC_OUT "${CMAKE_BINARY_DIR}/doc")
  configure_file(doc/Doxyfile.in ${CMAKE_BINARY_DIR}/doc/Doxyfile @ONLY)
  add_custom_target(recog3d_docs
    COMMAND ${CMAKE_COMMAND} -E env BSTINPUTS=.: BIBINPUTS=.: ${DOXYGEN_EXECUTABLE} ${CMAKE_BINARY_DIR}/doc/Doxyfile
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/doc
    COMMENT "Doxygen: ${CMAKE_BINARY_DIR}/doc/html/index.html")
  if(RECOG3D_BUILD_TESTS)
    add_test(NAME docs
             COMMAND ${CMAKE_COMMAND} -DDOXYGEN=${DOXYGEN_EXECUTABLE} -DDOXYFILE=${CMAKE_BINARY_DIR}/doc/Doxyfile
                     -DOUT=${CMAKE_BINARY_DIR}/doc -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_docs.cmake)
  endif()
endif()

include(CMakePackageConfigHelpers)
install(TARGETS opencv_recog3d EXPORT recog3dTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES include/opencv2/recog3d.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/opencv4/opencv2)
install(FILES ${RECOG3D_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/opencv4/opencv2/recog3d)
install(EXPORT recog3dTargets FILE recog3dTargets.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/recog3d)
configure_package_config_file(cmake/recog3dConfig.cmake.in ${CMAKE_BINARY_DIR}/recog3dConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/recog3d)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/recog3dConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_BINARY_DIR}/recog3dConfig.cmake ${CMAKE_BINARY_DIR}/recog3dConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/recog3d)
# pkg-config, relocatable: the prefix is found relative to the installed .pc file.
file(RELATIVE_PATH RECOG3D_PC_TO_PREFIX "/prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/prefix")
string(REGEX REPLACE "/$" "" RECOG3D_PC_TO_PREFIX "${RECOG3D_PC_TO_PREFIX}")
configure_file(cmake/recog3d.pc.in ${CMAKE_BINARY_DIR}/recog3d.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/recog3d.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# Debian package (cpack -G DEB in the build folder): library, headers, CMake package,
# pkg-config file, the example_recog3d_* programs and the Python module, installed under /usr. The run-time
# dependencies come from dpkg-shlibdeps; libopencv-dev is needed by the headers and by
# find_package(recog3d). scripts/package.sh builds, installs and tests it.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME librecog3d-dev)
set(CPACK_PACKAGE_VENDOR "recog3d")
set(CPACK_PACKAGE_CONTACT "recog3d developers <recog3d@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Object and scene recognition with 3D constraints, an OpenCV module")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libopencv-dev (>= 4.2)${RECOG3D_PYTHON_DEB_DEPENDS}")
include(CPack)
