# The app's tests: burn simulation, scenes, mesh files, CLI (label `app`), and end-to-end
# runs on a Vulkan device (labels `app` and `gpu`). Without a Vulkan device the gpu tests
# skip, unless the environment has CI=true: then they fail.
add_library(simffd_app_test_util STATIC app_test_util.cpp app_test_util.hpp)
target_link_libraries(simffd_app_test_util PUBLIC simffd_app_lib GTest::gtest)
target_compile_definitions(simffd_app_test_util PUBLIC
    SIMFFD_CLI_PATH="$<TARGET_FILE:simffd_cli>"
    SIMFFD_ASSIMP_MODELS="/usr/share/assimp/models")
add_dependencies(simffd_app_test_util simffd_cli)

add_executable(simffd_app_tests test_burn.cpp test_scene.cpp test_mesh_io.cpp test_cli.cpp
    test_highlight_field.cpp test_metal_run.cpp)
target_link_libraries(simffd_app_tests PRIVATE simffd_app_test_util GTest::gtest_main)
gtest_discover_tests(simffd_app_tests DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS app SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")

add_executable(simffd_app_gpu_tests test_app_gpu.cpp test_highlight_run.cpp)
target_link_libraries(simffd_app_gpu_tests PRIVATE simffd_app_test_util GTest::gtest_main)
gtest_discover_tests(simffd_app_gpu_tests DISCOVERY_TIMEOUT 60 TEST_LIST simffd_app_gpu_test_list
    PROPERTIES SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
# gtest_discover_tests cannot pass a list-valued property (CMake 3.25 splits "app;gpu"), so
# the two labels are set by a script that ctest runs after the discovered tests are added.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/app_gpu_labels.cmake
     "set_tests_properties(\${simffd_app_gpu_test_list} PROPERTIES LABELS \"app;gpu\")\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/app_gpu_labels.cmake)
