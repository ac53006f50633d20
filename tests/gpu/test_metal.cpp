// Model::metal on the Vulkan backend against the CPU reference (docs/design.md §12), stage by
// stage over a torch-heated bar, at test_parity.cpp's tolerances: every stage against the CPU
// function fed the GPU's own input (isolating metal_drive.comp, the shared match chain, relax,
// apply), then end to end against CpuDeformer; the per-cell risk from each backend's face
// values; and both backends agree that the bar sagged.
#include <cmath>
#include <cstdio>

#include <glm/gtc/matrix_transform.hpp>

#include <simffd/detail/shared_math.hpp>

#include "gpu_test_support.hpp"

namespace simffd::gpu_test {
namespace {

// A torch's spot 3 cm from the held end (mid-span with both ends held), about −1..3
// (burn_fields: 560 K + 150 K·side + ...).
auto torch_side(Anchor held, bool both_ends) {
    const float x0 = both_ends ? 5.0f : held == Anchor::start ? 3.0f : 7.0f;
    return [x0](glm::vec3 p) { return 4.0f * std::exp(-0.5f * (p.x - x0) * (p.x - x0)) - 1.0f; };
}

class MetalParity : public GpuTest {};

void run_metal_parity(const std::shared_ptr<vk::Context>& ctx, NormalMode normals, Anchor anchor,
                      bool both_ends = false) {
    const Mesh mesh = make_bar(1500);
    DeformerSettings s;
    s.model = Model::metal;
    s.normals = normals;
    s.metal.anchor = anchor;
    s.metal.both_ends = both_ends;
    s.metal.tip_load = both_ends ? 8.0f : 3.0f;
    s.metal.softening_temperature = 1000.0f;  // burn_fields peaks near 1100 K by the last step
    s.metal.plastic_rate = 0.2f;
    s.relax.tau = 0.01f;  // small, so relaxation has springs to act on
    s.relax.iterations = 8;
    glm::mat4 m = glm::translate(glm::mat4(1.0f), glm::vec3(1.0f, -2.0f, 0.5f));
    m = glm::rotate(m, 0.4f, glm::normalize(glm::vec3(0.2f, 1.0f, 0.3f)));
    s.object_to_world = glm::scale(m, glm::vec3(1.5f, 1.0f, 0.8f));
    const float world_scale = 1.5f, dt = 0.25f;
    const int steps = 6;

    CpuDeformer cpu(mesh.view(), s);
    vk::VulkanDeformer gpu(ctx, mesh.view(), s);
    const Binding& b = cpu.binding();
    const float size = object_size(b);
    std::vector<glm::vec2> previous_state(b.lattice.cell_count(), glm::vec2(0.0f));
    float max_risk = 0.0f;
    StageData g;
    for (int step = 0; step < steps; ++step) {
        SCOPED_TRACE("step " + std::to_string(step));
        const Fields f = burn_fields(mesh.positions, torch_side(anchor, both_ends), step, 99u);
        cpu.step(f.view(), dt);
        gpu.step(f.view(), dt);
        gpu.read_stages(g);

        // 1. Each kernel against the CPU stage fed the GPU's input.
        std::vector<glm::vec4> faces;
        average_faces(b.faces, cpu.rest_mesh(), f.view(), faces);
        float max_area = 0.0f;
        for (const glm::vec4& v : faces) max_area = std::max(max_area, v.z);
        expect_close("face values", g.face_values, faces, glm::vec4(1e-3f, 1e-8f, 1e-6f * max_area, 0.0f));
        std::vector<glm::vec2> drive, state(previous_state.size());
        metal_drive(b, g.face_values, s.metal, drive);
        float drive_scale = 1e-3f, state_scale = 1e-3f;
        for (std::size_t c = 0; c < state.size(); ++c) {
            for (int a = 0; a < 2; ++a)
                state[c][a] = shared::simffd_accumulate(previous_state[c][a], g.drive[c][a], dt,
                                                        s.metal.max_angle, false);
            drive_scale = std::max({drive_scale, std::abs(drive[c].x), std::abs(drive[c].y)});
            state_scale = std::max({state_scale, std::abs(state[c].x), std::abs(state[c].y)});
        }
        previous_state = g.state;
        expect_close("drive", g.drive, drive, 1e-5f * drive_scale);
        expect_close("state", g.state, state, 1e-5f * state_scale);
        std::vector<float> risk_gpu, risk_cpu;
        metal_risk(b, g.face_values, s.metal, risk_gpu);
        metal_risk(b, cpu.stages().face_values, s.metal, risk_cpu);
        for (std::size_t c = 0; c < risk_cpu.size(); ++c) {
            EXPECT_NEAR(risk_gpu[c], risk_cpu[c], 1e-5f * std::max(1.0f, risk_cpu[c])) << c;
            max_risk = std::max(max_risk, risk_cpu[c]);
        }
        std::vector<glm::vec3> deformed, relaxed = g.lattice_deformed;
        metal_lattice(b.lattice, g.state, anchor, both_ends, glm::vec2(b.cell_data[0].z, b.cell_data[0].w),
                      deformed);
        expect_close("deformed lattice", g.lattice_deformed, deformed, 1e-5f * size);
        relax(b.springs, b.pinned, relaxed, s.relax);
        expect_close("relaxed lattice", g.lattice_relaxed, relaxed, 1e-5f * size);
        std::vector<glm::vec3> positions(mesh.positions.size()), normal(mesh.positions.size());
        VertexOutput out;
        out.positions = &positions[0].x;
        out.normals = &normal[0].x;
        apply_deformation(b.lattice, g.lattice_relaxed, mesh.view(), out, s.object_to_world);
        if (normals == NormalMode::smooth)  // from the GPU's own positions
            smooth_normals(b.corners, g.positions, mesh.view(), s.object_to_world, normal);
        expect_close("positions", g.positions, positions, 1e-5f * size * world_scale);
        expect_close("normals", g.normals, normal, 1e-5f);

        // 2. End to end (test_parity.cpp's looser bounds: relaxation's threshold set).
        const StageData& c = cpu.stages();
        expect_close("end-to-end state", g.state, c.state, 1e-4f * state_scale);
        expect_close("end-to-end relaxed lattice", g.lattice_relaxed, c.lattice_relaxed, 5e-5f * size);
        expect_close("end-to-end positions", g.positions, c.positions, 5e-5f * size * world_scale);
        expect_close("end-to-end normals", g.normals, c.normals,
                     normals == NormalMode::smooth ? 2e-3f : 5e-4f);
        if (::testing::Test::HasFailure()) break;
    }
    // The scenario must yield, bend and stretch springs past τ, or it proves little.
    float bend = 0.0f;
    for (glm::vec2 st : cpu.stages().state) bend = std::max(bend, glm::length(st));
    std::printf("metal: max risk %.3f, max cell bend %.4f rad, stretch %.4f -> %.4f\n", max_risk,
                bend, cpu.stats().max_stretch_before, cpu.stats().max_stretch_after);
    EXPECT_GT(max_risk, 1.0f);
    EXPECT_GT(bend, 0.05f);
    EXPECT_GT(cpu.stats().max_stretch_before, 1.0f + s.relax.tau);
}

TEST_F(MetalParity, StageByStageHeldAtStart) {
    run_metal_parity(ctx_, NormalMode::smooth, Anchor::start);
}

TEST_F(MetalParity, StageByStageHeldAtEndTetNormals) {
    run_metal_parity(ctx_, NormalMode::tet, Anchor::end);
}

TEST_F(MetalParity, StageByStageBothEndsHeld) {
    run_metal_parity(ctx_, NormalMode::smooth, Anchor::start, true);
}

TEST_F(MetalParity, StageByStageBothEndsHeldPinAtTheEnd) {
    run_metal_parity(ctx_, NormalMode::tet, Anchor::end, true);
}

// The drive kernel's guards: cold fields never bend, on the GPU too.
TEST_F(MetalParity, ColdBarStaysAtRest) {
    const Mesh mesh = make_bar(600);
    DeformerSettings s;
    s.model = Model::metal;
    s.metal.tip_load = 3.0f;
    vk::VulkanDeformer gpu(ctx_, mesh.view(), s);
    std::vector<float> t(mesh.positions.size(), 293.15f), p(mesh.positions.size(), 0.0f);
    for (int i = 0; i < 3; ++i) gpu.step(FieldsView{t.data(), p.data(), t.size(), FieldDomain::per_vertex}, 0.5f);
    StageData g;
    gpu.read_stages(g);
    for (glm::vec2 st : g.state) EXPECT_EQ(st, glm::vec2(0.0f));
    for (glm::vec2 d : g.drive) EXPECT_EQ(d, glm::vec2(0.0f));
}

// Cell data out of float's range (a risk of 0/0 or inf/inf = NaN, which GLM's max() and
// GLSL's treat apart) and meshes that are not closed solids are refused by both backends
// (the cell data are made once, on the CPU, for either); extreme units that stay in range
// give finite, equal drives on both.
TEST_F(MetalParity, OutOfRangeCellDataAndOpenMeshesAreRefusedByBothBackends) {
    const Mesh bar = make_bar(600);
    Mesh open = bar;  // the end cap at x = 10 left out
    open.indices.clear();
    for (std::size_t t = 0; t < bar.indices.size(); t += 3) {
        const float x = std::min({bar.positions[bar.indices[t]].x, bar.positions[bar.indices[t + 1]].x,
                                  bar.positions[bar.indices[t + 2]].x});
        if (x < 10.0f - 1e-4f)
            open.indices.insert(open.indices.end(), bar.indices.begin() + long(t), bar.indices.begin() + long(t) + 3);
    }
    ASSERT_LT(open.indices.size(), bar.indices.size());
    struct Case {
        const Mesh* mesh;
        float meters_per_unit;
        float yield_strength, min_yield_fraction;
        glm::vec3 gravity;
    };
    const Case bad[] = {
        {&bar, 1e-15f, 250e6f, 0.02f, {0.0f, 0.0f, -9.81f}},     // W = 0 in float
        {&bar, 1e30f, 250e6f, 0.02f, {0.0f, 0.0f, -9.81f}},      // M = inf in float
        {&bar, 0.01f, 1e-30f, 1e-12f, {-9.81f, 0.0f, 0.0f}},     // 0 / (σ_y·W = 0)
        {&open, 0.01f, 250e6f, 0.02f, {0.0f, 0.0f, -9.81f}},     // not closed
    };
    for (const Case& c : bad) {
        SCOPED_TRACE("meters_per_unit " + std::to_string(c.meters_per_unit));
        DeformerSettings s;
        s.model = Model::metal;
        s.metal.meters_per_unit = c.meters_per_unit;
        s.metal.yield_strength = c.yield_strength;
        s.metal.min_yield_fraction = c.min_yield_fraction;
        s.metal.gravity = c.gravity;
        EXPECT_THROW(CpuDeformer(c.mesh->view(), s), Error);
        EXPECT_THROW(vk::VulkanDeformer(ctx_, c.mesh->view(), s), Error);
    }
    for (float unit : {1e-6f, 1e3f}) {
        SCOPED_TRACE("meters_per_unit " + std::to_string(unit));
        DeformerSettings s;
        s.model = Model::metal;
        s.metal.meters_per_unit = unit;
        s.metal.tip_load = 3.0f;
        CpuDeformer cpu(bar.view(), s);
        vk::VulkanDeformer gpu(ctx_, bar.view(), s);
        std::vector<float> t(bar.positions.size(), 1500.0f), p(bar.positions.size(), 0.0f);
        const FieldsView f{t.data(), p.data(), t.size(), FieldDomain::per_vertex};
        cpu.step(f, 0.5f);
        gpu.step(f, 0.5f);
        StageData g;
        gpu.read_stages(g);
        float scale = 1e-3f;
        for (const glm::vec2& d : cpu.stages().drive) {
            EXPECT_TRUE(std::isfinite(d.x) && std::isfinite(d.y));
            scale = std::max({scale, std::abs(d.x), std::abs(d.y)});
        }
        for (const glm::vec2& d : g.drive) EXPECT_TRUE(std::isfinite(d.x) && std::isfinite(d.y));
        expect_close("drive", g.drive, cpu.stages().drive, 1e-5f * scale);
    }
}

}  // namespace
}  // namespace simffd::gpu_test
