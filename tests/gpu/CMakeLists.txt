# GPU tests: the Vulkan backend against the CPU reference, on any Vulkan device (lavapipe
# in CI). Every test runs with validation + synchronization validation and fails on any
# message; without a device a test skips, unless CI=true, where it fails.
add_executable(simffd_gpu_tests
    test_context.cpp
    test_dispatch.cpp
    test_external_device.cpp
    test_highlight.cpp
    test_lattice_model.cpp
    test_lattice_planes.cpp
    test_maps.cpp
    test_metal.cpp
    test_parity.cpp
    test_vulkan_deformer.cpp)
target_link_libraries(simffd_gpu_tests PRIVATE simffd::vulkan GTest::gtest_main)
target_include_directories(simffd_gpu_tests PRIVATE ${PROJECT_SOURCE_DIR}/shaders)  # shared_math.hpp
target_compile_options(simffd_gpu_tests PRIVATE -Wall -Wextra -Wno-missing-field-initializers)
gtest_discover_tests(simffd_gpu_tests
    PROPERTIES LABELS gpu TIMEOUT 120
    DISCOVERY_MODE PRE_TEST)

# Bit-identical results whatever the driver's thread count (lavapipe's LP_NUM_THREADS).
add_test(NAME gpu_stage_hash_independent_of_driver_threads
         COMMAND ${CMAKE_COMMAND} -DTEST_EXE=$<TARGET_FILE:simffd_gpu_tests>
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/compare_thread_counts.cmake)
set_tests_properties(gpu_stage_hash_independent_of_driver_threads PROPERTIES LABELS gpu TIMEOUT 120)

# The backend's host tables, checked without a device (label core: runs everywhere). They
# are internal: only a static simffd_vulkan lets a test link them.
get_target_property(simffd_vulkan_type simffd_vulkan TYPE)
if(simffd_vulkan_type STREQUAL "STATIC_LIBRARY")
    add_executable(simffd_gpu_tables_tests test_gpu_tables.cpp)
    target_link_libraries(simffd_gpu_tables_tests PRIVATE simffd::vulkan GTest::gtest_main)
    target_include_directories(simffd_gpu_tables_tests PRIVATE
        ${PROJECT_SOURCE_DIR}/src/simffd/vulkan ${PROJECT_SOURCE_DIR}/shaders)
    target_compile_options(simffd_gpu_tables_tests PRIVATE -Wall -Wextra)
    gtest_discover_tests(simffd_gpu_tables_tests TEST_PREFIX "core." DISCOVERY_TIMEOUT 60
                         PROPERTIES LABELS core TIMEOUT 60)
endif()
