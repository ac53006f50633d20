cmake_minimum_required(VERSION 3.22)
project(simffd VERSION 0.1.0 DESCRIPTION "Simulation-guided free-form deformation on Vulkan"
        LANGUAGES CXX)

# Defaults that suit being add_subdirectory()'d into a renderer: only the libraries.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
    set(SIMFFD_TOP_LEVEL ON)
else()
    set(SIMFFD_TOP_LEVEL OFF)
endif()

option(SIMFFD_BUILD_VULKAN "Build simffd::vulkan (the Vulkan compute backend)" ON)
option(SIMFFD_BUILD_APP "Build the simffd CLI (burning demo and headless renderer)" ${SIMFFD_TOP_LEVEL})
option(SIMFFD_BUILD_TESTS "Build the GoogleTest suite" ${SIMFFD_TOP_LEVEL})
option(SIMFFD_BUILD_BENCH "Build the Google Benchmark executable" ${SIMFFD_TOP_LEVEL})
option(SIMFFD_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(SIMFFD_INSTALL "Generate the install target and CMake package" ${SIMFFD_TOP_LEVEL})

if(SIMFFD_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_EXTENSIONS OFF)
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)

find_package(glm CONFIG REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(src/simffd)
if(SIMFFD_BUILD_VULKAN)
    add_subdirectory(src/simffd/vulkan)
endif()
if(SIMFFD_BUILD_APP)
    add_subdirectory(src/burn)
    add_subdirectory(src/app)
endif()
if(SIMFFD_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
endif()
if(SIMFFD_BUILD_BENCH)
    add_subdirectory(bench)
endif()
if(SIMFFD_BUILD_FUZZERS)
    add_subdirectory(tests/fuzz)
endif()

if(SIMFFD_INSTALL)
    include(GNUInstallDirs)
    include(CMakePackageConfigHelpers)
    set(SIMFFD_INSTALL_TARGETS simffd_core)
    if(TARGET simffd_vulkan)
        list(APPEND SIMFFD_INSTALL_TARGETS simffd_vulkan)
    endif()
    install(TARGETS ${SIMFFD_INSTALL_TARGETS} EXPORT simffdTargets
            ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
            LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
            RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
            INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
    install(DIRECTORY src/simffd/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/simffd
            FILES_MATCHING PATTERN "*.hpp" PATTERN "detail" EXCLUDE PATTERN "vulkan" EXCLUDE)
    install(DIRECTORY ${PROJECT_BINARY_DIR}/include/simffd/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/simffd
            FILES_MATCHING PATTERN "*export.hpp")
    if(TARGET simffd_cli)
        # The CLI finds a shared simffd next to it: <prefix>/bin/../lib.
        get_target_property(simffd_core_type simffd_core TYPE)
        if(NOT simffd_core_type STREQUAL "STATIC_LIBRARY")
            file(RELATIVE_PATH simffd_bin_to_lib ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR})
            set_target_properties(simffd_cli PROPERTIES INSTALL_RPATH "$ORIGIN/${simffd_bin_to_lib}")
        endif()
        install(TARGETS simffd_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
    endif()
    install(EXPORT simffdTargets NAMESPACE simffd:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/simffd)
    if(TARGET simffd_vulkan)
        set(SIMFFD_HAS_VULKAN ON)
    else()
        set(SIMFFD_HAS_VULKAN OFF)
    endif()
    configure_package_config_file(cmake/simffdConfig.cmake.in
        ${PROJECT_BINARY_DIR}/simffdConfig.cmake
        INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/simffd)
    write_basic_package_version_file(${PROJECT_BINARY_DIR}/simffdConfigVersion.cmake
        COMPATIBILITY SameMinorVersion)
    install(FILES ${PROJECT_BINARY_DIR}/simffdConfig.cmake ${PROJECT_BINARY_DIR}/simffdConfigVersion.cmake
            DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/simffd)

    # pkg-config: `pkg-config --cflags --libs simffd` gives both libraries (core only when
    # built without Vulkan). glm and vulkan are required through their own .pc files when
    # this machine has them. A static build lists -pthread in Libs (the consumer links it).
    # The export macros need no flags: <simffd/export.hpp> is generated for the build type.
    find_package(PkgConfig QUIET)
    set(SIMFFD_PC_REQUIRES "")
    set(SIMFFD_PC_LIBS "-lsimffd_core")
    set(simffd_pc_modules glm)
    if(SIMFFD_HAS_VULKAN)
        set(SIMFFD_PC_LIBS "-lsimffd_vulkan -lsimffd_core")
        list(APPEND simffd_pc_modules vulkan)
    endif()
    foreach(module ${simffd_pc_modules})
        if(PKG_CONFIG_FOUND)
            pkg_check_modules(simffd_pc_${module} QUIET ${module})
        endif()
        if(simffd_pc_${module}_FOUND)
            string(APPEND SIMFFD_PC_REQUIRES " ${module}")
        elseif(module STREQUAL "vulkan")
            string(APPEND SIMFFD_PC_LIBS " -lvulkan")
        endif()
    endforeach()
    set(SIMFFD_PC_LIBS_PRIVATE "Libs.private: -pthread")
    get_target_property(simffd_core_type simffd_core TYPE)
    if(simffd_core_type STREQUAL "STATIC_LIBRARY")
        string(APPEND SIMFFD_PC_LIBS " -pthread")
        set(SIMFFD_PC_LIBS_PRIVATE "")
    endif()
    # Relocatable: the prefix is found from the .pc file's own directory.
    if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}" OR IS_ABSOLUTE "${CMAKE_INSTALL_INCLUDEDIR}")
        set(SIMFFD_PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
        set(SIMFFD_PC_LIBDIR "${CMAKE_INSTALL_FULL_LIBDIR}")
        set(SIMFFD_PC_INCLUDEDIR "${CMAKE_INSTALL_FULL_INCLUDEDIR}")
    else()
        file(RELATIVE_PATH simffd_pc_up "/p/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/p")
        string(REGEX REPLACE "/$" "" simffd_pc_up "${simffd_pc_up}")
        set(SIMFFD_PC_PREFIX "\${pcfiledir}/${simffd_pc_up}")
        set(SIMFFD_PC_LIBDIR "\${prefix}/${CMAKE_INSTALL_LIBDIR}")
        set(SIMFFD_PC_INCLUDEDIR "\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}")
    endif()
    configure_file(cmake/simffd.pc.in ${PROJECT_BINARY_DIR}/simffd.pc @ONLY)
    install(FILES ${PROJECT_BINARY_DIR}/simffd.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

    # What a user gets from `cmake --install`: checked in a temporary prefix (removed after).
    if(SIMFFD_BUILD_TESTS)
        add_test(NAME Install.PrefixAndPkgConfigConsumer
                 COMMAND bash ${PROJECT_SOURCE_DIR}/tests/integration/check_install.sh
                         ${PROJECT_BINARY_DIR} ${CMAKE_CXX_COMPILER} "${CMAKE_CXX_FLAGS}")
        set_tests_properties(Install.PrefixAndPkgConfigConsumer PROPERTIES LABELS integration)
    endif()
endif()
