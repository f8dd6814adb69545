# app/: the tracking library (track/), the pipeline (pipeline/: scene files, the stages and their
# threads, the reports, staged outputs, the solve document) and the commands (commands/: the CLI).
# Each is its own library, linked one way only: artrack_commands -> artrack_pipeline ->
# artrack_track; the Python module links the pipeline, never the commands.
# Error policy of app/: report the file and the field, exit 2 on bad input, 1 on failure while
# running (docs/DESIGN.md).
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 2 REQUIRED)

add_subdirectory(track)

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d)
find_package(Threads REQUIRED)
add_library(artrack_pipeline STATIC pipeline/scene.cpp pipeline/overlay.cpp
                                    pipeline/output_files.cpp pipeline/reports.cpp
                                    pipeline/frame_source.cpp pipeline/runner.cpp
                                    pipeline/solve_json.cpp pipeline/data_dir.cpp
                                    pipeline/stop_signals.cpp)
target_include_directories(artrack_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(artrack_pipeline PUBLIC artrack::core artrack::detect artrack::render
                      artrack::track nlohmann_json::nlohmann_json opencv_core opencv_imgproc
                      opencv_imgcodecs opencv_videoio opencv_calib3d Threads::Threads
                      PRIVATE artrack_warnings)
# The build tree's own places: a binary inside the build tree reads the source tree's data/
# (pipeline/data_dir.hpp); an installed one only its prefix's.
target_compile_definitions(artrack_pipeline PRIVATE ARTRACK_VERSION="${PROJECT_VERSION}"
                           ARTRACK_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                           ARTRACK_BUILD_DIR="${PROJECT_BINARY_DIR}"
                           ARTRACK_BUILD_TYPE="${CMAKE_BUILD_TYPE}")

# The installed executable's data, relative to its own folder (bin/ -> share/artrack).
file(RELATIVE_PATH ARTRACK_DATA_FROM_BINARY "/${CMAKE_INSTALL_BINDIR}"
     "/${CMAKE_INSTALL_DATADIR}/artrack")
add_library(artrack_commands STATIC commands/overlay_command.cpp commands/solve_command.cpp
                                    commands/synth_command.cpp commands/regress_command.cpp)
target_link_libraries(artrack_commands PUBLIC artrack_pipeline CLI11::CLI11
                      PRIVATE artrack_warnings)
target_compile_definitions(artrack_commands PUBLIC ARTRACK_COMMANDS_LAYER
                           PRIVATE ARTRACK_DATA_FROM_BINARY="${ARTRACK_DATA_FROM_BINARY}")

add_executable(artrack commands/main.cpp)
target_link_libraries(artrack PRIVATE artrack_commands artrack_warnings)
target_compile_definitions(artrack PRIVATE ARTRACK_VERSION="${PROJECT_VERSION}")
