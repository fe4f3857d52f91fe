# libFuzzer targets for every parser (clang only). Built when RETARGET_BUILD_FUZZERS is ON,
# normally inside the sanitizer build (scripts/sanitize.sh), whose flags already add
# AddressSanitizer and UndefinedBehaviorSanitizer; -fsanitize=fuzzer adds libFuzzer's
# coverage instrumentation and its main().
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "RETARGET_BUILD_FUZZERS needs clang (libFuzzer): configure with "
                      "-DCMAKE_CXX_COMPILER=clang++")
endif()

foreach(target urdf mjcf mvnx bvh mapping mvn_stream)
  add_executable(retarget_fuzz_${target} fuzz_${target}.cpp)
  target_compile_options(retarget_fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(retarget_fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(retarget_fuzz_${target} PRIVATE retarget::urdf retarget::io retarget_warnings)
  target_compile_definitions(retarget_fuzz_${target} PRIVATE
    RETARGET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
