// Stage-by-stage parity of the Vulkan backend with the CPU reference (docs/design.md §7) over a
// multi-step burn, for the match and the sheet, with per-vertex and per-triangle fields.
//
// Each step is checked twice: every stage against the CPU function fed the GPU's own input
// to that stage (isolating the kernel), and end to end against CpuDeformer.
// Tolerances (why the results are not bit-exact): averaging, drive and accumulation run the
// same float operations in the same order, so they agree to a few ulps (only fused
// multiply-adds a driver may form differ); the lattice stages use the driver's sin/cos/sqrt,
// whose last bits differ from libm's, and the match chain composes up to N rotations; apply
// interpolates that lattice. Position tolerances are therefore relative to the object size
// (the lattice's largest extent), normals absolute (unit vectors).
#include <cstdio>

#include <glm/gtc/matrix_transform.hpp>

#include <simffd/detail/shared_math.hpp>

#include "gpu_test_support.hpp"

namespace simffd::gpu_test {
namespace {

struct Scenario {
    Mesh mesh;
    DeformerSettings settings;
    float (*side)(glm::vec3);  // where it is hotter, about −1..1
    FieldDomain domain = FieldDomain::per_vertex;
    int steps = 6;
    float dt = 0.1f;
};

// The matchstick lies along +x with +z up: a hotter top bends it up (and the burn goes on).
float match_side(glm::vec3 p) {
    return p.z / 0.11f;
}
// The sheet: a hotter top (z > 0) in a blob around (2, 1) crumples it.
float sheet_side(glm::vec3 p) {
    const float blob =
        std::exp(-0.15f * ((p.x - 2.0f) * (p.x - 2.0f) + (p.y - 1.0f) * (p.y - 1.0f)));
    return (p.z > 0.0f ? 1.0f : -1.0f) * blob;
}

Scenario match_scenario(std::size_t vertices) {
    Scenario s;
    s.mesh = make_matchstick(vertices);
    s.settings.model = Model::match;
    s.settings.match.cells = 20;
    s.settings.match.anchor = Anchor::start;
    s.settings.relax.tau = 0.01f;  // small, so relaxation has springs to act on
    s.settings.relax.iterations = 8;
    // An object-to-world transform with rotation, non-uniform scale and translation.
    glm::mat4 m = glm::translate(glm::mat4(1.0f), glm::vec3(1.0f, -2.0f, 0.5f));
    m = glm::rotate(m, 0.4f, glm::normalize(glm::vec3(0.2f, 1.0f, 0.3f)));
    s.settings.object_to_world = glm::scale(m, glm::vec3(1.5f, 1.0f, 0.8f));
    s.side = match_side;
    return s;
}

Scenario sheet_scenario(std::size_t vertices) {
    Scenario s;
    s.mesh = make_sheet(vertices);
    s.settings.model = Model::sheet;
    s.settings.sheet.cells_x = 12;
    s.settings.sheet.cells_y = 10;
    s.settings.sheet.alpha = 1.5e-3f;  // 2e-3 over-stretches to 2.7x, where relaxation jumps
    s.settings.relax.tau = 0.02f;
    s.settings.relax.iterations = 8;
    s.side = sheet_side;
    return s;
}

Fields fields_for(const Scenario& s, int step) {
    const std::vector<glm::vec3> points =
        s.domain == FieldDomain::per_vertex ? s.mesh.positions : triangle_centroids(s.mesh);
    return burn_fields(points, s.side, step, 1234u);
}

// What the CPU reference computes for each stage when fed the GPU's own input to that
// stage (the previous stage's GPU output): comparing against it isolates each kernel from
// the differences it inherits.
StageData cpu_stages_from_gpu_inputs(const CpuDeformer& cpu, const Scenario& s, const Fields& f,
                                     const StageData& gpu,
                                     const std::vector<glm::vec2>& gpu_previous_state,
                                     const std::vector<glm::vec3>& gpu_previous_lattice) {
    const Binding& b = cpu.binding();
    const MeshView mesh = cpu.rest_mesh();
    StageData e;
    average_faces(b.faces, mesh, f.view(s.domain), e.face_values);
    const bool match = s.settings.model == Model::match;
    if (match)
        match_drive(b.lattice, gpu.face_values, s.settings.match, e.drive);
    else
        sheet_drive(b.lattice, gpu.face_values, s.settings.sheet, e.drive);
    const float limit = match ? s.settings.match.max_angle : s.settings.sheet.max_fold;
    const bool instantaneous =
        match ? s.settings.match.instantaneous : s.settings.sheet.instantaneous;
    e.state.resize(gpu.drive.size());
    const glm::vec2 bend_limits = match ? match_bend_limits(b.lattice, s.settings.match) : glm::vec2(0.0f);
    for (std::size_t c = 0; c < e.state.size(); ++c) {
        for (int a = 0; a < 2; ++a)
            e.state[c][a] = shared::simffd_accumulate(gpu_previous_state[c][a], gpu.drive[c][a],
                                                      s.dt, limit, instantaneous);
        e.state[c] = shared::simffd_limit_bend(e.state[c], bend_limits);
    }
    if (match)
        match_lattice(b.lattice, gpu.state, s.settings.match.anchor, s.settings.relax.tau,
                     e.lattice_deformed);
    else if (s.settings.sheet.method == SheetMethod::springs) {  // warm start, as the deformer
        e.lattice_deformed = gpu_previous_lattice;
        sheet_springs(b.lattice, b.springs, gpu.state, s.settings.sheet, e.lattice_deformed);
    } else
        sheet_lattice(b.lattice, gpu.state, s.settings.sheet, e.lattice_deformed);
    e.lattice_relaxed = gpu.lattice_deformed;
    relax(b.springs, b.pinned, e.lattice_relaxed, s.settings.relax);
    e.positions.resize(mesh.vertex_count);
    e.normals.resize(mesh.vertex_count);
    VertexOutput out;
    out.positions = &e.positions[0].x;
    out.normals = &e.normals[0].x;
    apply_deformation(b.lattice, gpu.lattice_relaxed, mesh, out, s.settings.object_to_world);
    if (s.settings.normals == NormalMode::smooth)  // from the GPU's own positions
        smooth_normals(b.corners, gpu.positions, mesh, s.settings.object_to_world, e.normals);
    return e;
}

bool is_lavapipe(const vk::Context& ctx) {
    return ctx.device_name().find("llvmpipe") != std::string::npos;
}

void run_parity(const std::shared_ptr<vk::Context>& ctx, const Scenario& s,
                const vk::VulkanDeformerOptions& options = {}) {
    CpuDeformer cpu(s.mesh.view(), s.settings);
    vk::VulkanDeformer gpu(ctx, s.mesh.view(), s.settings, options);
    const float size = object_size(cpu.binding());
    const float world_scale = 1.5f;  // largest scale of object_to_world in these scenarios
    float stage_error[3] = {0, 0, 0},
          end_to_end_error[3] = {0, 0, 0};  // lattice, positions, normals
    StageData g;
    std::vector<glm::vec2> previous_state(cpu.binding().lattice.cell_count(), glm::vec2(0.0f));
    std::vector<glm::vec3> previous_lattice = cpu.binding().rest_lattice;
    for (int step = 0; step < s.steps; ++step) {
        SCOPED_TRACE("step " + std::to_string(step));
        const Fields f = fields_for(s, step);
        cpu.step(f.view(s.domain), s.dt);
        gpu.step(f.view(s.domain), s.dt);
        gpu.read_stages(g);

        // 1. Stage by stage, each kernel against the CPU stage fed the same input.
        const StageData e = cpu_stages_from_gpu_inputs(cpu, s, f, g, previous_state, previous_lattice);
        previous_state = g.state;
        previous_lattice = g.lattice_deformed;
        float max_area = 0.0f, drive_scale = 1e-3f, state_scale = 1e-3f;
        for (const glm::vec4& v : e.face_values) max_area = std::max(max_area, v.z);
        for (std::size_t i = 0; i < e.drive.size(); ++i) {
            drive_scale = std::max({drive_scale, std::abs(e.drive[i].x), std::abs(e.drive[i].y)});
            state_scale = std::max({state_scale, std::abs(e.state[i].x), std::abs(e.state[i].y)});
        }
        // Face values (T [K], dP/dt [1/s], area, 0), drive, state: the same sums in the same
        // order, so a few ulps of their magnitude.
        expect_close("face values", g.face_values, e.face_values,
                     glm::vec4(1e-3f, 1e-8f, 1e-6f * max_area, 0.0f));
        // The averaging's reduction order is fixed and shared (FaceBins' blocks): on
        // lavapipe, whose division is correctly rounded and which forms no fused
        // multiply-adds under `precise`, the face values are the CPU's to the bit; other
        // drivers may round OpFDiv within its 2.5 ulp, hence the tolerance above.
        if (is_lavapipe(*ctx)) {
            EXPECT_TRUE(same_bits(g.face_values, e.face_values)) << "face values not bit-exact";
        }
        expect_close("drive", g.drive, e.drive, 1e-5f * drive_scale);
        expect_close("state", g.state, e.state, 1e-5f * state_scale);
        // Lattice stages and apply: 1e-5 of the object size (driver sin/cos/sqrt).
        stage_error[0] = std::max(
            {stage_error[0],
             expect_close("deformed lattice", g.lattice_deformed, e.lattice_deformed, 1e-5f * size),
             expect_close("relaxed lattice", g.lattice_relaxed, e.lattice_relaxed, 1e-5f * size)});
        stage_error[1] = std::max(
            stage_error[1],
            expect_close("positions", g.positions, e.positions, 1e-5f * size * world_scale));
        // Smooth normals from the same positions: the same sums in the same order, a few ulps
        // (a driver's inversesqrt); cof(F) normals: the same formula, 1e-5.
        stage_error[2] =
            std::max(stage_error[2], expect_close("normals", g.normals, e.normals, 1e-5f));
        const StepStats gs = gpu.stats();
        const Binding& b = cpu.binding();
        EXPECT_NEAR(gs.max_stretch_before, max_stretch(b.springs, g.lattice_deformed),
                    1e-6f * gs.max_stretch_before);
        EXPECT_NEAR(gs.max_stretch_after, max_stretch(b.springs, g.lattice_relaxed),
                    1e-6f * gs.max_stretch_after);
        EXPECT_EQ(gs.inverted_tets, count_inverted_tets(b.lattice, g.lattice_relaxed));

        // 2. End to end against the CPU deformer. Looser: the relaxation averages over the
        // springs stretched past (1+τ)·L0, a set that can change when an upstream ulp moves a
        // spring across the threshold, so its output is not continuous in its input; these
        // scenarios keep the jumps below the tolerance (heavily over-stretched lattices may
        // not, whichever backend computes them).
        const StageData& c = cpu.stages();
        end_to_end_error[0] = std::max(end_to_end_error[0],
                                       expect_close("end-to-end relaxed lattice", g.lattice_relaxed,
                                                    c.lattice_relaxed, 5e-5f * size));
        end_to_end_error[1] =
            std::max(end_to_end_error[1], expect_close("end-to-end positions", g.positions,
                                                       c.positions, 5e-5f * size * world_scale));
        // Smooth normals are position differences over an edge: the end-to-end position
        // error (5e-5 of the size) over the shortest edges (~1/200 of it) bounds them.
        end_to_end_error[2] = std::max(
            end_to_end_error[2], expect_close("end-to-end normals", g.normals, c.normals,
                                              s.settings.normals == NormalMode::smooth ? 2e-3f : 5e-4f));
        if (::testing::Test::HasFailure()) break;
    }
    const StepStats cs = cpu.stats();
    // The match's cells turn about pivots moved toward their cooler sides when the bend would
    // stretch a fibre beyond τ (docs/design.md §4): count the GPU's last-step cells where the
    // pivot moved, and the match scenarios must have some (that path is then compared above).
    std::size_t moved_pivots = 0;
    if (s.settings.model == Model::match) {
        const Lattice& l = cpu.binding().lattice;
        for (glm::vec2 b : g.state)
            moved_pivots += shared::simffd_bend_pivot_offset(
                                b, 0.5f * glm::vec2(l.extent.x, l.extent.y), l.cell_size().z,
                                s.settings.relax.tau) != glm::vec2(0.0f);
    }
    std::printf(
        "object size %.3g; max stage error: lattice %.3g, positions %.3g, normals %.3g; "
        "end to end: %.3g, %.3g, %.3g; stretch %.4f -> %.4f\n",
        size, stage_error[0], stage_error[1], stage_error[2], end_to_end_error[0],
        end_to_end_error[1], end_to_end_error[2], cs.max_stretch_before, cs.max_stretch_after);
    // The scenario must actually deform and relax, or the comparison proves little. The match
    // bends without stretching a spring beyond (1+τ), so its relaxation has nothing to do;
    // its premise is the moved pivots instead (the sheet scenarios cover the relaxation).
    if (s.settings.model == Model::match) {
        EXPECT_GT(moved_pivots, 0u) << "premise: some match cell turns about a moved pivot";
        EXPECT_LE(cs.max_stretch_before, 1.0f + s.settings.relax.tau + 1e-5f);
    } else {
        EXPECT_GT(cs.max_stretch_before, 1.0f + s.settings.relax.tau);
    }
}

// Two deformers stepped with the same fields end with the same bits in every stage.
void expect_same_bits_after_steps(vk::VulkanDeformer& a, vk::VulkanDeformer& b, const Scenario& s) {
    for (int step = 0; step < s.steps; ++step) {
        const Fields f = fields_for(s, step);
        a.step(f.view(), s.dt);
        b.step(f.view(), s.dt);
    }
    StageData sa, sb;
    a.read_stages(sa);
    b.read_stages(sb);
    expect_same_bits(sa, sb);
}

class Parity : public GpuTest {};

TEST_F(Parity, MatchStageByStage) {
    run_parity(ctx_, match_scenario(3000));
}

TEST_F(Parity, ThickMatchTurnsAboutMovedPivots) {
    // A matchstick 12× thicker (s/(2h) ≈ 5) under the default τ and the default bend-strain
    // limit, heated for 12 steps: every bent cell's pivot leaves the axis (e > τ), the
    // state saturates at the limit, and both backends build the same lattice.
    Scenario s = match_scenario(2000);
    for (auto& p : s.mesh.positions) p.y *= 12.0f, p.z *= 12.0f;
    s.side = [](glm::vec3 p) { return p.z / (12.0f * 0.11f); };
    s.settings.relax = RelaxParams{};
    s.steps = 12;
    s.dt = 0.5f;
    run_parity(ctx_, s);
}

TEST_F(Parity, MatchPerTriangleFieldsAndMiddleAnchor) {
    Scenario s = match_scenario(2000);
    s.domain = FieldDomain::per_triangle;
    s.settings.match.anchor = Anchor::middle;
    s.settings.match.max_angle = 0.02f;
    run_parity(ctx_, s);
}

TEST_F(Parity, SheetStageByStage) {
    run_parity(ctx_, sheet_scenario(3000));
}

TEST_F(Parity, SheetRandomAxesGaussianWindow) {
    Scenario s = sheet_scenario(2000);
    s.settings.sheet.axis_policy = FoldAxisPolicy::random;
    s.settings.sheet.seed = 7;
    s.settings.sheet.window = FoldWindow::gaussian;
    s.domain = FieldDomain::per_triangle;
    run_parity(ctx_, s);
}

// Issue 13.1: hinge folds about axes at any angle (the general lattice kernel), and the
// literal eq. 4–6 with such axes.
TEST_F(Parity, SheetHingeAnyAngleAxes) {
    Scenario s = sheet_scenario(3000);
    s.settings.sheet.fold_mode = FoldMode::hinge;
    s.settings.sheet.axis_policy = FoldAxisPolicy::angle;
    s.settings.sheet.seed = 9;
    s.settings.sheet.lift = 12.0f;
    s.settings.sheet.falloff = 2.5f;
    s.settings.sheet.reach = 2.5f;
    run_parity(ctx_, s);
}

TEST_F(Parity, SheetLiteralAnyAngleAxesGaussian) {
    Scenario s = sheet_scenario(2000);
    s.settings.sheet.axis_policy = FoldAxisPolicy::angle;
    s.settings.sheet.window = FoldWindow::gaussian;
    s.settings.sheet.falloff = 1.0f;
    s.settings.sheet.alpha = 1e-3f;  // below the stretch where relaxation's active set jumps
    s.domain = FieldDomain::per_triangle;
    run_parity(ctx_, s);
}

// Issue 13.2: the spring model (spring_model.comp), warm-started across the steps.
TEST_F(Parity, SheetSpringModel) {
    Scenario s = sheet_scenario(3000);
    s.settings.sheet.method = SheetMethod::springs;
    s.settings.sheet.contraction = 4.0f;
    s.settings.sheet.spring_iterations = 24;
    run_parity(ctx_, s);
}

// Chunked bindings (tiny binding cap) must give exactly what one binding gives, and match
// the CPU: a ~50k-vertex mesh split into several apply and averaging dispatches.
TEST_F(Parity, LargeMeshSplitsBindingsIntoChunks) {
    Scenario s = match_scenario(50000);
    s.settings.normals = NormalMode::tet;  // smooth: the next test (world positions bound whole)
    s.steps = 2;
    s.settings.relax.tau = 1e-4f;
    vk::VulkanDeformerOptions chunked;
    chunked.max_binding_bytes = 256 * 1024;
    {
        vk::VulkanDeformer whole(ctx_, s.mesh.view(), s.settings);
        vk::VulkanDeformer split(ctx_, s.mesh.view(), s.settings, chunked);
        EXPECT_EQ(whole.vertex_chunk_count(), 1u);
        EXPECT_EQ(whole.bin_chunk_count(), 1u);
        EXPECT_GT(split.vertex_chunk_count(), 3u);
        EXPECT_GT(split.bin_chunk_count(), 3u);
        expect_same_bits_after_steps(whole, split, s);
    }
    run_parity(ctx_, s, chunked);
}


// Smooth normals with chunked bindings: the corner table is split per vertex chunk (and the
// chunks further where their corners exceed a binding); the result is the same bits.
TEST_F(Parity, SmoothNormalsSplitCornerTableIntoChunks) {
    Scenario s = match_scenario(20000);
    s.steps = 2;
    vk::VulkanDeformerOptions chunked;
    chunked.max_binding_bytes = 256 * 1024;  // world positions (240 kB) still fit whole
    vk::VulkanDeformer whole(ctx_, s.mesh.view(), s.settings);
    vk::VulkanDeformer split(ctx_, s.mesh.view(), s.settings, chunked);
    EXPECT_GT(split.vertex_chunk_count(), 3u);  // by the corners (~1 MB), not the rest vertices
    expect_same_bits_after_steps(whole, split, s);
}

// cof(F) normals (NormalMode::tet) stage by stage too.
TEST_F(Parity, TetNormalsStageByStage) {
    Scenario s = sheet_scenario(2500);
    s.settings.normals = NormalMode::tet;
    run_parity(ctx_, s);
}

}  // namespace
}  // namespace simffd::gpu_test

namespace simffd::gpu_test {
namespace {

// The size claim of vulkan.hpp: more than 2^24 vertices with the device's own binding limit
// (on lavapipe, 128 MiB: several chunks). Minutes and gigabytes, so not part of the suite:
// run with --gtest_also_run_disabled_tests --gtest_filter=Scale.*
class Scale : public GpuTest {};
TEST_F(Scale, DISABLED_SeventeenMillionVertices) {
    Scenario s = match_scenario(17'000'000);
    ASSERT_GT(s.mesh.positions.size(), std::size_t(1) << 24);
    vk::VulkanDeformer gpu(ctx_, s.mesh.view(), s.settings);
    std::printf("%zu vertices, %zu triangles: %zu apply chunks, %zu averaging chunks\n",
                s.mesh.positions.size(), s.mesh.indices.size() / 3, gpu.vertex_chunk_count(),
                gpu.bin_chunk_count());
    for (int step = 0; step < 2; ++step) gpu.step(fields_for(s, step).view(), s.dt);
    std::printf("timings: total %.1f ms (apply %.1f ms)\n", gpu.timings().total_ms,
                gpu.timings().apply_ms);
    StageData g;
    gpu.read_stages(g);
    // Every 997th vertex against the CPU apply of the GPU's relaxed lattice.
    const Binding& b = gpu.binding();
    const glm::mat4& m = s.settings.object_to_world;
    std::vector<glm::vec3> got, want;
    for (std::size_t v = 0; v < s.mesh.positions.size(); v += 997) {
        got.push_back(g.positions[v]);
        want.push_back(glm::vec3(
            m * glm::vec4(deform_point(b.lattice, g.lattice_relaxed, s.mesh.positions[v]), 1.0f)));
    }
    got.push_back(g.positions.back());
    want.push_back(glm::vec3(
        m * glm::vec4(deform_point(b.lattice, g.lattice_relaxed, s.mesh.positions.back()), 1.0f)));
    expect_close("sampled positions", got, want, 2e-5f * object_size(b) * 1.5f);
}

}  // namespace
}  // namespace simffd::gpu_test
