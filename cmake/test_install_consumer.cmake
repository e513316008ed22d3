# Installs the built module into a scratch prefix, then builds and runs the program in
# cmake/install_consumer against it twice: with find_package(recog3d), and through
# pkg-config as a Makefile user would.
set(prefix "${BUILD_DIR}/install-test/prefix")
set(consumer_build "${BUILD_DIR}/install-test/consumer")
file(REMOVE_RECURSE "${BUILD_DIR}/install-test")

# Runs a command; a non-zero exit fails the test with `what`.
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed: ${rc}")
  endif()
endfunction()

run("install" ${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${prefix}")
run("consumer configure" ${CMAKE_COMMAND} -S "${SOURCE_DIR}/cmake/install_consumer" -B "${consumer_build}"
    "-DCMAKE_PREFIX_PATH=${prefix}")
run("consumer build" ${CMAKE_COMMAND} --build "${consumer_build}")
run("consumer run" "${consumer_build}/consumer")

find_program(PKG_CONFIG pkg-config)
find_program(CXX_COMPILER NAMES c++ g++)
if(PKG_CONFIG AND CXX_COMPILER)
  set(ENV{PKG_CONFIG_PATH} "${prefix}/lib/pkgconfig:${prefix}/lib/x86_64-linux-gnu/pkgconfig:$ENV{PKG_CONFIG_PATH}")
  execute_process(COMMAND ${PKG_CONFIG} --cflags --libs recog3d OUTPUT_VARIABLE flags RESULT_VARIABLE rc
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "pkg-config --cflags --libs recog3d failed: ${rc}")
  endif()
  separate_arguments(flags UNIX_COMMAND "${flags}")
  run("pkg-config consumer build" ${CXX_COMPILER} -std=c++17 "${SOURCE_DIR}/cmake/install_consumer/consumer.cpp"
      ${flags} "-Wl,-rpath,${prefix}/lib" "-Wl,-rpath,${prefix}/lib/x86_64-linux-gnu"
      -o "${consumer_build}/consumer_pkgconfig")
  run("pkg-config consumer run" "${consumer_build}/consumer_pkgconfig")
endif()

# The Python module, where the install put it (PYTHON: its interpreter, when it was built),
# found through its RUNPATH to the installed library, not the build tree's.
if(PYTHON)
  file(GLOB_RECURSE module "${prefix}/recog3d.*.so")
  list(FILTER module INCLUDE REGEX "/dist-packages/")
  if(NOT module)
    message(FATAL_ERROR "the Python module was not installed under ${prefix}/.../dist-packages")
  endif()
  get_filename_component(dist "${module}" DIRECTORY)
  run("python import" ${CMAKE_COMMAND} -E env "PYTHONPATH=${dist}" ${PYTHON} -c
      "import recog3d, sys; sys.exit(0 if recog3d.__file__.startswith('${prefix}') else 1)")
endif()
