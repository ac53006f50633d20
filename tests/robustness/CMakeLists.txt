# Robustness (issue 6): every bad input gets a clear error, nothing crashes, nothing is
# lost, results are reproducible. Library API on both backends, bad files and options
# through the CLI as a real process, failing output writes, bit-identical reruns.
# Every test has the label `robustness`; those needing Vulkan (names with "Vulkan" or
# "Gpu") also `gpu`. Without a Vulkan device they skip, unless CI=true: then they fail.
add_executable(simffd_robustness_tests
    robustness_util.cpp robustness_util.hpp
    api_fixture.hpp
    test_api.cpp
    test_api_targets.cpp
    test_cli_inputs.cpp
    test_outputs.cpp
    test_reproducibility.cpp)
target_link_libraries(simffd_robustness_tests PRIVATE simffd_app_test_util GTest::gtest_main)
target_include_directories(simffd_robustness_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/app
                                                            ${PROJECT_SOURCE_DIR}/tests/gpu)
target_compile_options(simffd_robustness_tests PRIVATE -Wall -Wextra -Wno-missing-field-initializers)
gtest_discover_tests(simffd_robustness_tests DISCOVERY_TIMEOUT 60 TEST_LIST simffd_robustness_test_list NO_PRETTY_VALUES
    PROPERTIES LABELS robustness TIMEOUT 120 SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
# gtest_discover_tests cannot pass a list-valued property (CMake 3.25 splits "a;b"), so the
# gpu label is added by a script ctest runs after the discovered tests are defined.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/robustness_labels.cmake
     "foreach(t IN LISTS simffd_robustness_test_list)\n"
     "  if(t MATCHES \"Vulkan|Gpu\")\n"
     "    set_tests_properties(\"\${t}\" PROPERTIES LABELS \"robustness;gpu\")\n"
     "  endif()\n"
     "endforeach()\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/robustness_labels.cmake)
