find_package(benchmark REQUIRED)

# One executable, build/bench/simffd_bench: CPU benchmarks always, Vulkan ones (and the
# vk_copy roofline shader, compiled to embedded SPIR-V at build time) when the backend is
# built. bench/run builds it in Release, runs it and prints the table.
add_executable(simffd_bench bench_cpu.cpp bench_common.hpp)
target_link_libraries(simffd_bench PRIVATE simffd::core benchmark::benchmark benchmark::benchmark_main)
if(TARGET simffd_burn)  # burn/cpu/<V>, when the app (and so the burn simulation) is built
    target_link_libraries(simffd_bench PRIVATE simffd_burn)
    target_compile_definitions(simffd_bench PRIVATE SIMFFD_BENCH_BURN)
endif()
if(TARGET simffd_vulkan AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_vulkan.cpp)
    include(SimffdEmbedSpirv)
    target_sources(simffd_bench PRIVATE bench_vulkan.cpp)
    target_link_libraries(simffd_bench PRIVATE simffd::vulkan)
    simffd_embed_spirv(simffd_bench SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/shaders/vk_copy.comp)
endif()
