# Benchmarks print accuracy and speed together, beside OpenCV's solvePnP measured on the same
# seeded problems in the same run, so that a figure of ours always has its peer's beside it.
# Not timed tests: run them by hand.
find_package(OpenCV 4 REQUIRED COMPONENTS core calib3d)
add_executable(pose_bench pose_bench.cpp)
target_link_libraries(pose_bench PRIVATE artrack::core opencv_core opencv_calib3d artrack_warnings)
# A smoke run with few trials keeps the benchmark building and running (no timing asserted).
add_test(NAME pose_bench_smoke COMMAND pose_bench --trials 3 --repeats 1)

# Throughput of the overlay pipeline beside a plain OpenCV loop.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc videoio calib3d)
add_executable(overlay_bench overlay_bench.cpp)
target_link_libraries(overlay_bench PRIVATE artrack_commands artrack::detect opencv_videoio opencv_calib3d
                      opencv_imgproc artrack_warnings)
target_compile_definitions(overlay_bench PRIVATE ARTRACK_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# ViSP's cube recording: our corner_object tracker beside ViSP's own model-based edge tracker
# (Debian libvisp-mbt-dev), built only where ViSP's headers and libraries are installed.
find_path(VISP_MBT_INCLUDE_DIR visp3/mbt/vpMbEdgeTracker.h
          HINTS /usr/include/${CMAKE_LIBRARY_ARCHITECTURE})
set(visp_modules mbt me vision visual_features klt io core)
set(VISP_LIBRARIES "")
foreach(m ${visp_modules})
  find_library(VISP_${m}_LIBRARY visp_${m})
  list(APPEND VISP_LIBRARIES ${VISP_${m}_LIBRARY})
endforeach()
if(VISP_MBT_INCLUDE_DIR AND VISP_mbt_LIBRARY AND VISP_core_LIBRARY)
  add_executable(cube_bench cube_bench.cpp visp_peer.cpp)
  # ViSP 3.5's headers are C++17 only (and include OpenCV's highgui): that file alone is built
  # as C++17 (the later -std wins), with ViSP's headers as system headers.
  set_source_files_properties(visp_peer.cpp PROPERTIES COMPILE_OPTIONS "-std=c++17")
  target_include_directories(cube_bench SYSTEM PRIVATE ${VISP_MBT_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(cube_bench PRIVATE artrack_commands artrack::detect ${VISP_LIBRARIES}
                        opencv_imgproc opencv_imgcodecs)
  target_compile_definitions(cube_bench PRIVATE ARTRACK_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  target_include_directories(cube_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  # The rendered sequences (tests/common/rendered_objects.hpp): our tracker and ViSP's generic
  # (moving-edge) tracker from the same first pose.
  add_executable(object_bench object_bench.cpp visp_peer.cpp)
  target_include_directories(object_bench SYSTEM PRIVATE ${VISP_MBT_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(object_bench PRIVATE artrack::track artrack_rendered_objects ${VISP_LIBRARIES})
  target_include_directories(object_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(object_bench PRIVATE opencv_imgcodecs opencv_imgproc)
  # The generated mode (tests/common/object_scenes.hpp), two short sequences: it runs and
  # exits 0 (no figure asserted).
  add_test(NAME object_bench_generated_smoke COMMAND object_bench --seed 7 --count 2 --frames 10)
  # The dot targets of its library (two 5-dot plates), tracked by their blobs.
  add_test(NAME object_bench_generated_dots_smoke
           COMMAND object_bench --seed 5 --count 2 --frames 10 --library dots)
  # ViSP's die (cube/ recording): artrack's pip tracker beside ViSP's edge tracker.
  add_executable(die_bench die_bench.cpp visp_peer.cpp)
  target_include_directories(die_bench SYSTEM PRIVATE ${VISP_MBT_INCLUDE_DIR} ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(die_bench PRIVATE artrack_pipeline artrack::detect ${VISP_LIBRARIES}
                        opencv_imgproc opencv_imgcodecs)
  target_compile_definitions(die_bench PRIVATE ARTRACK_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  target_include_directories(die_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  message(STATUS "cube_bench: ViSP found (${VISP_mbt_LIBRARY})")
else()
  message(STATUS "cube_bench: ViSP (libvisp-mbt-dev) not found, not built")
endif()

# The evidence confidence of right and wrong poses on the rendered sequences (setting
# TrackingOptions::min_confidence from data).
add_executable(evidence_study evidence_study.cpp)
target_link_libraries(evidence_study PRIVATE artrack::track artrack_rendered_objects artrack_warnings)
target_include_directories(evidence_study PRIVATE ${PROJECT_SOURCE_DIR}/tests)

# Rendered dot targets among spurious spots (tests/common/dot_scenes.hpp), with exact truth.
add_executable(dots_bench dots_bench.cpp)
target_link_libraries(dots_bench PRIVATE artrack_dot_scenes artrack_warnings)
add_test(NAME dots_bench_smoke COMMAND dots_bench --seed 7 --count 4)

# ViSP's mire-2 recording: our corner_object tracker on five bright blobs beside ViSP's vpDot2
# tracking of the dots with vpPose (Debian libvisp-blob-dev, libvisp-vision-dev).
find_path(VISP_BLOB_INCLUDE_DIR visp3/blob/vpDot2.h HINTS /usr/include/${CMAKE_LIBRARY_ARCHITECTURE})
find_path(VISP_VISION_INCLUDE_DIR visp3/vision/vpPose.h
          HINTS /usr/include/${CMAKE_LIBRARY_ARCHITECTURE})
find_library(VISP_blob_LIBRARY visp_blob)
find_library(VISP_vision_LIBRARY visp_vision)
find_library(VISP_core_LIBRARY visp_core)
if(VISP_BLOB_INCLUDE_DIR AND VISP_VISION_INCLUDE_DIR AND VISP_blob_LIBRARY AND VISP_vision_LIBRARY
   AND VISP_core_LIBRARY)
  add_executable(mire2_bench mire2_bench.cpp visp_dots_peer.cpp)
  # As visp_peer.cpp: ViSP 3.5's headers are C++17 only.
  set_source_files_properties(visp_dots_peer.cpp PROPERTIES COMPILE_OPTIONS "-std=c++17")
  target_include_directories(mire2_bench SYSTEM PRIVATE ${VISP_BLOB_INCLUDE_DIR}
                             ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(mire2_bench PRIVATE artrack_commands artrack::detect ${VISP_blob_LIBRARY}
                        ${VISP_vision_LIBRARY} ${VISP_core_LIBRARY} opencv_imgproc opencv_imgcodecs)
  target_compile_definitions(mire2_bench PRIVATE ARTRACK_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  # The first 40 frames, once: keeps the benchmark building and running (exit 77, skipped, where
  # the recording is not installed).
  add_test(NAME mire2_bench_smoke COMMAND mire2_bench --count 40 --repeats 1)
  set_tests_properties(mire2_bench_smoke PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)
  message(STATUS "mire2_bench: ViSP found (${VISP_blob_LIBRARY})")
else()
  message(STATUS "mire2_bench: ViSP (libvisp-blob-dev, libvisp-vision-dev) not found, not built")
endif()

# The distortion warp and compositing beside cv::remap with float maps over the whole frame.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)
add_executable(warp_bench warp_bench.cpp)
target_link_libraries(warp_bench PRIVATE artrack::render opencv_imgproc artrack_warnings)
add_test(NAME warp_bench_smoke COMMAND warp_bench --frames 2)

# Guided tag detection against the whole-frame scan on rendered occluder clips (a board uncovered
# tag by tag, camera shake): renders the clips, runs `artrack overlay` on each twice.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc videoio)
add_executable(occluder_bench occluder_bench.cpp)
target_link_libraries(occluder_bench PRIVATE artrack::detect opencv_imgproc opencv_videoio artrack_warnings)
target_include_directories(occluder_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)

# ViSP's die (cube/ recording, Debian visp-images-data): its pips measured from the images on
# the edge track's poses (data/README.md, docs/FINDINGS.md).
add_executable(die_measure die_measure.cpp)
target_link_libraries(die_measure PRIVATE artrack_pipeline artrack::track artrack::detect opencv_imgcodecs
                      artrack_warnings)
target_compile_definitions(die_measure PRIVATE ARTRACK_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
target_include_directories(die_measure PRIVATE ${PROJECT_SOURCE_DIR}/tests)

# The planar solver with and without its reprojection-error step against OpenCV's ITERATIVE on
# ViSP's rendered tags (its own corner files) and on seeded synthetic planar problems.
find_package(OpenCV 4 REQUIRED COMPONENTS core calib3d)
add_executable(planar_bench planar_bench.cpp)
target_link_libraries(planar_bench PRIVATE artrack::core artrack::detect opencv_core opencv_calib3d
                      artrack_warnings)
add_test(NAME planar_bench_smoke COMMAND planar_bench visp synthetic --seed 1 --count 5)

# The pose filter on seeded clips with cuts, shake, jerks and occlusion (tests/common/jump_clips.hpp).
add_executable(smooth_bench smooth_bench.cpp)
target_link_libraries(smooth_bench PRIVATE artrack::track artrack_warnings)
target_include_directories(smooth_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
add_test(NAME smooth_bench_smoke COMMAND smooth_bench --seed 1 --count 1)
