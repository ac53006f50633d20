// The batch maps of docs/design.md §8 on the Vulkan backend against the CPU ones: the forward map
// against simffd::map_rest_to_world, the inverse against simffd::InverseMap (same tables,
// uploaded unchanged), round trips rest → world → rest on a bent match and a crumpled
// sheet after a few steps with random fields, an object-to-world transform, outside and
// non-finite points, chunked point buffers.
//
// Tolerances (why the results are not bit-exact): both backends evaluate the same formulas
// on the same lattice (the GPU's own relaxed lattice, read back), but the driver may fuse
// multiply-adds and the CPU forward map applies object_to_world to the lattice before
// interpolating (the GPU after), so positions differ by float rounding: bounded here by
// 1e-5 of the object size (the lattice's largest extent) times the transform's largest
// scale — the apply stage's tolerance in test_parity.cpp. The inverse's inside flag may
// differ where the best smallest barycentric coordinate is within rounding of the −1e-5
// threshold: allowed only within 1e-4 (barycentric) of a tet face, checked by a
// double-precision brute force over every tet.
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include <glm/gtc/matrix_transform.hpp>

#include "gpu_test_support.hpp"

namespace simffd::gpu_test {
namespace {

constexpr float kWorldScale = 1.5f;  // largest scale of object_to_world() below

glm::mat4 object_to_world() {
    glm::mat4 m = glm::translate(glm::mat4(1.0f), glm::vec3(1.0f, -2.0f, 0.5f));
    m = glm::rotate(m, 0.4f, glm::normalize(glm::vec3(0.2f, 1.0f, 0.3f)));
    return glm::scale(m, glm::vec3(1.5f, 1.0f, 0.8f));
}

struct Scenario {
    Mesh mesh;
    DeformerSettings settings;
    int steps = 5;
    float dt = 0.1f;
};

// A match bent up by a burn with a hotter top, in both lattice axes by the noise.
Scenario bent_match(int cells = 20) {
    Scenario s;
    s.mesh = make_matchstick(2000);
    s.settings.model = Model::match;
    s.settings.match.cells = cells;
    s.settings.match.alpha = 1e-3f;
    s.settings.relax.tau = 0.01f;
    s.settings.relax.iterations = 8;
    s.settings.object_to_world = object_to_world();
    return s;
}

// A sheet crumpled by uniformly random fields (every cell folds its own way).
Scenario crumpled_sheet() {
    Scenario s;
    s.mesh = make_sheet(2000);
    s.settings.model = Model::sheet;
    s.settings.sheet.cells_x = 12;
    s.settings.sheet.cells_y = 10;
    s.settings.sheet.alpha = 4e-3f;
    s.settings.relax.tau = 0.02f;
    s.settings.relax.iterations = 8;
    s.settings.object_to_world = object_to_world();
    return s;
}

// Random fields: uniform temperature and pyrolysis rate per vertex (above the thresholds
// mostly), with a hotter top (+z) for the match so that it bends on the whole.
Fields random_fields(const Scenario& s, int step) {
    std::mt19937 gen(4321u + 17u * unsigned(step));
    std::uniform_real_distribution<float> t(500.0f, 900.0f), r(0.0f, 0.02f);
    Fields f;
    for (const glm::vec3& p : s.mesh.positions) {
        const float top = s.settings.model == Model::match ? 150.0f * p.z / 0.11f : 0.0f;
        f.temperature.push_back(t(gen) + top);
        f.rate.push_back(r(gen));
    }
    return f;
}

void run_steps(vk::VulkanDeformer& gpu, const Scenario& s) {
    for (int step = 0; step < s.steps; ++step) gpu.step(random_fields(s, step).view(), s.dt);
}

// Rest points uniformly in the lattice box grown by `grow` of its extent on every side
// (grow < 0: shrunk, strictly inside).
std::vector<glm::vec3> rest_points(const Lattice& l, std::size_t n, float grow, unsigned seed) {
    std::mt19937 gen(seed);
    std::uniform_real_distribution<float> u(-grow, 1.0f + grow);
    std::vector<glm::vec3> out(n);
    for (auto& p : out)
        p = l.frame.origin + u(gen) * l.extent.x * l.frame.x + u(gen) * l.extent.y * l.frame.y +
            u(gen) * l.extent.z * l.frame.z;
    return out;
}

// Rest points on the lattice's cell faces (one grid coordinate an integer): interior faces
// are shared by two cells' tets (ties), and points on the boundary faces are pushed out by
// `push` cells, to sit at the inside threshold of the inverse map.
std::vector<glm::vec3> rest_points_on_faces(const Lattice& l, std::size_t n, float push,
                                            unsigned seed) {
    std::mt19937 gen(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    const glm::vec3 h = l.cell_size();
    const glm::vec3 axes[3] = {l.frame.x, l.frame.y, l.frame.z};
    std::vector<glm::vec3> out(n);
    for (std::size_t i = 0; i < n; ++i) {
        glm::vec3 grid = glm::vec3(u(gen), u(gen), u(gen)) * glm::vec3(l.cells);
        const int a = int(i % 3);
        const int k = std::min(int(u(gen) * float(l.cells[a] + 1)), l.cells[a]);
        grid[a] = float(k) + (k == 0 ? -push : k == l.cells[a] ? push : 0.0f);
        out[i] = l.frame.origin;
        for (int c = 0; c < 3; ++c) out[i] += grid[c] * h[c] * axes[c];
    }
    return out;
}

std::vector<glm::vec3> cpu_forward(const Binding& b, const std::vector<glm::vec3>& lattice,
                                   const glm::mat4& to_world, const std::vector<glm::vec3>& rest) {
    std::vector<glm::vec3> world(rest.size());
    map_rest_to_world(b.lattice, lattice, to_world, rest, world, 2);
    return world;
}

// The largest smallest barycentric coordinate of object-space point p over every tet, in
// double: >= 0 inside the deformed lattice, its magnitude the distance to the nearest face
// in barycentric units (for points near the lattice).
double best_min_barycentric(const InverseMapTables& t, const std::vector<glm::vec3>& lattice,
                            glm::dvec3 p) {
    double best = -std::numeric_limits<double>::infinity();
    for (std::size_t e = 0; e < t.tet_vertices.size(); ++e) {
        const glm::uvec4 v = t.tet_vertices[e];
        const glm::dvec3 a = glm::dvec3(lattice[v[0]]);
        const glm::dmat3 edges{glm::dvec3(lattice[v[1]]) - a, glm::dvec3(lattice[v[2]]) - a,
                               glm::dvec3(lattice[v[3]]) - a};
        if (glm::determinant(edges) == 0.0) continue;
        const glm::dvec3 l = glm::inverse(edges) * (p - a);
        best = std::max(best, std::min({1.0 - l.x - l.y - l.z, l.x, l.y, l.z}));
    }
    return best;
}

// For an outside point whose GPU and CPU rest points differ: both must be extrapolations
// of candidate tets that (nearly) tie for the largest smallest barycentric coordinate, the
// choice flipping on rounding. Returns the gap between the two tets' smallest barycentrics
// (double precision; infinity when a rest point is no tet's extrapolation), relative to the
// larger magnitude of the two (at least 1).
double tie_gap(const InverseMapTables& t, const std::vector<glm::vec3>& lattice, glm::dvec3 p,
               glm::vec3 rest_a, glm::vec3 rest_b, float tolerance) {
    double m_a = -std::numeric_limits<double>::infinity(), m_b = m_a;
    for (std::size_t e = 0; e < t.tet_vertices.size(); ++e) {
        const glm::uvec4 v = t.tet_vertices[e];
        const glm::dvec3 a = glm::dvec3(lattice[v[0]]);
        const glm::dmat3 edges{glm::dvec3(lattice[v[1]]) - a, glm::dvec3(lattice[v[2]]) - a,
                               glm::dvec3(lattice[v[3]]) - a};
        if (glm::determinant(edges) == 0.0) continue;
        const glm::dvec3 l = glm::inverse(edges) * (p - a);
        const glm::dvec4 w(1.0 - l.x - l.y - l.z, l.x, l.y, l.z);
        const double m = std::min({w.x, w.y, w.z, w.w});
        glm::dvec3 r(0.0);
        for (int c = 0; c < 4; ++c) r += glm::dvec3(t.rest_vertices[v[c]]) * w[c];
        if (glm::length(r - glm::dvec3(rest_a)) <= tolerance) m_a = std::max(m_a, m);
        if (glm::length(r - glm::dvec3(rest_b)) <= tolerance) m_b = std::max(m_b, m);
    }
    return std::abs(m_a - m_b) / std::max({1.0, std::abs(m_a), std::abs(m_b)});
}

class Maps : public GpuTest {};

// Forward: GPU vs simffd::map_rest_to_world on the GPU's own relaxed lattice, for points in
// and around the lattice (affine extrapolation outside), at several steps.
void expect_forward_matches_cpu(const std::shared_ptr<vk::Context>& ctx, const Scenario& s) {
    vk::VulkanDeformer gpu(ctx, s.mesh.view(), s.settings);
    const Binding& b = gpu.binding();
    const std::vector<glm::vec3> rest = rest_points(b.lattice, 3000, 0.25f, 3);
    std::vector<glm::vec3> world(rest.size());
    float worst = 0.0f;
    StageData g;
    for (int step = 0; step <= s.steps; ++step) {
        SCOPED_TRACE("step " + std::to_string(step));
        if (step > 0) gpu.step(random_fields(s, step - 1).view(), s.dt);  // step 0: rest
        gpu.map_rest_to_world(rest, world);
        gpu.read_stages(g);
        worst = std::max(worst, expect_close("forward map", world,
                                             cpu_forward(b, g.lattice_relaxed,
                                                         s.settings.object_to_world, rest),
                                             1e-5f * object_size(b) * kWorldScale));
    }
    std::printf("forward map: object size %.3g, max |gpu - cpu| %.3g (%.2g of the size)\n",
                object_size(b), worst, worst / object_size(b));
}

TEST_F(Maps, ForwardMatchesCpuOnBentMatch) {
    expect_forward_matches_cpu(ctx_, bent_match());
}

TEST_F(Maps, ForwardMatchesCpuOnCrumpledSheet) {
    expect_forward_matches_cpu(ctx_, crumpled_sheet());
}

// Inverse: GPU vs simffd::InverseMap built from the GPU's own relaxed lattice, for world
// points inside (images of rest points), around the deformed lattice (both) and far away.
void expect_inverse_matches_cpu(const std::shared_ptr<vk::Context>& ctx, const Scenario& s) {
    vk::VulkanDeformer gpu(ctx, s.mesh.view(), s.settings);
    const Binding& b = gpu.binding();
    const float size = object_size(b);
    const glm::mat4 to_world = s.settings.object_to_world;
    const glm::dmat4 to_object = glm::inverse(glm::dmat4(to_world));
    float worst_inside = 0.0f, worst_outside = 0.0f;
    std::size_t inside_count = 0, outside_count = 0, flag_differences = 0, ties = 0;
    double worst_gap = 0.0;
    // Outside, the extrapolation grows with the distance (far points reach ~5 sizes).
    const float outside_tolerance = 1e-4f * size;
    StageData g;
    for (int step = 0; step < s.steps; ++step) {
        gpu.step(random_fields(s, step).view(), s.dt);
        if (step % 2 == 1) continue;  // the tables are rebuilt per step: query steps 0, 2, 4
        SCOPED_TRACE("step " + std::to_string(step));
        gpu.read_stages(g);
        // Images of rest points inside, and of points around and far from the lattice.
        std::vector<glm::vec3> world =
            cpu_forward(b, g.lattice_relaxed, to_world, rest_points(b.lattice, 2000, -0.01f, 5));
        for (const glm::vec3& p : cpu_forward(b, g.lattice_relaxed, to_world,
                                              rest_points(b.lattice, 2000, 0.3f, 6)))
            world.push_back(p);
        for (const glm::vec3& p : cpu_forward(b, g.lattice_relaxed, to_world,
                                              rest_points(b.lattice, 200, 2.0f, 7)))
            world.push_back(p);
        for (const glm::vec3& p : cpu_forward(b, g.lattice_relaxed, to_world,
                                              rest_points_on_faces(b.lattice, 1000, 1e-5f, 8)))
            world.push_back(p);

        std::vector<glm::vec3> rest_gpu(world.size()), rest_cpu(world.size());
        std::vector<std::uint8_t> in_gpu(world.size()), in_cpu(world.size());
        gpu.map_world_to_rest(world, rest_gpu, in_gpu);
        const InverseMap cpu(b.lattice, g.lattice_relaxed, to_world);
        cpu.map_batch(world, rest_cpu, in_cpu, 2);
        const InverseMapTables tables = cpu.tables();

        std::vector<glm::vec3> gi, ci, go, co;  // inside / outside by both
        for (std::size_t i = 0; i < world.size(); ++i) {
            const glm::dvec3 p(to_object * glm::dvec4(glm::dvec3(world[i]), 1.0));
            if (!in_gpu[i] && !in_cpu[i] &&
                glm::length(rest_gpu[i] - rest_cpu[i]) > outside_tolerance) {
                // Outside, a near-tie between two candidates may go either way.
                ++ties;
                const double gap = tie_gap(tables, g.lattice_relaxed, p, rest_gpu[i],
                                           rest_cpu[i], 0.1f * outside_tolerance);
                EXPECT_LE(gap, 1e-5) << "outside point " << i << ": gpu rest (" << rest_gpu[i].x
                                     << ", " << rest_gpu[i].y << ", " << rest_gpu[i].z
                                     << ") cpu (" << rest_cpu[i].x << ", " << rest_cpu[i].y
                                     << ", " << rest_cpu[i].z << ") are not a near-tie";
                worst_gap = std::max(worst_gap, gap);
                continue;
            }
            if (in_gpu[i] != in_cpu[i]) {
                ++flag_differences;
                const double m = best_min_barycentric(tables, g.lattice_relaxed, p);
                EXPECT_LE(std::abs(m), 1e-4)
                    << "point " << i << " (" << world[i].x << ", " << world[i].y << ", "
                    << world[i].z << "): gpu inside " << int(in_gpu[i]) << ", cpu "
                    << int(in_cpu[i]) << ", but it is " << m << " (barycentric) from a face";
                continue;
            }
            (in_gpu[i] ? gi : go).push_back(rest_gpu[i]);
            (in_gpu[i] ? ci : co).push_back(rest_cpu[i]);
        }
        inside_count += gi.size();
        outside_count += go.size();
        worst_inside = std::max(worst_inside, expect_close("inverse map, inside points", gi, ci,
                                                           1e-5f * size));
        worst_outside = std::max(worst_outside, expect_close("inverse map, outside points", go,
                                                             co, outside_tolerance));
        // Every image of a rest point inside the lattice is found inside.
        for (std::size_t i = 0; i < 2000; ++i)
            EXPECT_EQ(in_gpu[i], 1u) << "image of an inside rest point " << i << " is outside";
    }
    std::printf("inverse map: %zu inside, %zu outside, %zu flag differences at faces, %zu "
                "outside near-ties (largest gap %.2g); max |gpu - cpu| inside %.3g (%.2g of the "
                "size), outside %.3g\n",
                inside_count, outside_count, flag_differences, ties, worst_gap, worst_inside,
                worst_inside / size, worst_outside);
    EXPECT_GT(outside_count, 1000u) << "the test needs outside points";
}

TEST_F(Maps, InverseMatchesCpuOnBentMatch) {
    expect_inverse_matches_cpu(ctx_, bent_match());
}

TEST_F(Maps, InverseMatchesCpuOnCrumpledSheet) {
    expect_inverse_matches_cpu(ctx_, crumpled_sheet());
}

// rest → world → rest, both on the GPU, for points strictly inside the lattice.
void expect_round_trip(const std::shared_ptr<vk::Context>& ctx, const Scenario& s) {
    vk::VulkanDeformer gpu(ctx, s.mesh.view(), s.settings);
    run_steps(gpu, s);
    const Binding& b = gpu.binding();
    ASSERT_EQ(gpu.stats().inverted_tets, 0u) << "the test needs a valid lattice";
    StageData g;
    gpu.read_stages(g);
    float moved = 0.0f;  // the scenario must deform, or a round trip proves little
    for (std::size_t v = 0; v < g.lattice_relaxed.size(); ++v)
        moved = std::max(moved, glm::length(g.lattice_relaxed[v] - b.rest_lattice[v]));
    EXPECT_GT(moved, 0.05f * object_size(b)) << "the lattice barely deformed";

    const std::vector<glm::vec3> rest = rest_points(b.lattice, 4000, -0.02f, 11);
    std::vector<glm::vec3> world(rest.size()), back(rest.size());
    std::vector<std::uint8_t> inside(rest.size());
    gpu.map_rest_to_world(rest, world);
    gpu.map_world_to_rest(world, back, inside);
    for (std::size_t i = 0; i < rest.size(); ++i)
        EXPECT_EQ(inside[i], 1u) << "point " << i << " lies in the lattice but was reported outside";
    const float worst = expect_close("round trip", back, rest, 2e-5f * object_size(b));
    std::printf("round trip: lattice moved up to %.3g (object size %.3g); max |back - rest| "
                "%.3g (%.2g of the size)\n",
                moved, object_size(b), worst, worst / object_size(b));
}

TEST_F(Maps, RoundTripOnBentMatch) {
    expect_round_trip(ctx_, bent_match());
}

TEST_F(Maps, RoundTripOnCrumpledSheet) {
    expect_round_trip(ctx_, crumpled_sheet());
}

// Outside points, as documented: after reset() the lattice is the rest lattice (affine), so
// the extrapolation of any candidate tet is exact, and such points are reported outside.
// A non-finite point maps to NaN, outside.
TEST_F(Maps, OutsidePointsAreReportedAndExtrapolated) {
    const Scenario s = bent_match(8);
    vk::VulkanDeformer gpu(ctx_, s.mesh.view(), s.settings);
    run_steps(gpu, s);
    gpu.reset();
    const Binding& b = gpu.binding();
    const Lattice& l = b.lattice;
    std::vector<glm::vec3> rest_far;
    const glm::vec3 axes[3] = {l.frame.x, l.frame.y, l.frame.z};
    const glm::vec3 centre = l.frame.origin + 0.5f * l.extent.x * l.frame.x +
                             0.5f * l.extent.y * l.frame.y + 0.5f * l.extent.z * l.frame.z;
    for (float t : {-1.5f, -0.6f, 0.7f, 3.0f})  // beyond the lattice along each axis
        for (int a = 0; a < 3; ++a) rest_far.push_back(centre + t * l.extent[a] * axes[a]);
    std::vector<glm::vec3> world(rest_far.size());
    for (std::size_t i = 0; i < world.size(); ++i)
        world[i] = glm::vec3(s.settings.object_to_world * glm::vec4(rest_far[i], 1.0f));
    const float nan = std::numeric_limits<float>::quiet_NaN();
    world.push_back(glm::vec3(nan, 0.0f, 0.0f));
    world.push_back(glm::vec3(0.0f, std::numeric_limits<float>::infinity(), 0.0f));
    std::vector<glm::vec3> back(world.size());
    std::vector<std::uint8_t> inside(world.size(), 7);
    gpu.map_world_to_rest(world, back, inside);
    for (std::size_t i = 0; i < rest_far.size(); ++i) {
        EXPECT_EQ(inside[i], 0u) << "far point " << i << " reported inside";
        EXPECT_LT(glm::length(back[i] - rest_far[i]), 1e-4f * object_size(b) * 4.0f)
            << "far point " << i;
    }
    for (std::size_t i = rest_far.size(); i < world.size(); ++i) {
        EXPECT_EQ(inside[i], 0u);
        EXPECT_TRUE(std::isnan(back[i].x) && std::isnan(back[i].y) && std::isnan(back[i].z));
    }
    // The CPU map says the same.
    const InverseMap cpu(l, b.rest_lattice, s.settings.object_to_world);
    std::vector<glm::vec3> back_cpu(world.size());
    std::vector<std::uint8_t> inside_cpu(world.size());
    cpu.map_batch(world, back_cpu, inside_cpu, 1);
    EXPECT_EQ(inside_cpu, inside);
    for (std::size_t i = rest_far.size(); i < world.size(); ++i) EXPECT_TRUE(std::isnan(back_cpu[i].x));
    back_cpu.resize(rest_far.size());
    back.resize(rest_far.size());
    expect_close("outside points, gpu vs cpu", back, back_cpu, 1e-4f * object_size(b));
}

// Point buffers split into several bindings give the same bits as one binding; buffers
// grow across calls and a smaller call after a larger one reuses them.
TEST_F(Maps, ChunkedPointBuffersGiveTheSameBits) {
    Scenario s = bent_match(12);
    s.settings.normals = NormalMode::tet;  // smooth normals bind all world positions at once
    vk::VulkanDeformerOptions tiny;
    tiny.max_binding_bytes = 16384;  // 1024 points a chunk
    vk::VulkanDeformer whole(ctx_, s.mesh.view(), s.settings);
    vk::VulkanDeformer split(ctx_, s.mesh.view(), s.settings, tiny);
    run_steps(whole, s);
    run_steps(split, s);
    const Lattice& l = whole.binding().lattice;
    for (std::size_t n : {std::size_t(700), std::size_t(5000), std::size_t(1500)}) {
        SCOPED_TRACE(std::to_string(n) + " points");
        const std::vector<glm::vec3> rest = rest_points(l, n, 0.2f, unsigned(n));
        std::vector<glm::vec3> wa(n), wb(n), ra(n), rb(n);
        std::vector<std::uint8_t> ia(n), ib(n);
        whole.map_rest_to_world(rest, wa);
        split.map_rest_to_world(rest, wb);
        EXPECT_TRUE(same_bits(wa, wb)) << "forward map differs";
        whole.map_world_to_rest(wa, ra, ia);
        split.map_world_to_rest(wa, rb, ib);
        EXPECT_TRUE(same_bits(ra, rb)) << "inverse map differs";
        EXPECT_EQ(ia, ib);
        // Twice in the same step: the cached tables give the same answer.
        split.map_world_to_rest(wa, rb, {});
        EXPECT_TRUE(same_bits(ra, rb)) << "second inverse call differs";
    }
}

TEST_F(Maps, RejectsMismatchedSizes) {
    const Scenario s = bent_match(6);
    vk::VulkanDeformer gpu(ctx_, s.mesh.view(), s.settings);
    std::vector<glm::vec3> a(4), b(3);
    std::vector<std::uint8_t> flags(3);
    EXPECT_THROW(gpu.map_rest_to_world(a, b), Error);
    EXPECT_THROW(gpu.map_world_to_rest(a, b), Error);
    std::vector<glm::vec3> c(4);
    EXPECT_THROW(gpu.map_world_to_rest(a, c, flags), Error);
    gpu.map_rest_to_world({}, {});  // nothing to do
    gpu.map_world_to_rest({}, {}, {});
}

}  // namespace
}  // namespace simffd::gpu_test
