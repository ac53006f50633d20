find_package(benchmark REQUIRED)

# One executable, build/bench/simffd_bench: CPU benchmarks always, Vulkan ones when the
# backend is built.
add_executable(simffd_bench bench_cpu.cpp bench_common.hpp)
target_link_libraries(simffd_bench PRIVATE simffd::core benchmark::benchmark benchmark::benchmark_main)
if(TARGET simffd_vulkan AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_vulkan.cpp)
    target_sources(simffd_bench PRIVATE bench_vulkan.cpp)
    target_link_libraries(simffd_bench PRIVATE simffd::vulkan)
endif()
