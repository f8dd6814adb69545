cmake_minimum_required(VERSION 3.22)
project(artrack VERSION 0.1.0 LANGUAGES CXX)

# Dependency order between folders (DESIGN.md): core <- detect <- app, core <- render <- app.
# core/ depends on Eigen only; render/ never on detect/.

option(ARTRACK_BUILD_TESTS "Build the GoogleTest suites and register them with CTest" ON)
option(ARTRACK_BUILD_BENCHMARKS "Build the benchmarks (need OpenCV for the peers)" ON)
option(ARTRACK_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(ARTRACK_BUILD_PYTHON "Build the Python module (pybind11)" ON)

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
                       -Wno-maybe-uninitialized)  # GCC 12 false positives inside Eigen
if(ARTRACK_SANITIZE)
  target_compile_options(artrack_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(artrack_warnings INTERFACE -fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_subdirectory(core)
add_subdirectory(detect)
add_subdirectory(render)
add_subdirectory(app)
include(GNUInstallDirs)
if(ARTRACK_BUILD_PYTHON)
  add_subdirectory(app/python)
endif()

if(ARTRACK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS artrack_core artrack_warnings EXPORT artrackTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY core/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS artrack RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT artrackTargets NAMESPACE artrack:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/artrack)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/artrackConfig.cmake.in
     "@PACKAGE_INIT@\ninclude(CMakeFindDependencyMacro)\nfind_dependency(Eigen3 3.4 NO_MODULE)\n"
     "include(\"\${CMAKE_CURRENT_LIST_DIR}/artrackTargets.cmake\")\n")
configure_package_config_file(${CMAKE_CURRENT_BINARY_DIR}/artrackConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/artrackConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/artrack)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/artrackConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/artrackConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/artrackConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/artrack)
