# A project outside artrack's build that uses the installed package, as a user's would:
#   cmake -S tests/consumer -B BUILD -DCMAKE_PREFIX_PATH=PREFIX && cmake --build BUILD
cmake_minimum_required(VERSION 3.22)
project(artrack_consumer LANGUAGES CXX)
find_package(artrack 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE artrack::core artrack::detect artrack::render artrack::track)
