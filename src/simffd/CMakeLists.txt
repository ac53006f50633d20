# simffd::core — GLM only, no Vulkan: the lattice, binding, both models, relaxation and the
# CPU reference deformer.
add_library(simffd_core
    binding.cpp
    deformer.cpp
    fields.cpp
    highlight.cpp
    inverse.cpp
    lattice.cpp
    lattice_model.cpp
    match.cpp
    metal.cpp
    models.cpp
    mesh.cpp
    normals.cpp
    relax.cpp
    sheet.cpp
    tets.cpp
    version.cpp)
add_library(simffd::core ALIAS simffd_core)
set_target_properties(simffd_core PROPERTIES EXPORT_NAME core OUTPUT_NAME simffd_core
                      POSITION_INDEPENDENT_CODE ON)
target_compile_features(simffd_core PUBLIC cxx_std_20)
# Only the public API is exported from a shared build: declarations marked SIMFFD_API in
# <simffd/export.hpp>, generated into the build tree (and installed beside the headers).
set_target_properties(simffd_core PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                      VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
include(GenerateExportHeader)
generate_export_header(simffd_core BASE_NAME simffd EXPORT_MACRO_NAME SIMFFD_API
    EXPORT_FILE_NAME ${PROJECT_BINARY_DIR}/include/simffd/export.hpp)
target_include_directories(simffd_core
    PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src> $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
           $<INSTALL_INTERFACE:include>
    PRIVATE ${PROJECT_SOURCE_DIR}/shaders)  # simffd_shared.glsl, shared with the shaders
target_link_libraries(simffd_core PUBLIC glm::glm Threads::Threads)
# The reference must round like the spec's formulas read: no fused multiply-adds.
# -fno-math-errno changes no result; it lets sqrt be one instruction.
target_compile_options(simffd_core PRIVATE -ffp-contract=off -fno-math-errno -Wall -Wextra)
target_compile_definitions(simffd_core PRIVATE SIMFFD_VERSION="${PROJECT_VERSION}")
