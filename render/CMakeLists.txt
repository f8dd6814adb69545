# artrack_render: offscreen GL context, projection from intrinsics, virtual boxes and textured
# faces, compositing onto the frame. Depends on core, OSMesa/GL, GLM (the GL-side matrices) and
# OpenCV core (images);
# never on detect/.
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_library(OSMESA_LIBRARY NAMES OSMesa REQUIRED)
find_path(OSMESA_INCLUDE_DIR GL/osmesa.h REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(glm REQUIRED)  # GL-side matrices (projection.hpp)

add_library(artrack_render src/osmesa_context.cpp src/projection.cpp src/renderer.cpp
                           src/distortion_warp.cpp src/egl_context.cpp
                           src/composite.cpp)
add_library(artrack::render ALIAS artrack_render)
target_include_directories(artrack_render PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                 $<INSTALL_INTERFACE:include>
                           PRIVATE ${OSMESA_INCLUDE_DIR})
target_link_libraries(artrack_render PUBLIC artrack::core opencv_core glm::glm
                      PRIVATE ${OSMESA_LIBRARY} OpenGL::GL OpenGL::EGL opencv_imgproc opencv_imgcodecs
                              artrack_warnings)
