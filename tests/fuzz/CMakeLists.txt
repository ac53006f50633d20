# libFuzzer targets (clang only): configure with CC=clang-14 CXX=clang++-14
# -DSIMFFD_BUILD_FUZZERS=ON. Each runs as `fuzz_X corpus/X -max_total_time=N`.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SIMFFD_BUILD_FUZZERS needs clang (e.g. CXX=clang++-14)")
endif()
set(SIMFFD_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)

add_executable(fuzz_core fuzz_core.cpp)
target_link_libraries(fuzz_core PRIVATE simffd::core)
target_compile_options(fuzz_core PRIVATE ${SIMFFD_FUZZ_FLAGS})
target_link_options(fuzz_core PRIVATE ${SIMFFD_FUZZ_FLAGS})
