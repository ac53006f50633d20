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

# File loaders (need the app's I/O library: SIMFFD_BUILD_APP=ON; Vulkan not needed).
if(TARGET simffd_app_io)
    foreach(name mesh scene)
        add_executable(fuzz_${name} fuzz_${name}.cpp)
        target_link_libraries(fuzz_${name} PRIVATE simffd_app_io)
        target_compile_options(fuzz_${name} PRIVATE ${SIMFFD_FUZZ_FLAGS})
        target_link_options(fuzz_${name} PRIVATE ${SIMFFD_FUZZ_FLAGS})
    endforeach()
endif()
