// The Vulkan backend's host tables (src/simffd/vulkan/gpu_tables.cpp) checked on the CPU,
// without a device: the parameter block each model packs, and the binding's tables in the
// kernels' layouts.
#include <cstring>

#include <gtest/gtest.h>

#include <simffd/simffd.hpp>

#include "gpu_tables.hpp"

namespace {

using simffd::vk::detail::build_gpu_tables;
using simffd::vk::detail::copy_rest_mesh;
using simffd::vk::detail::GpuTables;
using simffd::vk::detail::make_params;

struct Built {
    simffd::Mesh rest;
    simffd::Binding binding;
    GpuTables tables;
};

Built build(const simffd::Mesh& mesh, const simffd::DeformerSettings& s) {
    Built b;
    b.rest = copy_rest_mesh(mesh.view());
    b.binding = simffd::make_binding(b.rest.view(), s);
    b.tables = build_gpu_tables(b.binding, b.rest, s);
    return b;
}

// Tables every model shares: bins, rest lattice, pins, rest vertices, the lattice block.
void expect_common_tables(const Built& b) {
    const simffd::Binding& bind = b.binding;
    const GpuTables& t = b.tables;
    ASSERT_EQ(t.bin_entries.size(), bind.faces.triangles.size());
    for (std::size_t e = 0; e < t.bin_entries.size(); ++e) {
        EXPECT_EQ(t.bin_entries[e].x, bind.faces.triangles[e]) << "entry " << e;
        EXPECT_EQ(glm::uvec3(t.bin_entries[e].y, t.bin_entries[e].z, t.bin_entries[e].w),
                  bind.faces.corners[e]) << "entry " << e;
    }
    ASSERT_EQ(t.rest_lattice.size(), bind.rest_lattice.size());
    for (std::size_t v = 0; v < t.rest_lattice.size(); ++v)
        EXPECT_EQ(t.rest_lattice[v], glm::vec4(bind.rest_lattice[v], 0.0f)) << "lattice vertex " << v;
    ASSERT_EQ(t.pinned.size(), bind.rest_lattice.size());
    for (std::size_t v = 0; v < t.pinned.size(); ++v) EXPECT_EQ(t.pinned[v], bind.pinned[v]);
    ASSERT_EQ(t.rest_vertices.size(), 6 * b.rest.positions.size());
    for (std::size_t v = 0; v < b.rest.positions.size(); v += 97) {
        EXPECT_EQ(0, std::memcmp(&t.rest_vertices[6 * v], &b.rest.positions[v], 12)) << "vertex " << v;
        EXPECT_EQ(0, std::memcmp(&t.rest_vertices[6 * v + 3], &b.rest.normals[v], 12)) << "vertex " << v;
    }
    EXPECT_EQ(glm::ivec3(t.params.lattice_cells), bind.lattice.cells);
    EXPECT_EQ(t.params.lattice_x, bind.lattice.grid_axis(0));
    EXPECT_EQ(t.params.lattice_z, bind.lattice.grid_axis(2));
}

TEST(GpuTables, MatchPacksTwoDrivePairsTheAnchorAndTheBendLimit) {
    simffd::DeformerSettings s;
    s.model = simffd::Model::match;
    s.match.cells = 12;
    s.match.anchor = simffd::Anchor::middle;
    s.match.alpha = 3e-4f;
    const Built b = build(simffd::make_matchstick(3000), s);
    expect_common_tables(b);
    const auto& p = b.tables.params;
    EXPECT_EQ(p.model_layout, glm::ivec4(6, 2, 1, 0));  // anchor N/2, two pairs, bend limit
    EXPECT_EQ(p.drive.x, 3e-4f);
    const glm::vec2 limits = simffd::match_bend_limits(b.binding.lattice, s.match);
    EXPECT_GT(limits.x, 0.0f);
    EXPECT_EQ(glm::vec2(p.accumulate.z, p.accumulate.w), limits);
    ASSERT_EQ(b.tables.pivots.size(), 12u);
    for (int k = 0; k < 12; ++k)
        EXPECT_EQ(b.tables.pivots[k], glm::vec4(simffd::match_pivot(b.binding.lattice, k), 0.0f));
    std::size_t pinned = 0;
    for (auto v : b.tables.pinned) pinned += v;
    EXPECT_EQ(pinned, 4u);  // the anchor slice of a 1×1×N lattice
}

TEST(GpuTables, SheetPacksOneDrivePairAndTheSpringContraction) {
    simffd::DeformerSettings s;
    s.model = simffd::Model::sheet;
    s.sheet.cells_x = 5;
    s.sheet.cells_y = 3;
    s.sheet.contraction = 0.75f;
    s.sheet.max_contraction = 0.25f;
    s.sheet.beta = 0.125f;
    const Built b = build(simffd::make_sheet(2000), s);
    expect_common_tables(b);
    const auto& p = b.tables.params;
    EXPECT_EQ(p.model_layout, glm::ivec4(0, 1, 0, 0));  // one pair, no bend limit
    EXPECT_EQ(p.drive.y, 0.125f);
    EXPECT_EQ(p.model_params[0].x, 0.75f);
    EXPECT_EQ(p.model_params[0].y, 0.25f);
    ASSERT_EQ(b.tables.pivots.size(), 15u);
    EXPECT_EQ(b.tables.pivots[5 + 2], glm::vec4(b.binding.lattice.cell_center(2, 1, 0), 0.0f));
    for (auto v : b.tables.pinned) EXPECT_EQ(v, 0u);
}

TEST(GpuTables, UnknownModelIsAnError) {
    simffd::DeformerSettings s;
    simffd::Binding b = simffd::make_binding(simffd::make_sheet(500).view(), s);
    b.model = static_cast<simffd::Model>(17);
    EXPECT_THROW(make_params(b, s), simffd::Error);
}

}  // namespace
