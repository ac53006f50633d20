# Runs one GPU test under LP_NUM_THREADS=1 and =2 (lavapipe's worker threads; other drivers
# ignore it) and fails unless both runs hash every stage output to the same bits.
# -DTEST_EXE=<simffd_gpu_tests> -DWORK_DIR=<dir>
foreach(threads 1 2)
    set(ENV{LP_NUM_THREADS} ${threads})
    set(ENV{SIMFFD_STAGE_HASH_FILE} ${WORK_DIR}/stage_hash_${threads}.txt)
    execute_process(
        COMMAND ${TEST_EXE} --gtest_filter=VulkanDeformerTest.StageHashForThreadCountComparison
        RESULT_VARIABLE result OUTPUT_VARIABLE output ERROR_VARIABLE output)
    if(NOT result EQUAL 0)
        message(FATAL_ERROR "run with LP_NUM_THREADS=${threads} failed:\n${output}")
    endif()
    if(output MATCHES "SKIPPED")
        message("no Vulkan device: nothing to compare")
        return()
    endif()
    file(READ ${WORK_DIR}/stage_hash_${threads}.txt hash_${threads})
endforeach()
if(NOT hash_1 STREQUAL hash_2)
    message(FATAL_ERROR "stage outputs differ between LP_NUM_THREADS=1 (${hash_1}) and 2 (${hash_2})")
endif()
message("LP_NUM_THREADS=1 and 2 agree: ${hash_1}")
