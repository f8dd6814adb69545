# A project outside artrack's build that uses the installed package, as a user's would:
#   cmake -S tests/consumer -B BUILD -DCMAKE_PREFIX_PATH=PREFIX && cmake --build BUILD
# ARTRACK_COMPONENTS (a list; empty: the whole package) is what it asks find_package for. With
# "core" alone it builds core_consumer only, and fails here if the package defined any other
# component's target: a core-only consumer needs Eigen and nothing else (run.sh also configures
# it with OpenCV, apriltag, OpenGL and GLM made unfindable).
cmake_minimum_required(VERSION 3.22)
project(artrack_consumer LANGUAGES CXX)
set(ARTRACK_COMPONENTS "" CACHE STRING "the components to ask for (empty: none named)")
if(ARTRACK_COMPONENTS)
  find_package(artrack 0.1 REQUIRED COMPONENTS ${ARTRACK_COMPONENTS})
else()
  find_package(artrack 0.1 REQUIRED)
endif()

add_executable(core_consumer core_main.cpp)
target_link_libraries(core_consumer PRIVATE artrack::core)

if(ARTRACK_COMPONENTS STREQUAL "core")
  foreach(other detect render track)
    if(TARGET artrack::${other})
      message(FATAL_ERROR "COMPONENTS core defined artrack::${other}")
    endif()
  endforeach()
else()
  add_executable(consumer main.cpp)
  target_link_libraries(consumer PRIVATE artrack::core artrack::detect artrack::render
                        artrack::track)
endif()
