# simffd::vulkan — the Vulkan compute backend on top of simffd::core: context, buffers,
# pipelines and the VulkanDeformer. Shaders are compiled at build time and embedded.
find_package(Vulkan REQUIRED)
include(SimffdEmbedSpirv)

add_library(simffd_vulkan
    context.cpp
    deformer.cpp
    gpu_models.cpp
    gpu_tables.cpp
    io.cpp
    maps.cpp
    stages.cpp
    resources.cpp)
add_library(simffd::vulkan ALIAS simffd_vulkan)
set_target_properties(simffd_vulkan PROPERTIES EXPORT_NAME vulkan OUTPUT_NAME simffd_vulkan
                      POSITION_INDEPENDENT_CODE ON)
target_compile_features(simffd_vulkan PUBLIC cxx_std_20)
# Only the public API (SIMFFD_VULKAN_API in <simffd/vulkan_export.hpp>) is exported.
set_target_properties(simffd_vulkan PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                      VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
include(GenerateExportHeader)
generate_export_header(simffd_vulkan BASE_NAME simffd_vulkan EXPORT_MACRO_NAME SIMFFD_VULKAN_API
    EXPORT_FILE_NAME ${PROJECT_BINARY_DIR}/include/simffd/vulkan_export.hpp)
target_link_libraries(simffd_vulkan PUBLIC simffd_core Vulkan::Vulkan)
target_include_directories(simffd_vulkan PRIVATE ${PROJECT_SOURCE_DIR}/shaders)
# `VkFooCreateInfo info{VK_STRUCTURE_TYPE_...}` zero-fills the rest on purpose.
target_compile_options(simffd_vulkan PRIVATE -ffp-contract=off -Wall -Wextra -Wno-missing-field-initializers)

set(SIMFFD_SHADER_DIR ${PROJECT_SOURCE_DIR}/shaders)
simffd_embed_spirv(simffd_vulkan
    SOURCES
        ${SIMFFD_SHADER_DIR}/average.comp
        ${SIMFFD_SHADER_DIR}/average_faces.comp
        ${SIMFFD_SHADER_DIR}/drive.comp
        ${SIMFFD_SHADER_DIR}/match_lattice.comp
        ${SIMFFD_SHADER_DIR}/sheet_lattice.comp
        ${SIMFFD_SHADER_DIR}/spring_model.comp
        ${SIMFFD_SHADER_DIR}/relax.comp
        ${SIMFFD_SHADER_DIR}/stats.comp
        ${SIMFFD_SHADER_DIR}/apply.comp
        ${SIMFFD_SHADER_DIR}/normals.comp
        ${SIMFFD_SHADER_DIR}/map_forward.comp
        ${SIMFFD_SHADER_DIR}/map_inverse.comp
        ${SIMFFD_SHADER_DIR}/highlight_drive.comp
        ${SIMFFD_SHADER_DIR}/highlight_lattice.comp
        ${SIMFFD_SHADER_DIR}/metal_drive.comp
        ${SIMFFD_SHADER_DIR}/metal_lattice.comp
    INCLUDE_DIRS ${SIMFFD_SHADER_DIR})
