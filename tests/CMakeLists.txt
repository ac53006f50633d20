find_package(GTest REQUIRED)
include(GoogleTest)

# One ctest per GoogleTest case. GPU tests carry the label `gpu`.
add_subdirectory(core)
if(TARGET simffd_vulkan)
    add_subdirectory(gpu)
endif()
if(TARGET simffd_app_lib)
    add_subdirectory(app)
endif()
if(TARGET simffd_app_lib)
    add_subdirectory(robustness)
endif()
