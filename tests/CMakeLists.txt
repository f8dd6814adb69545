find_package(GTest REQUIRED)
include(GoogleTest)

# The tests' folders (::testing::TempDir(): fresh_dir, the small-disk mounts) lie in this build
# tree, not in /tmp: the same suite run from another checkout at the same time used the same
# /tmp folders, removing and remounting them under a running test.
set(ARTRACK_TEST_TMPDIR "${CMAKE_BINARY_DIR}/test_tmp/")
file(MAKE_DIRECTORY "${ARTRACK_TEST_TMPDIR}")
set(ARTRACK_TEST_ENV "TEST_TMPDIR=${ARTRACK_TEST_TMPDIR}")

# Unit tests of core/: solvers against the papers' claims over seeded trials.
add_executable(core_tests
  core/geometry_test.cpp
  core/posit_test.cpp
  core/planar_test.cpp
  core/reprojection_test.cpp
  core/npl_test.cpp
  core/oi_test.cpp
  core/nll_test.cpp
  core/npl_sensitivity_test.cpp
  core/correspondence_test.cpp
  core/planar_correspondence_test.cpp
  core/solve_test.cpp
  core/pose_covariance_test.cpp)
target_link_libraries(core_tests PRIVATE artrack::core GTest::gtest_main artrack_warnings)
target_include_directories(core_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
gtest_discover_tests(core_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${ARTRACK_TEST_ENV}")

# render/: GL against the pinhole model (real OSMesa context).
add_executable(render_tests render/projection_test.cpp render/matrices_test.cpp)
target_link_libraries(render_tests PRIVATE artrack::render GTest::gtest_main artrack_warnings)
gtest_discover_tests(render_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${ARTRACK_TEST_ENV}")

# detect/: corner conventions on the bundled sample, real chessboard photos, sources, files.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
add_executable(detect_tests detect/detect_test.cpp detect/edges_test.cpp detect/model_file_test.cpp
                            detect/tag_guide_test.cpp detect/pixel_convention_test.cpp
                            detect/family_benchmark_test.cpp detect/blobs_test.cpp
                            detect/guided_corners_test.cpp)
target_link_libraries(detect_tests PRIVATE artrack::detect opencv_imgcodecs opencv_calib3d opencv_videoio
                      GTest::gtest_main artrack_warnings)
target_compile_definitions(detect_tests PRIVATE ARTRACK_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
target_include_directories(detect_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
gtest_discover_tests(detect_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${ARTRACK_TEST_ENV}")

# detect + render + core together, without the CLI.
add_executable(integration_tests integration/tag_object_test.cpp)
target_link_libraries(integration_tests PRIVATE artrack::detect artrack::render opencv_imgproc
                      GTest::gtest_main artrack_warnings)
gtest_discover_tests(integration_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${ARTRACK_TEST_ENV}")

# Rendered sequences with known poses of unlabeled objects (tests/common/rendered_objects.hpp),
# for the tracker's tests and benchmark.
# object_scenes.cpp: the generated sequences (tests/common/object_scenes.hpp), on background
# photos read where Debian installs them, and the project's data/opencv_left.
add_library(artrack_rendered_objects STATIC common/rendered_objects.cpp common/object_scenes.cpp)
target_compile_definitions(artrack_rendered_objects PRIVATE
                           ARTRACK_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
target_link_libraries(artrack_rendered_objects PUBLIC artrack::detect artrack::render artrack_dot_scenes opencv_imgproc
                      opencv_imgcodecs
                      PRIVATE artrack_warnings)
target_include_directories(artrack_rendered_objects PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# Rendered dot targets with exact ground truth (tests/common/dot_scenes.hpp), tracked from their
# blobs: for the tracker's tests and dots_bench.
add_library(artrack_dot_scenes STATIC common/dot_scenes.cpp)
target_link_libraries(artrack_dot_scenes PUBLIC artrack::track opencv_imgproc PRIVATE artrack_warnings)
target_include_directories(artrack_dot_scenes PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# The tracking library: the object tracker on rendered sequences with known poses.
add_executable(track_tests track/object_tracker_test.cpp track/pose_stage_test.cpp
                           track/pose_filter_test.cpp track/dot_target_test.cpp
                           track/object_scenes_test.cpp track/texture_points_test.cpp
                           track/keyframe_test.cpp track/die_test.cpp)
target_link_libraries(track_tests PRIVATE artrack::track artrack::render artrack_rendered_objects
                      artrack_dot_scenes opencv_imgproc GTest::gtest_main artrack_warnings)
target_include_directories(track_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
gtest_discover_tests(track_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${ARTRACK_TEST_ENV}")

# End-to-end tests of the CLI: they run the real executable.
add_executable(app_tests app/solve_cli_test.cpp app/overlay_cli_test.cpp app/regress_cli_test.cpp
                         app/reliability_test.cpp app/pipeline_parts_test.cpp app/visp_die_test.cpp)
target_link_libraries(app_tests PRIVATE artrack_commands opencv_videoio opencv_imgcodecs opencv_imgproc GTest::gtest_main
                      artrack_warnings)
target_compile_options(app_tests PRIVATE -Wno-restrict)  # GCC 12 false positive in std::string +
target_compile_definitions(app_tests PRIVATE ARTRACK_EXECUTABLE="$<TARGET_FILE:artrack>"
                                             ARTRACK_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                             ARTRACK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(app_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(app_tests artrack)
gtest_discover_tests(app_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${ARTRACK_TEST_ENV}")

# The include layering (docs/DESIGN.md), on the sources.
add_test(NAME include_layering
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/layering_test.sh ${PROJECT_SOURCE_DIR})
# ... and that it fails, naming the file, on each kind of include that runs back up or sideways.
add_test(NAME include_layering_catches_bad_includes
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/layering_selftest.sh ${PROJECT_SOURCE_DIR})

# Functions over about 120 lines say why they stay whole (docs/DESIGN.md, Conventions).
add_test(NAME long_functions_say_why
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/long_functions.py ${PROJECT_SOURCE_DIR})
add_test(NAME long_functions_selftest
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/long_functions.py --selftest)

# scripts/report.py (Debian's matplotlib through /usr/bin/python3) on real timing reports.
add_test(NAME report_script
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/report_test.sh $<TARGET_FILE:artrack>
                 ${PROJECT_SOURCE_DIR})

if(ARTRACK_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

# The Python module against the CLI (Debian's pytest on the system interpreter).
if(ARTRACK_BUILD_PYTHON)
  add_test(NAME python_module
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_module PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;ARTRACK_EXECUTABLE=$<TARGET_FILE:artrack>;ARTRACK_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    TIMEOUT 900)
endif()

# The installed package used from outside: find_package(artrack), pkg-config, Python, the CLI.
add_test(NAME installed_package_consumer
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(installed_package_consumer PROPERTIES TIMEOUT 600)
