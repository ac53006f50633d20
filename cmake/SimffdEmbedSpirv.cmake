# simffd_embed_spirv(<target> SOURCES <file.comp>... [INCLUDE_DIRS <dir>...])
#
# Compiles each compute shader with glslangValidator at build time (Vulkan 1.1 SPIR-V) and
# embeds it as `const uint32_t simffd_spv_<name>[]` in <build>/<target>_spirv/<name>_spv.h,
# generated into the build tree only. The target gets that folder on its private include
# path. Header dependencies (#include in the shaders) are tracked through glslang's depfile.
include_guard(GLOBAL)

find_program(SIMFFD_GLSLANG_VALIDATOR glslangValidator
             DOC "glslangValidator, compiles simffd's compute shaders to SPIR-V")

function(simffd_embed_spirv target)
    cmake_parse_arguments(PARSE_ARGV 1 ARG "" "" "SOURCES;INCLUDE_DIRS")
    if(NOT SIMFFD_GLSLANG_VALIDATOR)
        message(FATAL_ERROR "simffd: glslangValidator not found (package glslang-tools); "
                            "install it or configure with -DSIMFFD_BUILD_VULKAN=OFF")
    endif()
    set(out_dir ${CMAKE_CURRENT_BINARY_DIR}/${target}_spirv)
    file(MAKE_DIRECTORY ${out_dir})
    set(include_flags)
    foreach(dir IN LISTS ARG_INCLUDE_DIRS)
        list(APPEND include_flags -I${dir})
    endforeach()
    set(headers)
    foreach(src IN LISTS ARG_SOURCES)
        get_filename_component(src_abs ${src} ABSOLUTE)
        get_filename_component(name ${src} NAME_WE)
        set(header ${out_dir}/${name}_spv.h)
        add_custom_command(
            OUTPUT ${header}
            COMMAND ${SIMFFD_GLSLANG_VALIDATOR} --target-env vulkan1.1 ${include_flags}
                    --vn simffd_spv_${name} --depfile ${header}.d -o ${header} ${src_abs}
            DEPENDS ${src_abs}
            DEPFILE ${header}.d
            COMMENT "Compiling ${name}.comp to embedded SPIR-V"
            VERBATIM)
        list(APPEND headers ${header})
    endforeach()
    target_sources(${target} PRIVATE ${headers})
    target_include_directories(${target} PRIVATE $<BUILD_INTERFACE:${out_dir}>)
endfunction()
