# Shared by the ctest scripts of the samples.
# recog3d_tool_test_setup(<file>...): fails unless BIN, DATA and WORK are set, and ends the
# calling script with "SKIP:" (which ctest reports as skipped) when one of the files is
# missing from DATA (opencv-doc not installed); with RECOG3D_REQUIRE_TEST_DATA set in the
# environment (scripts/test.sh, CI) a missing file fails instead.
macro(recog3d_tool_test_setup)
  foreach(v BIN DATA WORK)
    if(NOT DEFINED ${v})
      message(FATAL_ERROR "${v} is not set")
    endif()
  endforeach()
  foreach(f ${ARGN})
    if(NOT EXISTS "${DATA}/${f}")
      if(DEFINED ENV{RECOG3D_REQUIRE_TEST_DATA} AND NOT "$ENV{RECOG3D_REQUIRE_TEST_DATA}" STREQUAL "0")
        message(FATAL_ERROR "${DATA}/${f} missing, and RECOG3D_REQUIRE_TEST_DATA is set (the setup installs it)")
      endif()
      message("SKIP: ${DATA}/${f} missing (install opencv-doc)")
      return()
    endif()
  endforeach()
endmacro()
