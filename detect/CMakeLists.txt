# artrack_detect: video sources, AprilTag 3 detection (libapriltag), chessboard corners, target
# models, calibration files, undistortion. Depends on core, OpenCV and apriltag.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d)
find_package(apriltag REQUIRED)

add_library(artrack_detect src/video_source.cpp src/apriltag_detector.cpp src/chessboard.cpp
                           src/targets.cpp src/calibration.cpp src/calibration_reader.cpp src/tag_guide.cpp src/blobs.cpp
                           src/edges.cpp src/model_file.cpp src/input_file.cpp)
add_library(artrack::detect ALIAS artrack_detect)
target_include_directories(artrack_detect PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                 $<INSTALL_INTERFACE:include>)
target_link_libraries(artrack_detect PUBLIC artrack::core opencv_core opencv_imgproc
                      PRIVATE apriltag::apriltag opencv_imgcodecs opencv_videoio opencv_calib3d
                              artrack_warnings)
