# Benchmarks print accuracy and speed together, beside OpenCV's solvePnP measured on the same
# seeded problems in the same run (STYLE.md 8). Not timed tests: run them by hand.
find_package(OpenCV 4 REQUIRED COMPONENTS core calib3d)
add_executable(pose_bench pose_bench.cpp)
target_link_libraries(pose_bench PRIVATE artrack::core opencv_core opencv_calib3d artrack_warnings)
# A smoke run with few trials keeps the benchmark building and running (no timing asserted).
add_test(NAME pose_bench_smoke COMMAND pose_bench --trials 3 --repeats 1)

# Throughput of the overlay pipeline beside a plain OpenCV loop.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc videoio calib3d)
add_executable(overlay_bench overlay_bench.cpp)
target_link_libraries(overlay_bench PRIVATE artrack_app artrack::detect opencv_videoio opencv_calib3d
                      opencv_imgproc artrack_warnings)
target_compile_definitions(overlay_bench PRIVATE ARTRACK_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
