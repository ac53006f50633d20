// Model::highlight on the Vulkan backend (docs/design.md §11): every stage against the CPU
// function fed the GPU's own input to that stage, and end to end against CpuDeformer,
// at the tolerances of tests/gpu/test_parity.cpp: averaging, drive and accumulation are
// the same float operations in the same order (a few ulps of their magnitude); the
// lattice uses the driver's exp (1e-5 of the object size), apply interpolates it.
#include <cmath>
#include <cstdio>

#include <glm/gtc/matrix_transform.hpp>

#include <simffd/detail/shared_math.hpp>

#include "gpu_test_support.hpp"

namespace simffd::gpu_test {
namespace {

class HighlightTest : public GpuTest {};

// The matchstick's height plus a wave along it, so that cells differ along every axis; a
// few NaN vertices (no data) as the burn fields have.
std::vector<float> wavy_field(const Mesh& m) {
    std::vector<float> f;
    for (std::size_t v = 0; v < m.positions.size(); ++v) {
        const glm::vec3 p = m.positions[v];
        f.push_back(v % 97 == 5 ? std::nanf("") : p.z / 0.11f + std::sin(2.5f * p.x) + 0.5f * p.y / 0.11f);
    }
    return f;
}

float max_dist(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b) {
    float d = 0.0f;
    for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, glm::length(a[i] - b[i]));
    return d;
}

void run_highlight_parity(const std::shared_ptr<vk::Context>& ctx, bool keep_bounds, NormalMode normals) {
    const Mesh mesh = make_matchstick(3000);
    DeformerSettings s;
    s.model = Model::highlight;
    s.highlight = {.cells = {10, 3, 3}, .low = -2.0f, .high = 2.0f, .gain = 2.0f, .radius = 1,
                   .ramp_time = 0.3f, .keep_bounds = keep_bounds};
    // Below the growth, so the relaxation has springs to act on. Measured on lavapipe: at
    // τ = 0.2 and 0.4 both modes end to end within 2e-6 (keep bounds), at τ = 0.3 keep bounds
    // jumps to 3.2e-4 — relaxation is not continuous in its input (design §10).
    s.relax.tau = 0.2f;
    s.relax.iterations = 8;
    s.normals = normals;
    s.object_to_world = glm::scale(glm::rotate(glm::mat4(1.0f), 0.4f, glm::vec3(0, 1, 1)),
                                   glm::vec3(1.5f, 1.0f, 1.2f));
    const float world_scale = 1.5f;
    const float dt = 0.1f;
    CpuDeformer cpu(mesh.view(), s);
    vk::VulkanDeformer gpu(ctx, mesh.view(), s);
    const Binding& b = cpu.binding();
    const float size = object_size(b);
    const std::vector<float> field = wavy_field(mesh);
    const FieldsView fields{field.data(), field.data(), field.size(), FieldDomain::per_vertex};
    std::vector<glm::vec2> previous_state(b.lattice.cell_count(), glm::vec2(0.0f));
    float worst[3] = {0, 0, 0};
    StageData g;
    for (int step = 0; step < 5; ++step) {
        SCOPED_TRACE("step " + std::to_string(step));
        cpu.step(fields, dt);
        gpu.step(fields, dt);
        gpu.read_stages(g);
        // Each stage from the GPU's own input to it.
        std::vector<glm::vec4> faces;
        average_faces(b.faces, cpu.rest_mesh(), fields, faces);
        std::vector<glm::vec2> drive, state(previous_state.size());
        highlight_drive(b.lattice, g.face_values, s.highlight, drive);
        for (std::size_t c = 0; c < state.size(); ++c)
            state[c] = model_definition(Model::highlight).accumulate(previous_state[c], g.drive[c], dt);
        previous_state = g.state;
        std::vector<glm::vec3> deformed;
        highlight_lattice(b.lattice, g.state, s.highlight, deformed);
        std::vector<glm::vec3> relaxed = g.lattice_deformed;
        relax(b.springs, b.pinned, relaxed, s.relax);
        std::vector<glm::vec3> positions(mesh.positions.size()), tet_normals(mesh.positions.size());
        VertexOutput out;
        out.positions = &positions[0].x;
        out.normals = &tet_normals[0].x;
        apply_deformation(b.lattice, g.lattice_relaxed, cpu.rest_mesh(), out, s.object_to_world);

        float max_area = 0.0f, drive_scale = 1e-3f, state_scale = 1e-3f;
        for (const glm::vec4& v : faces) max_area = std::max(max_area, v.z);
        for (std::size_t c = 0; c < drive.size(); ++c) {
            drive_scale = std::max({drive_scale, std::abs(drive[c].x), std::abs(drive[c].y)});
            state_scale = std::max({state_scale, std::abs(state[c].x), std::abs(state[c].y)});
        }
        expect_close("face values", g.face_values, faces, glm::vec4(1e-5f, 1e-5f, 1e-6f * max_area, 0.0f));
        expect_close("drive", g.drive, drive, 1e-5f * drive_scale);
        expect_close("state", g.state, state, 1e-5f * state_scale);
        worst[0] = std::max({worst[0], expect_close("deformed lattice", g.lattice_deformed, deformed, 1e-5f * size),
                             expect_close("relaxed lattice", g.lattice_relaxed, relaxed, 1e-5f * size)});
        worst[1] = std::max(worst[1], expect_close("positions", g.positions, positions, 1e-5f * size * world_scale));
        if (normals == NormalMode::tet) expect_close("normals", g.normals, tet_normals, 1e-5f);
        EXPECT_EQ(gpu.stats().inverted_tets, count_inverted_tets(b.lattice, g.lattice_relaxed));
        // End to end (looser: relaxation's active set may differ by an ulp, test_parity.cpp).
        worst[2] = std::max(worst[2], expect_close("end-to-end positions", g.positions, cpu.stages().positions,
                                                   5e-5f * size * world_scale));
        if (::testing::Test::HasFailure()) break;
    }
    std::printf("highlight%s: object size %.3g; max stage error lattice %.3g, positions %.3g; end to end %.3g; "
                "stretch %.3f -> %.3f\n",
                keep_bounds ? " (keep bounds)" : "", size, worst[0], worst[1], worst[2],
                cpu.stats().max_stretch_before, cpu.stats().max_stretch_after);
    // The scenario grows and shrinks cells enough to exercise the relaxation.
    EXPECT_GT(cpu.stats().max_stretch_before, 1.0f + s.relax.tau);
    EXPECT_GT(max_dist(g.lattice_relaxed, b.rest_lattice), 0.05f * size);
}

TEST_F(HighlightTest, StageByStageFree) { run_highlight_parity(ctx_, false, NormalMode::tet); }

TEST_F(HighlightTest, StageByStageKeepBoundsSmoothNormals) {
    run_highlight_parity(ctx_, true, NormalMode::smooth);
}

DeformerSettings long_run_settings(bool keep_bounds) {
    DeformerSettings s;
    s.model = Model::highlight;
    s.highlight = {.cells = {10, 3, 3}, .low = -2.0f, .high = 2.0f, .gain = 6.0f, .radius = 1,
                   .ramp_time = 0.3f, .keep_bounds = keep_bounds};
    return s;
}

// The state's clock stops at SIMFFD_STATE_CAP (10⁴ s): on both backends the state stays the
// running mean and the lattice holds still past it (steps of 1000 s; |g| up to 3 > 1, where
// a separately capped sum would fade the highlight).
TEST_F(HighlightTest, ShownScaleHoldsPastTheStateCap) {
    const Mesh mesh = make_matchstick(3000);
    DeformerSettings s = long_run_settings(false);
    s.relax.tau = 10.0f;
    CpuDeformer cpu(mesh.view(), s);
    vk::VulkanDeformer gpu(ctx_, mesh.view(), s);
    const float size = object_size(cpu.binding());
    const std::vector<float> field = wavy_field(mesh);
    const FieldsView fields{field.data(), field.data(), field.size(), FieldDomain::per_vertex};
    cpu.step(fields, 1000.0f);
    gpu.step(fields, 1000.0f);
    StageData first;
    gpu.read_stages(first);
    StageData g;
    for (int k = 0; k < 20; ++k) {
        cpu.step(fields, 1000.0f);
        gpu.step(fields, 1000.0f);
    }
    gpu.read_stages(g);
    float max_target = 0.0f;
    for (const glm::vec2& d : g.drive) max_target = std::max(max_target, std::abs(d.x));
    EXPECT_GT(max_target, 1.0f);
    expect_close("state", g.state, cpu.stages().state, 1e-5f * 1e4f);
    for (std::size_t c = 0; c < g.state.size(); ++c) {
        EXPECT_EQ(g.state[c].y, 1.0e4f) << "cell " << c;  // the clock stopped at the cap
        EXPECT_NEAR(g.state[c].x, g.drive[c].x, 1e-6f * max_target) << "cell " << c;  // the mean is g
    }
    expect_close("GPU lattice held", g.lattice_deformed, first.lattice_deformed, 1e-6f * size);
    expect_close("CPU lattice held", cpu.stages().lattice_deformed, first.lattice_deformed, 1e-5f * size);
}

// keep_bounds under the default relaxation (τ = 0.1, far below the growth): the boundary
// vertices are pinned, so on both backends they stay on their rest planes.
TEST_F(HighlightTest, KeepBoundsHoldsThePlanesUnderTheDefaultRelaxation) {
    const Mesh mesh = make_matchstick(3000);
    const DeformerSettings s = long_run_settings(true);  // default RelaxParams
    CpuDeformer cpu(mesh.view(), s);
    vk::VulkanDeformer gpu(ctx_, mesh.view(), s);
    const Binding& b = cpu.binding();
    const Lattice& l = b.lattice;
    const float extent = std::max({l.extent.x, l.extent.y, l.extent.z});
    const std::vector<float> field = wavy_field(mesh);
    const FieldsView fields{field.data(), field.data(), field.size(), FieldDomain::per_vertex};
    for (int k = 0; k < 5; ++k) cpu.step(fields, 0.1f), gpu.step(fields, 0.1f);
    StageData g;
    gpu.read_stages(g);
    EXPECT_GT(cpu.stats().max_stretch_before, 1.0f + s.relax.tau);  // the relaxation acts
    const glm::vec3 axes[3] = {l.frame.x, l.frame.y, l.frame.z};
    int boundary = 0;
    for (int k = 0; k <= l.cells.z; ++k)
        for (int j = 0; j <= l.cells.y; ++j)
            for (int i = 0; i <= l.cells.x; ++i) {
                const std::size_t v = l.vertex_index(i, j, k);
                const glm::ivec3 at(i, j, k);
                for (int a = 0; a < 3; ++a)
                    if (at[a] == 0 || at[a] == l.cells[a]) {
                        ++boundary;
                        const float rest = glm::dot(b.rest_lattice[v], axes[a]);
                        EXPECT_NEAR(glm::dot(cpu.stages().lattice_relaxed[v], axes[a]), rest, 1e-6f * extent)
                            << "CPU vertex " << v << " axis " << a;
                        EXPECT_NEAR(glm::dot(g.lattice_relaxed[v], axes[a]), rest, 1e-6f * extent)
                            << "GPU vertex " << v << " axis " << a;
                    }
            }
    EXPECT_GT(boundary, 0);
    EXPECT_GT(max_dist(g.lattice_relaxed, b.rest_lattice), 0.02f * extent);  // it did deform
}

}  // namespace
}  // namespace simffd::gpu_test
