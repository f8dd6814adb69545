cmake_minimum_required(VERSION 3.22)
project(artrack VERSION 0.1.0 LANGUAGES CXX)

# Dependency order between folders (docs/DESIGN.md): core <- detect <- app/track <- app,
# core <- render <- app (app/ = app/track, then app/pipeline and app/commands).
# core/ depends on Eigen only; render/ never on detect/.

option(ARTRACK_BUILD_TESTS "Build the GoogleTest suites and register them with CTest" ON)
option(ARTRACK_BUILD_BENCHMARKS "Build the benchmarks (need OpenCV for the peers)" ON)
option(ARTRACK_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(ARTRACK_BUILD_PYTHON "Build the Python module (pybind11)" ON)
option(ARTRACK_FUZZ "Build the libFuzzer harnesses (clang; instruments the whole tree)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The static libraries also go into the Python module (a shared object).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# Debian's pybind11, numpy and pytest belong to the system interpreter, not to whatever
# python3 comes first on PATH.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

add_library(artrack_warnings INTERFACE)
target_compile_options(artrack_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion
                       $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)  # GCC 12, in Eigen
if(ARTRACK_SANITIZE)
  target_compile_options(artrack_warnings INTERFACE -fsanitize=address,undefined
                         -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(artrack_warnings INTERFACE -fsanitize=address,undefined)
endif()

if(ARTRACK_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ARTRACK_FUZZ needs clang (CXX=clang++)")
  endif()
  # Every library is instrumented for coverage and sanitized; harnesses add the fuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
include(GNUInstallDirs)  # the install layout: app/ compiles where the data lies relative to bin/

add_subdirectory(core)
add_subdirectory(detect)
add_subdirectory(render)
add_subdirectory(app)
if(ARTRACK_BUILD_PYTHON)
  add_subdirectory(app/python)
endif()

if(ARTRACK_FUZZ)
  add_subdirectory(tests/fuzz)
elseif(ARTRACK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Installed package: the libraries core, detect, render and track with their public headers,
# the artrack executable, the bundled data (share/artrack: the sample, golden frames, examples;
# the executable finds them from its own folder), a CMake package with a component per library
# (find_package(artrack COMPONENTS core ...): artrack::core, artrack::detect, artrack::render,
# artrack::track, each exported on its own so that a component's consumer needs only that
# component's dependencies: core needs Eigen alone) and a pkg-config file (artrack.pc).
# tests/consumer builds against both.
include(CMakePackageConfigHelpers)
set(ARTRACK_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/artrack)
set_target_properties(artrack_warnings PROPERTIES EXPORT_NAME warnings)
foreach(component core detect render track)
  set_target_properties(artrack_${component} PROPERTIES EXPORT_NAME ${component})
  set(targets artrack_${component})
  if(component STREQUAL "core")
    list(APPEND targets artrack_warnings)  # every library links it (privately: its flags)
  endif()
  install(TARGETS ${targets} EXPORT artrack_${component}
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT artrack_${component} NAMESPACE artrack:: FILE artrack-${component}-targets.cmake
          DESTINATION ${ARTRACK_CMAKE_DIR})
endforeach()
install(DIRECTORY core/include/ detect/include/ render/include/ app/track/include/
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS artrack RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/artrack)
configure_package_config_file(cmake/artrackConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/artrackConfig.cmake
                              INSTALL_DESTINATION ${ARTRACK_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/artrackConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/artrackConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/artrackConfigVersion.cmake
        DESTINATION ${ARTRACK_CMAKE_DIR})
# pkg-config: the prefix is found from the .pc file's own place, so that `cmake --install
# --prefix ANY` gives a working file.
file(RELATIVE_PATH ARTRACK_PC_TO_PREFIX "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
string(REGEX REPLACE "/$" "" ARTRACK_PC_TO_PREFIX "${ARTRACK_PC_TO_PREFIX}")
configure_file(cmake/artrack.pc.in ${CMAKE_CURRENT_BINARY_DIR}/artrack.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/artrack.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
