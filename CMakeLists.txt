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
endif()
