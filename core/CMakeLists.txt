# artrack_core: camera model, poses, absolute orientation, POSIT, planar pose, NPL, OI, metrics,
# synthetic problems. Depends on Eigen only: no OpenCV, no GL, no files.
add_library(artrack_core
  src/camera.cpp
  src/pose.cpp
  src/pose_covariance.cpp
  src/absolute_orientation.cpp
  src/metrics.cpp
  src/pose_result.cpp
  src/posit.cpp
  src/planar.cpp
  src/npl.cpp
  src/npl_sensitivity.cpp
  src/nll.cpp
  src/correspondence.cpp
  src/planar_correspondence.cpp
  src/symmetry.cpp
  src/oi.cpp
  src/reprojection.cpp
  src/solve.cpp
  src/synthetic.cpp)
add_library(artrack::core ALIAS artrack_core)
target_include_directories(artrack_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                               $<INSTALL_INTERFACE:include>)
target_link_libraries(artrack_core PUBLIC Eigen3::Eigen PRIVATE artrack_warnings)
target_compile_features(artrack_core PUBLIC cxx_std_20)
