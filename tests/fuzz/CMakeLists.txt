# libFuzzer harnesses (clang only; configure with -DARTRACK_FUZZ=ON and CXX=clang++, as
# scripts/fuzz.sh does). The whole tree is then built with coverage instrumentation and
# AddressSanitizer + UBSan (top-level CMakeLists.txt); each harness links libFuzzer's main.
foreach(name solve scene calibration manifest model)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE artrack_commands)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endforeach()
