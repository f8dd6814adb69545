find_package(GTest REQUIRED)
include(GoogleTest)

# Unit tests of core/: solvers against the papers' claims over seeded trials.
add_executable(core_tests
  core/geometry_test.cpp
  core/posit_test.cpp
  core/planar_test.cpp
  core/npl_test.cpp
  core/oi_test.cpp
  core/solve_test.cpp)
target_link_libraries(core_tests PRIVATE artrack::core GTest::gtest_main artrack_warnings)
target_include_directories(core_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
gtest_discover_tests(core_tests DISCOVERY_TIMEOUT 60)

# End-to-end tests of the CLI: they run the real executable.
add_executable(app_tests app/solve_cli_test.cpp)
target_link_libraries(app_tests PRIVATE artrack_app GTest::gtest_main artrack_warnings)
target_compile_options(app_tests PRIVATE -Wno-restrict)  # GCC 12 false positive in std::string +
target_compile_definitions(app_tests PRIVATE ARTRACK_EXECUTABLE="$<TARGET_FILE:artrack>"
                                             ARTRACK_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
add_dependencies(app_tests artrack)
gtest_discover_tests(app_tests DISCOVERY_TIMEOUT 60)

if(ARTRACK_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
