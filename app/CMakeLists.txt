# app/: the tracking library (track/), the pipeline (pipeline/: scene files, the stages and their
# threads, the reports, staged outputs) and the commands (commands/: the CLI).
# Error policy of app/: report the file and the field, exit 2 on bad input, 1 on failure while
# running (docs/DESIGN.md).
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 2 REQUIRED)

add_subdirectory(track)

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d)
add_library(artrack_app STATIC pipeline/scene.cpp pipeline/overlay.cpp pipeline/output_files.cpp
                               pipeline/reports.cpp pipeline/frame_source.cpp pipeline/runner.cpp
                               commands/solve_command.cpp commands/synth_command.cpp
                               commands/regress_command.cpp)
target_include_directories(artrack_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(artrack_app PUBLIC artrack::core artrack::detect artrack::render
                      artrack::track nlohmann_json::nlohmann_json opencv_core opencv_imgproc
                      opencv_imgcodecs opencv_videoio opencv_calib3d PRIVATE artrack_warnings)

add_executable(artrack commands/main.cpp)
target_link_libraries(artrack PRIVATE artrack_app CLI11::CLI11 artrack_warnings)
target_compile_definitions(artrack PRIVATE ARTRACK_VERSION="${PROJECT_VERSION}")
target_compile_definitions(artrack_app PRIVATE ARTRACK_VERSION="${PROJECT_VERSION}"
                           ARTRACK_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                           ARTRACK_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
find_package(Threads REQUIRED)
target_link_libraries(artrack_app PUBLIC Threads::Threads)
