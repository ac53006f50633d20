# The app's tests: burn simulation, scenes, mesh files, CLI (label `app`), and end-to-end
# runs on a Vulkan device (labels `app` and `gpu`). Without a Vulkan device the gpu tests
# skip, unless the environment has CI=true: then they fail.
add_library(simffd_app_test_util STATIC app_test_util.cpp app_test_util.hpp)
target_link_libraries(simffd_app_test_util PUBLIC simffd_app_lib GTest::gtest)
target_compile_definitions(simffd_app_test_util PUBLIC
    SIMFFD_CLI_PATH="$<TARGET_FILE:simffd_cli>"
    SIMFFD_ASSIMP_MODELS="/usr/share/assimp/models")
add_dependencies(simffd_app_test_util simffd_cli)

add_executable(simffd_app_tests test_burn.cpp test_scene.cpp test_mesh_io.cpp)
target_link_libraries(simffd_app_tests PRIVATE simffd_app_test_util GTest::gtest_main)
gtest_discover_tests(simffd_app_tests PROPERTIES LABELS "app" DISCOVERY_TIMEOUT 60)

add_executable(simffd_app_gpu_tests test_app_gpu.cpp)
target_link_libraries(simffd_app_gpu_tests PRIVATE simffd_app_test_util GTest::gtest_main)
gtest_discover_tests(simffd_app_gpu_tests PROPERTIES LABELS "app;gpu" DISCOVERY_TIMEOUT 60)
