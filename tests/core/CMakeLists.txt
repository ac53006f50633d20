# simffd::core CPU test suite: one ctest per GoogleTest case (gtest_discover_tests).
# Suites split by topic; every executable links simffd::core and GTest::gtest_main.
set(SIMFFD_CORE_TESTS
    test_lattice      # lattice indexing, fitting, validate_mesh / validate_lattice
    test_tets         # tetrahedral FFD: identity, affine, continuity, tiling, apply, normals
    test_shared_math  # shaders/simffd_shared.glsl seen from C++
    test_fields       # triangle binning and per-face averaging
    test_match        # match bending: drive, chain, anchors, deformer behaviour
    test_sheet        # sheet crumpling: drive, fold accumulation, axis policies, symmetry
    test_sheet_models # the sheet's hinge folds and spring model, through CpuDeformer too
    test_relax        # springs and strain-limiting relaxation
    test_deformer     # CpuDeformer: determinism, reset, validation, stage data
    test_inverse      # docs/design.md §8 rest <-> world maps (added by the lead in 3e3ba10)
    test_normals      # smooth normals: follow the surface, orientation, mirroring, threads
    test_lattice_model  # Model::lattice: identity, affine, bad points, unknown models
    test_highlight    # Model::highlight: growth where the field is high, easing, bounds, neutral
    test_metal        # heated metal: cantilever moments, yield vs T, sag where hot, no spring-back
)
foreach(name IN LISTS SIMFFD_CORE_TESTS)
    add_executable(simffd_core_${name} ${name}.cpp)
    target_link_libraries(simffd_core_${name} PRIVATE simffd::core GTest::gtest_main)
    target_include_directories(simffd_core_${name} PRIVATE
        ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/shaders)
    target_compile_options(simffd_core_${name} PRIVATE -Wall -Wextra)
    gtest_discover_tests(simffd_core_${name} TEST_PREFIX "core." DISCOVERY_TIMEOUT 60
                         PROPERTIES LABELS "core" TIMEOUT 60)
endforeach()
