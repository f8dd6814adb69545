# artrack_track: following targets from frame to frame. The pose stage (one state per target:
# the last poses, the planar choice, acquisitions and losses), the object tracker of
# corner_object targets (unlabeled points by the POS deformation, edges as lines) and the
# tracking options. Depends on core and detect; the pipeline and the commands depend on it.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc video features2d)

# The object tracker is one class in several files, one part each (src/object_tracker_parts.hpp).
add_library(artrack_track src/tracking.cpp src/pose_stage.cpp src/object_tracker.cpp
                          src/object_tracker_follow.cpp src/object_tracker_edges.cpp
                          src/object_tracker_rivals.cpp src/object_tracker_points.cpp
                          src/object_tracker_search.cpp src/object_tracker_texture.cpp
                          src/object_acquisition.cpp src/pose_filter.cpp src/texture_points.cpp
                          src/keyframe.cpp src/spot_faces.cpp)
add_library(artrack::track ALIAS artrack_track)
target_include_directories(artrack_track PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                $<INSTALL_INTERFACE:include>)
target_link_libraries(artrack_track PUBLIC artrack::core artrack::detect opencv_core
                      PRIVATE opencv_imgproc opencv_video opencv_features2d artrack_warnings)
