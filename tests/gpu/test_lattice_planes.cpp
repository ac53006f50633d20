// Vertices exactly on lattice planes (docs/design.md §2: one point location). A vertex on a cell
// plane could be located in either neighbouring cell; with a spacing that is not a binary
// fraction (0.385 here) the quotient (p − o)/h and the product (p − o)·(1/h) round to
// different sides of the plane. Every backend and kernel locates points through the one
// shared simffd_to_grid, so they must all pick the same cell and tetrahedron: checked with
// cof(F) normals (NormalMode::tet), which jump between neighbouring tetrahedra of a crumpled
// lattice by degrees while the same tetrahedron agrees to 1e-5.
#include <cmath>

#include "gpu_test_support.hpp"

namespace simffd::gpu_test {
namespace {

// A two-sided sheet of (2n+1)² vertices per side at spacing `spacing` (every second grid line
// near a plane of an n×n lattice), thickness 0.04, one top and one bottom grid.
Mesh plane_sheet(int n, float spacing) {
    Mesh m;
    const int side = 2 * n + 1;
    for (int layer = 0; layer < 2; ++layer)
        for (int j = 0; j < side; ++j)
            for (int i = 0; i < side; ++i) {
                m.positions.push_back({float(i) * spacing, float(j) * spacing, layer ? 0.02f : -0.02f});
                m.normals.push_back({0.0f, 0.0f, layer ? 1.0f : -1.0f});
            }
    const auto at = [&](int layer, int i, int j) { return std::uint32_t(layer * side * side + j * side + i); };
    for (int layer = 0; layer < 2; ++layer)
        for (int j = 0; j + 1 < side; ++j)
            for (int i = 0; i + 1 < side; ++i) {
                std::uint32_t a = at(layer, i, j), b = at(layer, i + 1, j), c = at(layer, i + 1, j + 1),
                              d = at(layer, i, j + 1);
                if (layer == 0) std::swap(b, d);  // the bottom faces down
                m.indices.insert(m.indices.end(), {a, b, c, a, c, d});
            }
    return m;
}

DeformerSettings plane_settings(int n) {
    DeformerSettings s;
    s.model = Model::sheet;
    s.sheet.cells_x = n;
    s.sheet.cells_y = n;
    s.sheet.alpha = 4e-3f;
    s.sheet.axis_policy = FoldAxisPolicy::random;
    s.normals = NormalMode::tet;
    s.relax.tau = 0.02f;
    s.relax.iterations = 8;
    return s;
}

float hot_top_blob(glm::vec3 p) {
    return (p.z > 0.0f ? 1.0f : -1.0f) * std::exp(-0.2f * ((p.x - 2.0f) * (p.x - 2.0f) + (p.y - 3.0f) * (p.y - 3.0f)));
}

class LatticePlanes : public GpuTest {};

TEST_F(LatticePlanes, EveryBackendPicksTheSameTetrahedron) {
    const int n = 12;
    const DeformerSettings s = plane_settings(n);
    // Interior grid lines moved onto the fitted lattice's planes, as Lattice::rest_vertex
    // places them (the bounding box, so the fitted lattice, stays the same).
    Mesh mesh = plane_sheet(n, 0.385f);
    {
        const Lattice fitted = make_binding(mesh.view(), s).lattice;
        for (glm::vec3& p : mesh.positions)
            for (int a = 0; a < 2; ++a) {
                const int k = int(std::lround(fitted.to_grid(p)[a]));
                const float plane = fitted.rest_vertex(a == 0 ? k : 0, a == 1 ? k : 0, 0)[a];
                if (k > 0 && k < n && std::abs(plane - p[a]) < 0.1f) p[a] = plane;
            }
        ASSERT_EQ(make_binding(mesh.view(), s).lattice.frame.origin, fitted.frame.origin);
    }
    CpuDeformer cpu(mesh.view(), s);
    vk::VulkanDeformer gpu(ctx_, mesh.view(), s);
    const Lattice& l = cpu.binding().lattice;

    // The case of the issue exists here: vertices whose cell differs between the quotient
    // and the product form of the grid coordinate.
    std::size_t ambiguous = 0;
    for (const glm::vec3& p : mesh.positions) {
        const glm::vec3 d = p - l.frame.origin, h = l.cell_size();
        for (int a = 0; a < 2; ++a)
            if (std::floor(d[a] / h[a]) != std::floor(d[a] * (1.0f / h[a]))) ++ambiguous;
    }
    EXPECT_GT(ambiguous, 20u) << "no vertex sits where the two roundings disagree";

    StageData g;
    for (int step = 0; step < 4; ++step) {
        const Fields f = burn_fields(mesh.positions, hot_top_blob, step, 99u);
        cpu.step(f.view(), 0.2f);
        gpu.step(f.view(), 0.2f);
    }
    gpu.read_stages(g);
    const std::vector<glm::vec3>& lattice = g.lattice_relaxed;
    ASSERT_GT(gpu.stats().max_stretch_before, 1.05f) << "the lattice must be crumpled";

    // The CPU apply kernels (scalar and SIMD) on the GPU's lattice: the same bits.
    const std::size_t nv = mesh.positions.size();
    std::vector<glm::vec3> p_simd(nv), n_simd(nv), p_scalar(nv), n_scalar(nv);
    apply_deformation(l, lattice, mesh.view(), {&p_simd[0].x, 12, &n_simd[0].x, 12}, s.object_to_world);
    const bool previous = set_apply_simd(false);
    apply_deformation(l, lattice, mesh.view(), {&p_scalar[0].x, 12, &n_scalar[0].x, 12}, s.object_to_world);
    set_apply_simd(previous);
    EXPECT_TRUE(same_bits(p_simd, p_scalar));
    EXPECT_TRUE(same_bits(n_simd, n_scalar));

    // locate_point (the binning and the maps use it) and the GPU: the same tetrahedron.
    std::vector<glm::vec3> n_located(nv);
    for (std::size_t v = 0; v < nv; ++v)
        n_located[v] = deform_normal(l, lattice, mesh.positions[v], mesh.normals[v]);
    expect_close("locate_point vs apply kernel normals", n_located, n_scalar, 1e-5f);
    expect_close("GPU vs CPU normals", g.normals, n_scalar, 1e-5f);
    expect_close("GPU vs CPU positions", g.positions, p_scalar, 1e-5f * object_size(cpu.binding()));

    // And the tetrahedra around the planes do differ, or the comparison shows nothing: the
    // neighbouring tet's normal of some on-plane vertex is far from the chosen one.
    float largest_jump = 0.0f;
    for (std::size_t v = 0; v < nv; ++v) {
        const glm::vec3 nudged = mesh.positions[v] + glm::vec3(1e-3f, 1e-3f, 0.0f);
        const glm::vec3 other = deform_normal(l, lattice, nudged, mesh.normals[v]);
        largest_jump = std::max(largest_jump, glm::length(other - n_located[v]));
    }
    EXPECT_GT(largest_jump, 1e-2f);
}

}  // namespace
}  // namespace simffd::gpu_test
