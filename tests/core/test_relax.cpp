// Springs (docs/design.md §6) and the strain-limiting Jacobi relaxation.
//
// Tolerances, S = lattice extent diagonal: one iteration against a double-precision
// re-derivation 1e-5·S; convergence: worst stretch within 1% of (1+τ) after K = 400;
// spring rest lengths 1e-5 relative. "Left alone" and "pinned" are bit-exact.
#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include "test_util.hpp"

using namespace simffd;
using namespace simffd_test;

namespace {

// docs/design.md §6, one Jacobi iteration, double precision.
std::vector<glm::dvec3> reference_iteration(const Springs& s, const std::vector<std::uint8_t>& pinned,
                                            const std::vector<glm::vec3>& in, const RelaxParams& rp) {
    std::vector<glm::dvec3> out(in.begin(), in.end());
    for (std::size_t v = 0; v + 1 < s.offsets.size(); ++v) {
        if (!pinned.empty() && pinned[v]) continue;
        glm::dvec3 sum(0.0);
        int n = 0;
        for (std::uint32_t e = s.offsets[v]; e < s.offsets[v + 1]; ++e) {
            std::uint32_t u = s.neighbours[e];
            glm::dvec3 d = glm::dvec3(in[u]) - glm::dvec3(in[v]);
            double L = glm::length(d), lim = (1.0 + rp.tau) * double(s.rest_lengths[e]);
            if (L > lim) {
                double share = (!pinned.empty() && pinned[u]) ? 1.0 : 0.5;
                sum += share * (L - lim) * d / L;
                ++n;
            }
        }
        if (n > 0) out[v] += double(rp.omega) * sum / double(n);
    }
    return out;
}

std::vector<glm::vec3> stretched(const Lattice& l, Rng& rng, float noise_cells, glm::vec3 scale) {
    auto p = l.rest_vertices();
    glm::vec3 h = l.cell_size();
    float s = noise_cells * std::min({h.x, h.y, h.z});
    glm::vec3 o = l.frame.origin;
    for (auto& v : p) v = o + scale * (v - o) + rng.vec(-s, s);
    return p;
}

double true_max_stretch(const Springs& s, const std::vector<glm::vec3>& p) {
    double m = 0.0;
    for (std::size_t e = 0; e < s.edges.size(); ++e)
        m = std::max(m, glm::length(glm::dvec3(p[s.edges[e].x]) - glm::dvec3(p[s.edges[e].y])) /
                            double(s.edge_rest_lengths[e]));
    return m;
}

}  // namespace

TEST(Springs, AreTheUniqueTetEdges) {
    Rng rng(70);
    for (int trial = 0; trial < 8; ++trial) {
        Lattice l = random_lattice(rng, 4);
        Springs s = build_springs(l);
        std::set<std::pair<std::uint32_t, std::uint32_t>> want;
        for (int k = 0; k < l.cells.z; ++k)
            for (int j = 0; j < l.cells.y; ++j)
                for (int i = 0; i < l.cells.x; ++i)
                    for (int t = 0; t < kTetsPerCell; ++t) {
                        glm::uvec4 tv = tet_vertices(l, {i, j, k}, t);
                        for (int a = 0; a < 4; ++a)
                            for (int b = a + 1; b < 4; ++b)
                                want.insert({std::min(tv[a], tv[b]), std::max(tv[a], tv[b])});
                    }
        std::set<std::pair<std::uint32_t, std::uint32_t>> got;
        for (auto e : s.edges) {
            EXPECT_NE(e.x, e.y);
            got.insert({std::min(e.x, e.y), std::max(e.x, e.y)});
        }
        EXPECT_EQ(got.size(), s.edges.size()) << "duplicate springs";
        EXPECT_EQ(got, want);
        // Count: cell edges + one diagonal per face.
        const std::size_t nx = l.cells.x, ny = l.cells.y, nz = l.cells.z;
        std::size_t E = nx * (ny + 1) * (nz + 1) + (nx + 1) * ny * (nz + 1) + (nx + 1) * (ny + 1) * nz;
        std::size_t F = nx * ny * (nz + 1) + nx * (ny + 1) * nz + (nx + 1) * ny * nz;
        EXPECT_EQ(s.edges.size(), E + F);
        auto rest = l.rest_vertices();
        ASSERT_EQ(s.edge_rest_lengths.size(), s.edges.size());
        for (std::size_t e = 0; e < s.edges.size(); ++e) {
            float L = glm::length(rest[s.edges[e].x] - rest[s.edges[e].y]);
            EXPECT_NEAR(s.edge_rest_lengths[e], L, 1e-5f * L);
        }
    }
}

TEST(Springs, AdjacencyIsSymmetricSortedAndConsistent) {
    Lattice l = make_lattice(Frame{}, glm::vec3(3, 2, 1), glm::ivec3(3, 2, 2));
    Springs s = build_springs(l);
    const std::size_t V = l.vertex_count();
    ASSERT_EQ(s.offsets.size(), V + 1);
    EXPECT_EQ(s.offsets[0], 0u);
    EXPECT_EQ(s.offsets[V], 2 * s.edges.size());
    ASSERT_EQ(s.neighbours.size(), 2 * s.edges.size());
    ASSERT_EQ(s.rest_lengths.size(), s.neighbours.size());
    std::set<std::pair<std::uint32_t, std::uint32_t>> edges;
    for (auto e : s.edges) edges.insert({e.x, e.y}), edges.insert({e.y, e.x});
    auto rest = l.rest_vertices();
    for (std::uint32_t v = 0; v < V; ++v)
        for (std::uint32_t e = s.offsets[v]; e < s.offsets[v + 1]; ++e) {
            std::uint32_t u = s.neighbours[e];
            if (e > s.offsets[v]) {
                EXPECT_LT(s.neighbours[e - 1], u) << "not ascending at vertex " << v;
            }
            EXPECT_TRUE(edges.count({v, u})) << v << "-" << u << " is not a spring";
            float L = glm::length(rest[u] - rest[v]);
            EXPECT_NEAR(s.rest_lengths[e], L, 1e-5f * L);
        }
}

TEST(Relax, OneIterationMatchesSpec) {
    Rng rng(71);
    for (int trial = 0; trial < 6; ++trial) {
        Lattice l = random_lattice(rng, 4);
        Springs s = build_springs(l);
        auto in = stretched(l, rng, 0.3f, glm::vec3(1.3f, 1.0f, 0.9f));
        std::vector<std::uint8_t> pinned;
        if (trial % 2 == 1) {
            pinned.assign(l.vertex_count(), 0);
            for (auto& p : pinned) p = rng.uni() < 0.2f;
        }
        RelaxParams rp;
        rp.omega = trial < 3 ? 1.0f : 0.7f;
        rp.tau = trial < 3 ? 0.1f : 0.05f;
        std::vector<glm::vec3> out(in.size());
        relax_iteration(s, pinned, in, out, rp, 1);
        auto want = reference_iteration(s, pinned, in, rp);
        const double S = lattice_size(l) + glm::length(l.frame.origin);
        for (std::size_t v = 0; v < in.size(); ++v)
            ASSERT_LE(glm::length(glm::dvec3(out[v]) - want[v]), 1e-5 * S) << "trial " << trial << " vertex " << v;
    }
}

TEST(Relax, PinnedOtherEndGetsTheWholeCorrection) {
    // One free corner, everything else pinned: the free vertex moves by ω × the mean of the
    // full corrections of its stretched springs.
    Lattice l = make_lattice(Frame{}, glm::vec3(1), glm::ivec3(1, 1, 1));
    Springs s = build_springs(l);
    auto p = l.rest_vertices();
    std::uint32_t free_v = l.vertex_index(1, 1, 1);
    p[free_v] = glm::vec3(3.0f, 1.0f, 1.0f);
    std::vector<std::uint8_t> pinned(8, 1);
    pinned[free_v] = 0;
    RelaxParams rp;
    std::vector<glm::vec3> out(8);
    relax_iteration(s, pinned, p, out, rp, 1);
    auto want = reference_iteration(s, pinned, p, rp);
    EXPECT_LE(glm::length(glm::dvec3(out[free_v]) - want[free_v]), 1e-5);
    for (std::uint32_t v = 0; v < 8; ++v)
        if (v != free_v) {
            EXPECT_TRUE(bit_equal(out[v], p[v]));
        }
    EXPECT_LT(out[free_v].x, 3.0f);
}

TEST(Relax, ConvergesBelowTauOnRandomlyStretchedLattice) {
    Rng rng(72);
    for (int trial = 0; trial < 3; ++trial) {
        Lattice l = trial == 0 ? make_lattice(Frame{}, glm::vec3(8, 8, 0.5f), glm::ivec3(8, 8, 1))
                               : random_lattice(rng, 5);
        Springs s = build_springs(l);
        auto p = stretched(l, rng, 0.25f, glm::vec3(1.6f, 1.2f, 1.0f));
        float before = max_stretch(s, p);
        ASSERT_GT(before, 1.3f) << "premise: badly stretched";
        RelaxParams rp;
        rp.iterations = 400;
        relax(s, {}, p, rp, 1);
        float after = max_stretch(s, p);
        EXPECT_LE(after, (1.0f + rp.tau) * 1.01f) << "trial " << trial << " before " << before;
        for (auto v : p) ASSERT_TRUE(all_finite(v));
    }
}

TEST(Relax, ConvergesWithPinnedAnchorOnBentMatch) {
    // A strongly bent match (the chain of docs/design.md §4 with up to 0.5 rad per cell, plus
    // noise), anchor slice pinned: local over-stretch, which Jacobi removes.
    const int N = 20;
    Lattice l = make_lattice(Frame{}, glm::vec3(0.25f, 0.25f, 5.0f), glm::ivec3(1, 1, N));
    Springs s = build_springs(l);
    Rng rng(73);
    std::vector<glm::vec2> bend(N);
    for (auto& b : bend) b = glm::vec2(rng.uni(-0.5f, 0.5f), rng.uni(-0.5f, 0.5f));
    std::vector<glm::vec3> p;
    match_lattice(l, bend, Anchor::start, 1e30f, p);  // pivots on the axis: over-stretched
    for (auto& v : p) v += rng.vec(-0.03f, 0.03f);
    auto pins = match_pinned(l, Anchor::start);
    for (std::size_t v = 0; v < p.size(); ++v) {
        if (pins[v]) p[v] = l.rest_vertices()[v];
    }
    auto before = p;
    ASSERT_GT(max_stretch(s, p), 1.2f) << "premise: over-stretched";
    RelaxParams rp;
    rp.iterations = 400;
    relax(s, pins, p, rp, 1);
    for (std::size_t v = 0; v < p.size(); ++v) {
        if (pins[v]) {
            EXPECT_TRUE(bit_equal(p[v], before[v])) << "pinned vertex " << v << " moved";
        }
    }
    EXPECT_LE(max_stretch(s, p), (1.0f + rp.tau) * 1.01f);
}

TEST(Relax, LongUniformStretchConvergesAsSlowlyAsTheSpecSays) {
    // docs/design.md §6: Jacobi converges slowly on large deformations. A 20-cell chain stretched
    // 1.5× with its end pinned is a global problem; the implementation must at least track
    // the spec's own iteration (re-derived in double) after many iterations.
    const int N = 20;
    Lattice l = make_lattice(Frame{}, glm::vec3(0.25f, 0.25f, 5.0f), glm::ivec3(1, 1, N));
    Springs s = build_springs(l);
    Rng rng(74);
    auto p = stretched(l, rng, 0.3f, glm::vec3(1.0f, 1.0f, 1.5f));
    auto pins = match_pinned(l, Anchor::start);
    RelaxParams rp;
    rp.iterations = 1;
    std::vector<glm::dvec3> ref(p.begin(), p.end());
    const float before = max_stretch(s, p);
    for (int it = 0; it < 200; ++it) {
        relax(s, pins, p, rp, 1);
        std::vector<glm::vec3> rf(ref.begin(), ref.end());
        ref = reference_iteration(s, pins, rf, rp);
    }
    EXPECT_LE(max_dist(p, std::vector<glm::vec3>(ref.begin(), ref.end())), 1e-4f * lattice_size(l));
    EXPECT_LT(max_stretch(s, p), before) << "relaxation must reduce the worst stretch";
}

TEST(Relax, UnstretchedCompressedAndMildLatticesAreLeftBitExact) {
    Rng rng(74);
    for (int trial = 0; trial < 10; ++trial) {
        Lattice l = random_lattice(rng, 4);
        Springs s = build_springs(l);
        RelaxParams rp;
        std::vector<std::vector<glm::vec3>> cases;
        cases.push_back(l.rest_vertices());
        cases.push_back(stretched(l, rng, 0.0f, glm::vec3(0.7f)));        // compressed
        cases.push_back(stretched(l, rng, 0.0f, glm::vec3(1.08f, 1.05f, 0.8f)));  // below τ
        // A random rotation times stretches in [0.6, 1.08]: no spring beyond 1.08·L0.
        Frame f = random_frame(rng);
        glm::mat3 R(f.x, f.y, f.z);
        glm::vec3 sv(rng.uni(0.6f, 1.08f), rng.uni(0.6f, 1.08f), rng.uni(0.6f, 1.08f));
        auto q = l.rest_vertices();
        for (auto& v : q) v = R * (sv * (glm::transpose(R) * v)) + glm::vec3(1, 2, 3);
        cases.push_back(q);
        for (auto& c : cases) {
            ASSERT_LE(max_stretch(s, c), 1.0f + rp.tau);
            auto p = c;
            relax(s, {}, p, rp, 1);
            EXPECT_TRUE(bit_equal_vec(p, c)) << "trial " << trial;
            std::vector<glm::vec3> out(c.size());
            relax_iteration(s, {}, c, out, rp, 1);
            EXPECT_TRUE(bit_equal_vec(out, c));
        }
    }
}

TEST(Relax, PinnedVerticesNeverMove) {
    Rng rng(75);
    Lattice l = make_lattice(Frame{}, glm::vec3(6, 6, 1), glm::ivec3(6, 6, 2));
    Springs s = build_springs(l);
    auto p = stretched(l, rng, 0.4f, glm::vec3(1.8f, 1.0f, 1.3f));
    std::vector<std::uint8_t> pins(l.vertex_count());
    for (auto& x : pins) x = rng.uni() < 0.3f;
    auto before = p;
    RelaxParams rp;
    rp.iterations = 50;
    relax(s, pins, p, rp, 1);
    std::size_t moved_free = 0;
    for (std::size_t v = 0; v < p.size(); ++v) {
        if (pins[v]) {
            EXPECT_TRUE(bit_equal(p[v], before[v])) << "pinned vertex " << v << " moved";
        } else {
            moved_free += !bit_equal(p[v], before[v]);
        }
    }
    EXPECT_GT(moved_free, 0u);
}

TEST(Relax, MaxStretchReported) {
    Rng rng(76);
    Lattice l = random_lattice(rng, 4);
    Springs s = build_springs(l);
    auto rest = l.rest_vertices();
    EXPECT_NEAR(max_stretch(s, rest), 1.0f, 1e-5f);
    auto scaled = stretched(l, rng, 0.0f, glm::vec3(1.3f));
    EXPECT_NEAR(max_stretch(s, scaled), 1.3f, 1e-5f);
    auto noisy = stretched(l, rng, 0.3f, glm::vec3(1.1f, 0.9f, 1.2f));
    EXPECT_NEAR(max_stretch(s, noisy), true_max_stretch(s, noisy), 1e-5);
}

TEST(Relax, ResultIndependentOfThreadCount) {
    Lattice l = make_lattice(Frame{}, glm::vec3(8, 8, 1), glm::ivec3(40, 40, 5));  // 10086 vertices
    ASSERT_GT(l.vertex_count(), 8192u);
    Springs s = build_springs(l);
    Rng rng(77);
    auto p0 = stretched(l, rng, 0.3f, glm::vec3(1.4f, 1.0f, 1.2f));
    RelaxParams rp;
    rp.iterations = 4;
    auto a = p0, b = p0, c = p0;
    relax(s, {}, a, rp, 1);
    relax(s, {}, b, rp, 2);
    relax(s, {}, c, rp, 0);
    EXPECT_TRUE(bit_equal_vec(a, b));
    EXPECT_TRUE(bit_equal_vec(a, c));
    EXPECT_FALSE(bit_equal_vec(a, p0)) << "premise: relaxation did something";
}

TEST(Relax, ValidateParams) {
    EXPECT_NO_THROW(validate_relax_params(RelaxParams{}));
    auto bad = [](auto mutate) {
        RelaxParams rp;
        mutate(rp);
        error_message([&] { validate_relax_params(rp); });
    };
    bad([](RelaxParams& r) { r.omega = 0.0f; });
    bad([](RelaxParams& r) { r.omega = 2.0f; });
    bad([](RelaxParams& r) { r.omega = std::nanf(""); });
    bad([](RelaxParams& r) { r.iterations = 0; });
    bad([](RelaxParams& r) { r.iterations = 4097; });
    bad([](RelaxParams& r) { r.tau = std::nanf(""); });
}
