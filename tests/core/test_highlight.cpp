// Model::highlight (issue 14.4, docs/design.md §11): cells where the field is high grow, the
// rest shrink; eased in over ramp_time; neutral where there is no surface or the field sits
// at mid-range; the keep-bounds mode keeps the lattice on its rest planes and the mesh in
// its rest box.
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include <simffd/detail/shared_math.hpp>

#include "test_util.hpp"

namespace simffd::shared {
#include "highlight_shared.glsl"
}  // namespace simffd::shared

namespace {

using namespace simffd;
using namespace simffd_test;

// A UV sphere of radius 1 about `c`: a closed surface crossing many cells.
Mesh sphere(int rings, glm::vec3 c = glm::vec3(0.0f)) {
    const int segments = 2 * rings;
    std::vector<glm::vec3> p;
    std::vector<std::uint32_t> idx;
    const float pi = 3.14159265f;
    for (int i = 0; i <= rings; ++i)
        for (int j = 0; j <= segments; ++j) {
            const float t = pi * float(i) / float(rings), f = 2.0f * pi * float(j) / float(segments);
            p.push_back(c + glm::vec3(std::sin(t) * std::cos(f), std::sin(t) * std::sin(f), std::cos(t)));
        }
    const auto at = [&](int i, int j) { return std::uint32_t(i * (segments + 1) + j); };
    for (int i = 0; i < rings; ++i)
        for (int j = 0; j < segments; ++j)
            idx.insert(idx.end(), {at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    return make_mesh(std::move(p), std::move(idx));
}

DeformerSettings highlight_settings(bool keep_bounds = false) {
    DeformerSettings s;
    s.model = Model::highlight;
    s.highlight.cells = {6, 6, 6};
    s.highlight.low = -1.0f, s.highlight.high = 1.0f;  // the sphere's height range
    s.highlight.gain = 1.5f;
    s.highlight.ramp_time = 1.0f;
    s.highlight.keep_bounds = keep_bounds;
    s.relax.tau = 10.0f;  // growth is the point; relaxation only guards a runaway
    s.normals = NormalMode::tet;
    return s;
}

std::vector<float> heights(const Mesh& m) {
    std::vector<float> z;
    for (const glm::vec3& p : m.positions) z.push_back(p.z);
    return z;
}

FieldsView view(const std::vector<float>& field) {
    return {field.data(), field.data(), field.size(), FieldDomain::per_vertex};
}

// Per cell: deformed volume / rest volume (the cell's 5 tets).
std::vector<double> volume_change(const CpuDeformer& d) {
    const Lattice& l = d.binding().lattice;
    const std::vector<float> v0 = tet_volumes(l, d.binding().rest_lattice);
    const std::vector<float> v1 = tet_volumes(l, d.stages().lattice_relaxed);
    std::vector<double> r(l.cell_count());
    for (std::size_t c = 0; c < r.size(); ++c) {
        double a = 0, b = 0;
        for (std::size_t t = 5 * c; t < 5 * c + 5; ++t) a += v0[t], b += v1[t];
        r[c] = b / a;
    }
    return r;
}

TEST(Highlight, HighCellsGrowLowCellsShrink) {
    for (bool keep_bounds : {false, true}) {
        SCOPED_TRACE(keep_bounds ? "keep bounds" : "free");
        const Mesh mesh = sphere(24);
        CpuDeformer d(mesh.view(), highlight_settings(keep_bounds));
        const std::vector<float> z = heights(mesh);
        for (int s = 0; s < 6; ++s) d.step(view(z), 0.25f);  // past the 1 s ramp
        const std::vector<double> change = volume_change(d);
        const auto& faces = d.stages().face_values;
        int grown = 0, shrunk = 0;
        for (std::size_t c = 0; c < change.size(); ++c) {
            if (!(faces[c].z > 0.0f)) continue;  // no surface in the cell
            // The top and bottom thirds of the height range: clearly grown / shrunk.
            if (faces[c].x > 1.0f / 3.0f) {
                EXPECT_GT(change[c], 1.2) << "cell " << c;
                ++grown;
            }
            if (faces[c].x < -1.0f / 3.0f) {
                EXPECT_LT(change[c], 0.8) << "cell " << c;
                ++shrunk;
            }
        }
        EXPECT_GT(grown, 8);
        EXPECT_GT(shrunk, 8);
        EXPECT_EQ(d.stats().inverted_tets, 0u);
        // The mesh follows, and stays finite: free, its top rose relative to its bottom (the
        // rest sphere spans 2 in z); keeping the bounds its span is the box's, but the grown
        // top half takes more of it: the rest equator sank below the middle.
        float top = -1e9f, bottom = 1e9f, equator = 0.0f;
        int on_equator = 0;
        for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
            const float pz = d.stages().positions[v].z;
            top = std::max(top, pz), bottom = std::min(bottom, pz);
            if (std::abs(mesh.positions[v].z) < 0.05f) equator += pz, ++on_equator;
        }
        ASSERT_TRUE(std::isfinite(top) && std::isfinite(bottom));
        ASSERT_GT(on_equator, 0);
        equator /= float(on_equator);
        if (keep_bounds)
            EXPECT_NEAR(top - bottom, 2.0f, 1e-3f);
        else
            EXPECT_GT(top - bottom, 2.0f * 1.1f);
        EXPECT_LT(equator, 0.5f * (top + bottom) - 0.05f * (top - bottom));
        std::printf("%s: height %.3f (rest 2), equator %.3f below the middle\n", keep_bounds ? "keep bounds" : "free",
                    top - bottom, 0.5f * (top + bottom) - equator);
    }
}

TEST(Highlight, GrowthEasesInOverTheRampAndThenHolds) {
    const Mesh mesh = sphere(16);
    CpuDeformer d(mesh.view(), highlight_settings());
    const std::vector<float> z = heights(mesh);
    const Lattice& l = d.binding().lattice;
    const std::size_t top = l.vertex_index(3, 3, 6);  // the top face's centre
    std::vector<float> lift;
    for (int s = 0; s < 8; ++s) {
        d.step(view(z), 0.25f);
        lift.push_back(d.stages().lattice_relaxed[top].z - d.binding().rest_lattice[top].z);
        // The clock the state integrates is the elapsed time.
        EXPECT_FLOAT_EQ(d.stages().state[0].y, 0.25f * float(s + 1));
    }
    for (int s = 1; s < 4; ++s) EXPECT_GT(lift[s], lift[s - 1]) << "step " << s;  // growing
    EXPECT_GT(lift[3], 0.05f);
    // A smoothstep: the first quarter moves less than the second.
    EXPECT_LT(lift[0], lift[1] - lift[0]);
    // Past the ramp a static field holds still.
    for (int s = 4; s < 8; ++s) EXPECT_NEAR(lift[s], lift[3], 1e-5f) << "step " << s;
}

// The state's clock stops at SIMFFD_STATE_CAP (10⁴ s); the shown scale must not drift
// when it does: neither over-grow (a sum still growing over a stopped clock) nor fade (a
// sum capped before the clock, |g| > 1). Steps of 1000 s pass the cap after 10 steps.
TEST(Highlight, ShownScaleHoldsPastTheStateCap) {
    const Mesh mesh = sphere(16);
    for (float gain : {1.5f, 6.0f}) {  // |g| up to 0.75 and up to 3
        SCOPED_TRACE("gain " + std::to_string(gain));
        DeformerSettings s = highlight_settings();
        s.highlight.gain = gain;
        CpuDeformer d(mesh.view(), s);
        const std::vector<float> z = heights(mesh);
        d.step(view(z), 1000.0f);  // past the 1 s ramp at once
        const std::vector<glm::vec3> held = d.stages().lattice_relaxed;
        const float size = lattice_size(d.binding().lattice);
        float worst_scale = 0.0f, worst_target = 0.0f;
        for (int k = 0; k < 30; ++k) {
            d.step(view(z), 1000.0f);
            EXPECT_LE(d.stages().state[0].y, 1.0e4f);  // the clock stopped at the cap
            ASSERT_LT(max_dist(d.stages().lattice_relaxed, held), 1e-6f * size) << "step " << k;
        }
        // The shown log-scale of every cell is its target g.
        for (std::size_t c = 0; c < d.stages().state.size(); ++c) {
            const float shown = shared::simffd_highlight_log_scale(d.stages().state[c], s.highlight.ramp_time);
            const float target = d.stages().drive[c].x;
            EXPECT_NEAR(shown, target, 1e-6f * gain) << "cell " << c;
            worst_scale = std::max(worst_scale, std::abs(shown - target));
            worst_target = std::max(worst_target, std::abs(target));
        }
        EXPECT_GT(worst_target, 0.3f * gain);  // the field does drive the cells
        std::printf("gain %.1f: after 3.1e4 s, max |shown - target| log-scale %.3g\n", gain, worst_scale);
    }
}

TEST(Highlight, MidRangeFieldIsNeutralAndLowFieldShrinksUniformly) {
    const Mesh mesh = sphere(12);
    const float size = 2.0f;
    for (bool keep_bounds : {false, true}) {
        CpuDeformer d(mesh.view(), highlight_settings(keep_bounds));
        const std::vector<float> mid(mesh.positions.size(), 0.0f);  // v̂ = ½ everywhere
        for (int s = 0; s < 6; ++s) d.step(view(mid), 0.25f);
        EXPECT_LT(max_dist(d.stages().lattice_relaxed, d.binding().rest_lattice), 1e-6f * size);
        EXPECT_LT(max_dist(d.stages().positions, mesh.positions), 1e-6f * size);
    }
    // v̂ = 0 everywhere: every cell with surface in its neighbourhood targets −g/2. On a
    // 2×2×2 lattice every cell holds surface, so the free lattice scales by e^{−g/2} about
    // its centre, and the keep-bounds lattice, scaled alike on every line, stays at rest.
    for (bool keep_bounds : {false, true}) {
        DeformerSettings s = highlight_settings(keep_bounds);
        s.highlight.cells = {2, 2, 2};
        CpuDeformer d(mesh.view(), s);
        const std::vector<float> low(mesh.positions.size(), -1.0f);
        for (int k = 0; k < 6; ++k) d.step(view(low), 0.25f);
        const Lattice& l = d.binding().lattice;
        const glm::vec3 centre = l.frame.origin + 0.5f * l.extent;
        const float f = keep_bounds ? 1.0f : std::exp(-0.5f * s.highlight.gain);
        for (std::size_t v = 0; v < l.vertex_count(); ++v) {
            const glm::vec3 expect = centre + f * (d.binding().rest_lattice[v] - centre);
            EXPECT_LT(glm::length(d.stages().lattice_relaxed[v] - expect), 1e-5f * size) << "vertex " << v;
        }
    }
}

TEST(Highlight, CellsWithoutSurfaceNearbyAreNeutral) {
    // A small sphere in one corner of a large lattice: radius 0 leaves every other cell empty.
    Mesh mesh = sphere(12, glm::vec3(0.0f));
    mesh.positions.push_back(glm::vec3(12.0f, 12.0f, 12.0f));  // stretches the lattice's box
    mesh.indices.insert(mesh.indices.end(), {0u, 1u, std::uint32_t(mesh.positions.size() - 1)});
    DeformerSettings s = highlight_settings();
    s.highlight.radius = 0;
    CpuDeformer d(mesh.view(), s);
    const std::vector<float> z = heights(mesh);
    d.step(view(z), 0.25f);
    const auto& faces = d.stages().face_values;
    int empty = 0;
    for (std::size_t c = 0; c < faces.size(); ++c)
        if (!(faces[c].z > 0.0f)) {
            EXPECT_EQ(d.stages().drive[c].x, 0.0f) << "cell " << c;
            ++empty;
        }
    EXPECT_GT(empty, 150);
}

TEST(Highlight, KeepBoundsKeepsTheLatticeOnItsPlanesAndTheMeshInItsBox) {
    for (bool default_relax : {false, true}) {
        // The default relaxation (τ = 0.1) is far below the growth: without the boundary pinned
        // it would pull boundary vertices off their planes.
        SCOPED_TRACE(default_relax ? "default RelaxParams" : "tau 10");
        const Mesh mesh = sphere(24);
        DeformerSettings settings = highlight_settings(true);
        if (default_relax) settings.relax = RelaxParams{};
        CpuDeformer d(mesh.view(), settings);
        const std::vector<float> z = heights(mesh);
        for (int s = 0; s < 6; ++s) d.step(view(z), 0.25f);
        const Lattice& l = d.binding().lattice;
        const std::vector<glm::vec3>& x = d.stages().lattice_relaxed;
        const std::vector<glm::vec3>& r = d.binding().rest_lattice;
        const float size = lattice_size(l);
        // Boundary vertices stay on their planes (only tangential motion): 1e-6 of the size.
        for (int k = 0; k <= l.cells.z; ++k)
            for (int j = 0; j <= l.cells.y; ++j)
                for (int i = 0; i <= l.cells.x; ++i) {
                    const std::size_t v = l.vertex_index(i, j, k);
                    const glm::ivec3 g(i, j, k);
                    for (int a = 0; a < 3; ++a)
                        if (g[a] == 0 || g[a] == l.cells[a]) {
                            EXPECT_NEAR(x[v][a], r[v][a], 1e-6f * size) << v;
                        }
                }
        // The lattice moved inside (it is no identity) ...
        EXPECT_GT(max_dist(x, r), 0.05f * size);
        // ... and the mesh's box stays the rest box: the lattice is fitted with no padding (the
        // fit's floor, 1e-4 of the largest extent), so the extreme points lie next to the
        // planes; the box moves by less than that floor on every side.
        glm::vec3 lo(1e9f), hi(-1e9f), rlo(1e9f), rhi(-1e9f);
        for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
            lo = glm::min(lo, d.stages().positions[v]), hi = glm::max(hi, d.stages().positions[v]);
            rlo = glm::min(rlo, mesh.positions[v]), rhi = glm::max(rhi, mesh.positions[v]);
        }
        const float floor_pad = 1e-4f * 2.0f;  // the sphere's largest extent is 2
        float worst = 0.0f;
        for (int a = 0; a < 3; ++a) {
            EXPECT_LE(std::abs(lo[a] - rlo[a]), floor_pad) << "axis " << a;
            EXPECT_LE(std::abs(hi[a] - rhi[a]), floor_pad) << "axis " << a;
            worst = std::max({worst, std::abs(lo[a] - rlo[a]), std::abs(hi[a] - rhi[a])});
        }
        std::printf("keep bounds: max mesh bounds change %.3g of the extent; lattice moved %.3g of its size\n",
                    worst / 2.0f, max_dist(x, r) / size);
        EXPECT_EQ(d.stats().inverted_tets, 0u);
    }
}

// With an explicit frame make_binding fits the lattice itself; keep_bounds must still fit
// with no padding (the model's padding hook), so the mesh touches the planes it keeps.
TEST(Highlight, KeepBoundsFitsWithNoPaddingInAnExplicitFrame) {
    const Mesh mesh = sphere(16, glm::vec3(0.5f, -0.25f, 2.0f));
    for (bool keep_bounds : {false, true}) {
        SCOPED_TRACE(keep_bounds ? "keep bounds" : "free");
        DeformerSettings s = highlight_settings(keep_bounds);
        s.padding = 0.05f;
        s.explicit_frame = true;
        const float c = std::cos(0.3f), sn = std::sin(0.3f);
        s.frame.x = glm::vec3(c, sn, 0.0f), s.frame.y = glm::vec3(-sn, c, 0.0f);  // turned about z
        const Binding b = make_binding(mesh.view(), s);
        const Lattice& l = b.lattice;
        EXPECT_LT(glm::length(l.frame.x - s.frame.x), 1e-6f);  // the explicit frame is used
        // The mesh's box in the lattice frame, and the gap to the lattice on every side.
        const glm::vec3 axes[3] = {l.frame.x, l.frame.y, l.frame.z};
        glm::vec3 lo(1e9f), hi(-1e9f);
        for (const glm::vec3& p : mesh.positions)
            for (int a = 0; a < 3; ++a) {
                const float t = glm::dot(p - l.frame.origin, axes[a]);
                lo[a] = std::min(lo[a], t), hi[a] = std::max(hi[a], t);
            }
        const glm::vec3 size = hi - lo;
        const float gap = (keep_bounds ? 1e-4f : s.padding) * std::max({size.x, size.y, size.z});
        for (int a = 0; a < 3; ++a) {  // the fit's floor (1e-4) with keep_bounds, else the padding
            EXPECT_NEAR(lo[a], gap, 1e-2f * gap) << "axis " << a;
            EXPECT_NEAR(l.extent[a] - hi[a], gap, 1e-2f * gap) << "axis " << a;
        }
    }
}

// The CPU lattice splits its vertices between threads; each depends only on the state.
TEST(Highlight, LatticeIsIndependentOfTheThreadCount) {
    const Lattice l = make_lattice(Frame{}, glm::vec3(1.0f, 2.0f, 0.5f), glm::ivec3(9, 7, 5));
    std::vector<glm::vec2> state(l.cell_count());
    for (std::size_t c = 0; c < state.size(); ++c) state[c] = glm::vec2(std::sin(0.7f * float(c)), 2.0f);
    HighlightParams p;
    p.cells = l.cells;
    for (bool keep_bounds : {false, true}) {
        p.keep_bounds = keep_bounds;
        std::vector<glm::vec3> one, many;
        highlight_lattice(l, state, p, one, 1);
        highlight_lattice(l, state, p, many, 4);
        ASSERT_EQ(one.size(), l.vertex_count());
        for (std::size_t v = 0; v < one.size(); ++v) ASSERT_EQ(one[v], many[v]) << "vertex " << v;
    }
}

TEST(Highlight, BadParametersAreErrors) {
    const Mesh mesh = sphere(8);
    const auto bad = [&](auto change) {
        DeformerSettings s = highlight_settings();
        change(s.highlight);
        EXPECT_THROW(validate_settings(s), Error);
        EXPECT_THROW(CpuDeformer(mesh.view(), s), Error);
    };
    bad([](HighlightParams& p) { p.cells.x = 0; });
    bad([](HighlightParams& p) { p.cells = {1024, 1024, 2}; });
    bad([](HighlightParams& p) { p.cells = {129, 1, 1}; });  // the per-axis cap bounds the cost
    bad([](HighlightParams& p) { p.cells = {1, 1, 1024}; });
    try {
        HighlightParams p;
        p.cells = {8, 200, 8};
        validate_highlight_params(p);
        ADD_FAILURE() << "200 cells on an axis accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("1..128 per axis"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("on axis 1"), std::string::npos) << e.what();
    }
    {
        HighlightParams p;
        p.cells = {128, 128, 64};  // the largest lattice the caps allow (2^20 cells)
        EXPECT_NO_THROW(validate_highlight_params(p));
    }
    bad([](HighlightParams& p) { p.ramp_time = 2e4f; });  // past the state's clock cap
    bad([](HighlightParams& p) { p.high = p.low; });
    bad([](HighlightParams& p) { p.low = std::nanf(""); });
    bad([](HighlightParams& p) { p.gain = 9.0f; });
    bad([](HighlightParams& p) { p.radius = 4; });
    bad([](HighlightParams& p) { p.ramp_time = 0.0f; });
    // A face value count that is not the lattice's is an Error, not a read past the end.
    const Lattice l = make_lattice(Frame{}, glm::vec3(1.0f), glm::ivec3(2));
    std::vector<glm::vec2> out;
    EXPECT_THROW(highlight_drive(l, std::vector<glm::vec4>(3), HighlightParams{}, out), Error);
    std::vector<glm::vec3> lattice;
    EXPECT_THROW(highlight_lattice(l, std::vector<glm::vec2>(3), HighlightParams{}, lattice), Error);
}

}  // namespace
