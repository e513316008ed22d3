# Optional backends: pose refinement of TwoPlaneEpipolarConsistency (src/pose_*.cpp) and
# the FAISS indexes of ViewDatabase (src/faiss_index.cpp). Each is used when its option is
# on and the library is found (Debian: libceres-dev, libopengv-dev, libfaiss-dev); the
# module builds and works without them.
option(RECOG3D_WITH_CERES "Pose refinement with Ceres when it is found" ON)
option(RECOG3D_WITH_OPENGV "Pose refinement with OpenGV when it is found" ON)
option(RECOG3D_WITH_FAISS "ViewDatabase indexes from FAISS when it is found" ON)

function(recog3d_add_backends target)
  set(backends "")
  if(RECOG3D_WITH_CERES)
    find_package(Ceres QUIET)
    if(Ceres_FOUND)
      target_link_libraries(${target} PRIVATE Ceres::ceres)
      target_compile_definitions(${target} PRIVATE HAVE_CERES)
      list(APPEND backends "Ceres ${Ceres_VERSION}")
    endif()
  endif()
  if(RECOG3D_WITH_OPENGV)
    find_package(opengv QUIET)
    find_package(Eigen3 QUIET NO_MODULE)
    if(opengv_FOUND AND TARGET Eigen3::Eigen)
      target_link_libraries(${target} PRIVATE opengv Eigen3::Eigen)
      target_compile_definitions(${target} PRIVATE HAVE_OPENGV)
      list(APPEND backends "OpenGV")
    endif()
  endif()
  if(RECOG3D_WITH_FAISS)
    # Debian's faiss config names OpenMP::OpenMP_CXX without finding it.
    find_package(OpenMP QUIET)
    if(TARGET OpenMP::OpenMP_CXX)
      find_package(faiss QUIET)
    endif()
    if(faiss_FOUND)
      # Debian ships FAISS as a static, position-independent archive: it ends up inside the module.
      # OpenMP here too: the module limits FAISS's OpenMP threads per search (src/faiss_index.cpp).
      target_link_libraries(${target} PRIVATE faiss OpenMP::OpenMP_CXX)
      target_compile_definitions(${target} PRIVATE HAVE_FAISS)
      list(APPEND backends "FAISS ${faiss_VERSION}")
    endif()
  endif()
  # C++17 whatever is found: the view database's lock (std::shared_mutex) needs it, and so do
  # Ceres 2.1's headers (C++14); an OpenCV 4.6 source build would otherwise compile C++11.
  set_target_properties(${target} PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
  if(backends)
    string(REPLACE ";" ", " backends "${backends}")
    message(STATUS "recog3d: optional backends: ${backends}")
  else()
    message(STATUS "recog3d: optional backends: none")
  endif()
endfunction()
