# The simffd CLI and its headless renderer — an application linking simffd::vulkan.
# Everything but main() is in simffd_app_lib so tests/app can link it.
find_package(assimp CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_program(SIMFFD_GLSLANG_VALIDATOR glslangValidator REQUIRED)
# tinygltf (Debian libtinygltf-dev: one header, with nlohmann/json) writes animation.glb.
find_path(SIMFFD_TINYGLTF_INCLUDE tiny_gltf.h REQUIRED)

# The renderer's shaders, compiled at build time to SPIR-V headers in the build tree only
# (const uint32_t NAME[] = {...}).
set(SIMFFD_APP_SPIRV_DIR ${CMAKE_CURRENT_BINARY_DIR}/spirv)
set(SIMFFD_APP_SPIRV_HEADERS)
foreach(stage vert frag)
    set(src ${PROJECT_SOURCE_DIR}/shaders/render.${stage})
    set(header ${SIMFFD_APP_SPIRV_DIR}/render_${stage}_spv.h)
    add_custom_command(
        OUTPUT ${header}
        COMMAND ${CMAKE_COMMAND} -E make_directory ${SIMFFD_APP_SPIRV_DIR}
        COMMAND ${SIMFFD_GLSLANG_VALIDATOR} -V --target-env vulkan1.0 --quiet
                --vn simffd_render_${stage}_spv -o ${header} ${src}
        DEPENDS ${src}
        COMMENT "SPIR-V render.${stage}"
        VERBATIM)
    list(APPEND SIMFFD_APP_SPIRV_HEADERS ${header})
endforeach()

# File formats and scenes, no Vulkan: also what the fuzzers link.
add_library(simffd_app_io STATIC
    image.cpp image.hpp
    mesh_io.cpp mesh_io.hpp mesh_checks.cpp mesh_checks.hpp
    scene.cpp scene.hpp
    highlight_field.cpp highlight_field.hpp)
target_include_directories(simffd_app_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(simffd_app_io
    PUBLIC simffd_burn nlohmann_json::nlohmann_json
    PRIVATE assimp::assimp)
target_compile_features(simffd_app_io PUBLIC cxx_std_20)
target_compile_options(simffd_app_io PRIVATE -Wall -Wextra)

if(NOT TARGET simffd_vulkan)
    return()  # the CLI and renderer need simffd::vulkan
endif()

add_library(simffd_app_lib STATIC
    cli.cpp cli.hpp
    frame_metrics.cpp frame_metrics.hpp
    gltf_export.cpp gltf_export.hpp
    output_dir.cpp output_dir.hpp
    plots.cpp plots.hpp
    progress.cpp progress.hpp
    renderer.cpp renderer.hpp
    run.cpp run.hpp
    run_report.cpp run_report.hpp
    stage_errors.cpp stage_errors.hpp
    colors.cpp colors.hpp
    metal_view.cpp metal_view.hpp
    ${SIMFFD_APP_SPIRV_HEADERS})
target_include_directories(simffd_app_lib
    PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
    PRIVATE ${SIMFFD_APP_SPIRV_DIR} ${SIMFFD_TINYGLTF_INCLUDE})
target_link_libraries(simffd_app_lib
    PUBLIC simffd::vulkan simffd_app_io
    PRIVATE CLI11::CLI11)
target_compile_features(simffd_app_lib PUBLIC cxx_std_20)
# `VkFooCreateInfo info{VK_STRUCTURE_TYPE_...}` zero-fills the rest on purpose.
target_compile_options(simffd_app_lib PRIVATE -Wall -Wextra -Wno-missing-field-initializers)
# The generated headers use uint32_t.
set_source_files_properties(renderer.cpp PROPERTIES COMPILE_OPTIONS "-include;cstdint")

add_executable(simffd_cli main.cpp)
target_link_libraries(simffd_cli PRIVATE simffd_app_lib)
set_target_properties(simffd_cli PROPERTIES
    OUTPUT_NAME simffd
    RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
