// Match bending (docs/design.md §4): the drive, the rotation-vector convention, the kinematic
// chain (rigid slices, anchors, an independent re-derivation of the chain), and the
// observable behaviour through CpuDeformer on the procedural matchstick.
//
// The procedural match lies along world x, so its lattice has e_z = world x, e_x = world y,
// e_y = world z ("up"); a hotter +y face (world +z) must lift the free end toward world +z.
//
// Tolerances, S = the lattice's length: "no motion" 1e-5·S (an identity rotation still
// rounds once); rigid slice distances 1e-5·S; the re-derived chain 1e-4·S (20 composed
// float rotations); accumulated state 1e-5 relative. A "real" motion is asserted to be
// at least 1e-2·S, three orders above the noise.
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include <simffd/detail/shared_math.hpp>

#include "test_util.hpp"

using namespace simffd;
using namespace simffd_test;

namespace {

using FieldFn = std::function<float(glm::vec3)>;

struct MatchRun {
    Mesh mesh = make_matchstick(2000);
    DeformerSettings settings;
    MatchRun() {
        settings.model = Model::match;
        settings.threads = 1;
    }
    // Runs `steps` steps with per-vertex fields T(p), P(p) of the rest position.
    StageData run(const FieldFn& T, const FieldFn& P, int steps = 1, float dt = 0.25f,
                  std::vector<StageData>* each = nullptr) {
        CpuDeformer d(mesh.view(), settings);
        std::vector<float> t(mesh.positions.size()), p(mesh.positions.size());
        for (std::size_t i = 0; i < t.size(); ++i) t[i] = T(mesh.positions[i]), p[i] = P(mesh.positions[i]);
        FieldsView fv{t.data(), p.data(), t.size(), FieldDomain::per_vertex};
        StageData s;
        for (int i = 0; i < steps; ++i) {
            d.step(fv, dt);
            d.read_stages(s);
            if (each) each->push_back(s);
        }
        lattice = d.binding().lattice;
        rest_lattice = d.binding().rest_lattice;
        return s;
    }
    Lattice lattice;
    std::vector<glm::vec3> rest_lattice;

    glm::vec3 slice_shift(const StageData& s, int slice) const {
        glm::vec3 d(0.0f);
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 2; ++i) {
                auto v = lattice.vertex_index(i, j, slice);
                d += s.lattice_relaxed[v] - rest_lattice[v];
            }
        return d * 0.25f;
    }
    bool slice_bit_exact(const std::vector<glm::vec3>& lat, int slice) const {
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 2; ++i) {
                auto v = lattice.vertex_index(i, j, slice);
                if (!bit_equal(lat[v], rest_lattice[v])) return false;
            }
        return true;
    }
    // Mean displacement, in lattice axes, of mesh vertices in the last/first 10% of the length.
    glm::vec3 end_shift(const StageData& s, bool far_end) const {
        glm::vec3 sum(0.0f);
        int n = 0;
        for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
            float g = lattice.to_grid(mesh.positions[v]).z / float(lattice.cells.z);
            if (far_end ? g > 0.9f : g < 0.1f) {
                glm::vec3 d = s.positions[v] - mesh.positions[v];
                sum += glm::vec3(glm::dot(d, lattice.frame.x), glm::dot(d, lattice.frame.y),
                                 glm::dot(d, lattice.frame.z));
                ++n;
            }
        }
        return n ? sum / float(n) : sum;
    }
    float length() const { return lattice.extent.z; }
};

const float kHalf = 0.11f;  // half the match's cross-section (cm)
float constant(float c, glm::vec3) { return c; }

// World-z gradient = lattice +y hotter; world-y gradient = lattice +x hotter.
FieldFn gradient(float base, float amp, float wy, float wz) {
    return [=](glm::vec3 p) { return base + amp * (wy * p.y + wz * p.z) / kHalf; };
}
FieldFn uniform(float c) { return [=](glm::vec3 p) { return constant(c, p); }; }

double dist(glm::vec3 a, glm::vec3 b) { return glm::length(glm::dvec3(a) - glm::dvec3(b)); }

glm::dmat3 rot(glm::dvec3 w) {
    double a = glm::length(w);
    if (a == 0.0) return glm::dmat3(1.0);
    return glm::dmat3(glm::rotate(glm::dmat4(1.0), a, w / a));
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Drive, rotation vector, anchors

TEST(MatchDrive, OpposingFacesThresholdsAndEmpty) {
    Lattice l = make_lattice(Frame{}, glm::vec3(0.2f, 0.2f, 3.0f), glm::ivec3(1, 1, 5));
    MatchParams mp;
    mp.cells = 5;
    std::vector<glm::vec4> f(4 * 5, glm::vec4(800, 0.01f, 0.1f, 0));
    const float dT = 100, dP = 0.004f;
    f[4 * 0 + kPlusX] = {800 + dT, 0.01f + dP, 0.1f, 0};  // cell 0: +x hotter
    f[4 * 1 + kMinusY] = {800 + dT, 0.01f, 0.1f, 0};      // cell 1: −y hotter
    f[4 * 2 + kPlusY] = {800 + dT, 0.01f, 0.0f, 0};       // cell 2: hot face is empty
    f[4 * 3 + kPlusY] = {800 + dT, 0.01f, 0.1f, 0};       // cell 3: −y below threshold
    f[4 * 3 + kMinusY] = {500, 0.01f, 0.1f, 0};
    f[4 * 4 + kPlusX] = {900, 0.01f, 0.1f, 0};            // cell 4: −x below P threshold
    f[4 * 4 + kMinusX] = {800, 0.0005f, 0.1f, 0};
    std::vector<glm::vec2> d;
    match_drive(l, f, mp, d);
    ASSERT_EQ(d.size(), 5u);
    EXPECT_NEAR(d[0].x, mp.alpha * dT + mp.beta * dP, 1e-6f);
    EXPECT_EQ(d[0].y, 0.0f);
    EXPECT_EQ(d[1].x, 0.0f);
    EXPECT_NEAR(d[1].y, -mp.alpha * dT, 1e-6f);
    EXPECT_EQ(d[2], glm::vec2(0.0f));
    EXPECT_EQ(d[3], glm::vec2(0.0f));
    EXPECT_EQ(d[4], glm::vec2(0.0f));
}

TEST(MatchLattice, RotationVectorConvention) {
    Rng rng(50);
    for (int n = 0; n < 20; ++n) {
        Lattice l = make_lattice(random_frame(rng), glm::vec3(1, 1, 5), glm::ivec3(1, 1, 10));
        glm::vec2 th(rng.uni(-1, 1), rng.uni(-1, 1));
        glm::vec3 w = match_rotation_vector(l, th);
        glm::vec3 want = -th.y * l.frame.x + th.x * l.frame.y;
        EXPECT_LE(glm::length(w - want), 1e-6f);
    }
}

TEST(MatchLattice, AnchorSlicesAndPins) {
    Lattice l = make_lattice(Frame{}, glm::vec3(1, 1, 5), glm::ivec3(1, 1, 9));
    EXPECT_EQ(anchor_slice(l, Anchor::start), 0);
    EXPECT_EQ(anchor_slice(l, Anchor::end), 9);
    EXPECT_EQ(anchor_slice(l, Anchor::middle), 4);
    for (Anchor a : {Anchor::start, Anchor::end, Anchor::middle}) {
        auto pins = match_pinned(l, a);
        ASSERT_EQ(pins.size(), l.vertex_count());
        int s = anchor_slice(l, a);
        for (int k = 0; k <= 9; ++k)
            for (int j = 0; j < 2; ++j)
                for (int i = 0; i < 2; ++i)
                    EXPECT_EQ(pins[l.vertex_index(i, j, k)] != 0, k == s);
    }
}

// ---------------------------------------------------------------------------------------
// The kinematic chain, directly (no relaxation involved)

TEST(MatchLattice, SlicesStayRigidAndAnchorIsBitExact) {
    Rng rng(51);
    for (Anchor a : {Anchor::start, Anchor::end, Anchor::middle})
        for (int trial = 0; trial < 10; ++trial) {
            const int N = 20;
            Lattice l = make_lattice(random_frame(rng), glm::vec3(0.3f, 0.25f, 5.0f), glm::ivec3(1, 1, N));
            std::vector<glm::vec2> bend(N);
            for (auto& b : bend) b = glm::vec2(rng.uni(-0.3f, 0.3f), rng.uni(-0.3f, 0.3f));
            std::vector<glm::vec3> def;
            match_lattice(l, bend, a, RelaxParams{}.tau, def);
            auto rest = l.rest_vertices();
            ASSERT_EQ(def.size(), rest.size());
            const float S = lattice_size(l) + glm::length(l.frame.origin);
            int as = anchor_slice(l, a);
            for (int k = 0; k <= N; ++k) {
                std::uint32_t v[4] = {l.vertex_index(0, 0, k), l.vertex_index(1, 0, k),
                                      l.vertex_index(0, 1, k), l.vertex_index(1, 1, k)};
                for (int p = 0; p < 4; ++p) {
                    for (int q = p + 1; q < 4; ++q)
                        EXPECT_NEAR(dist(def[v[p]], def[v[q]]), dist(rest[v[p]], rest[v[q]]), 1e-5 * S)
                            << "slice " << k;
                    if (k == as) {
                        EXPECT_TRUE(bit_equal(def[v[p]], rest[v[p]])) << "anchor slice moved";
                    }
                }
            }
        }
}

TEST(MatchLattice, ChainMatchesSpecFormula) {
    // Re-derive docs/design.md §4 in double precision: slice s > a is T_a ∘ … ∘ T_{s−1}(rest),
    // slice s < a is T'_{a−1} ∘ … ∘ T'_s(rest) with R(−ω); T_k pivots about rest centre c_k.
    Rng rng(52);
    for (Anchor a : {Anchor::start, Anchor::end, Anchor::middle})
        for (int trial = 0; trial < 5; ++trial) {
            const int N = 12;
            Lattice l = make_lattice(random_frame(rng), glm::vec3(0.4f, 0.3f, 4.0f), glm::ivec3(1, 1, N));
            std::vector<glm::vec2> bend(N);
            for (auto& b : bend) b = glm::vec2(rng.uni(-0.25f, 0.25f), rng.uni(-0.25f, 0.25f));
            std::vector<glm::vec3> def;
            match_lattice(l, bend, a, 1e30f, def);  // pivots on the axis
            const int as = anchor_slice(l, a);
            auto rest = l.rest_vertices();
            const double S = lattice_size(l);
            for (int s = 0; s <= N; ++s)
                for (int j = 0; j < 2; ++j)
                    for (int i = 0; i < 2; ++i) {
                        auto vi = l.vertex_index(i, j, s);
                        glm::dvec3 p(rest[vi]);
                        if (s > as) {
                            for (int k = s - 1; k >= as; --k) {
                                glm::dvec3 c(l.cell_center(0, 0, k));
                                glm::dvec3 w(-double(bend[k].y) * glm::dvec3(l.frame.x) +
                                             double(bend[k].x) * glm::dvec3(l.frame.y));
                                p = c + rot(w) * (p - c);
                            }
                        } else if (s < as) {
                            for (int k = s; k <= as - 1; ++k) {
                                glm::dvec3 c(l.cell_center(0, 0, k));
                                glm::dvec3 w(-double(bend[k].y) * glm::dvec3(l.frame.x) +
                                             double(bend[k].x) * glm::dvec3(l.frame.y));
                                p = c + rot(-w) * (p - c);
                            }
                        }
                        EXPECT_LE(glm::length(glm::dvec3(def[vi]) - p), 1e-4 * S)
                            << "slice " << s << " anchor slice " << as;
                    }
        }
}

TEST(MatchLattice, SingleBentCellTurnsOnlyTheFarPart) {
    const int N = 10, k = 4;
    Lattice l = make_lattice(Frame{}, glm::vec3(0.2f, 0.2f, 5.0f), glm::ivec3(1, 1, N));
    std::vector<glm::vec2> bend(N, glm::vec2(0.0f));
    bend[k] = glm::vec2(0.0f, 0.3f);  // +y side hotter
    auto rest = l.rest_vertices();
    const float S = lattice_size(l);
    for (Anchor a : {Anchor::start, Anchor::end}) {
        std::vector<glm::vec3> def;
        match_lattice(l, bend, a, RelaxParams{}.tau, def);
        for (int s = 0; s <= N; ++s) {
            float dy = 0.0f, moved = 0.0f;
            for (int j = 0; j < 2; ++j)
                for (int i = 0; i < 2; ++i) {
                    auto v = l.vertex_index(i, j, s);
                    dy += 0.25f * (def[v].y - rest[v].y);
                    moved = std::max(moved, glm::length(def[v] - rest[v]));
                }
            bool beyond = a == Anchor::start ? s > k : s <= k;
            if (beyond) {
                EXPECT_GT(dy, 1e-2f * S * 0.1f) << "slice " << s << " should turn toward +y";
            } else {
                EXPECT_LE(moved, 1e-5f * S) << "slice " << s << " between anchor and bent cell moved";
            }
        }
    }
}

TEST(MatchLattice, ZeroBendIsIdentity) {
    Rng rng(53);
    Lattice l = make_lattice(random_frame(rng), glm::vec3(0.3f, 0.3f, 5.0f), glm::ivec3(1, 1, 20));
    std::vector<glm::vec2> bend(20, glm::vec2(0.0f));
    for (Anchor a : {Anchor::start, Anchor::end, Anchor::middle}) {
        std::vector<glm::vec3> def;
        match_lattice(l, bend, a, RelaxParams{}.tau, def);
        auto rest = l.rest_vertices();
        EXPECT_LE(max_dist(def, rest), 1e-5f * (lattice_size(l) + glm::length(l.frame.origin)));
    }
}

// ---------------------------------------------------------------------------------------
// Observable behaviour through CpuDeformer

// ---------------------------------------------------------------------------------------
// Where a cell turns (docs/design.md §4): toward its cooler side, so that its cooler fibres
// lengthen by at most τ

TEST(MatchLattice, PivotOffsetFormula) {
    using shared::simffd_bend_pivot_offset;
    const glm::vec2 half(0.5f, 0.25f);
    const float h = 0.2f, tau = 0.1f;
    // e = (|θx|·0.5 + |θy|·0.25)/0.2 = 0.0875 ≤ τ: the pivot stays on the axis, bit for bit.
    EXPECT_EQ(simffd_bend_pivot_offset(glm::vec2(0.02f, -0.03f), half, h, tau), glm::vec2(0.0f));
    EXPECT_EQ(simffd_bend_pivot_offset(glm::vec2(0.0f), half, h, tau), glm::vec2(0.0f));
    EXPECT_EQ(simffd_bend_pivot_offset(glm::vec2(0.0f), half, h, 0.0f), glm::vec2(0.0f));
    // e = (0.05 + 0.03)/0.2 = 0.4: λ = 1 − τ/e = 0.75 of the way to the cooler corner
    // (−sign θx·s_x/2, −sign θy·s_y/2) = (−0.5, +0.25).
    const glm::vec2 theta(0.1f, -0.12f);
    glm::vec2 off = simffd_bend_pivot_offset(theta, half, h, tau);
    EXPECT_NEAR(off.x, -0.375f, 1e-6f);
    EXPECT_NEAR(off.y, 0.1875f, 1e-6f);
    // The cooler corner's fibre then lengthens by (1 − λ)·e = τ (first order).
    const glm::vec2 cool(-half.x, half.y);
    EXPECT_NEAR(-glm::dot(theta, cool - off) / h, tau, 1e-6f);
    // τ = 0: the pivot is the cooler corner itself.
    off = simffd_bend_pivot_offset(theta, half, h, 0.0f);
    EXPECT_NEAR(off.x, -0.5f, 1e-6f);
    EXPECT_NEAR(off.y, 0.25f, 1e-6f);
    // A bend about one axis moves the pivot along the other only (exact zero).
    off = simffd_bend_pivot_offset(glm::vec2(0.2f, 0.0f), half, h, tau);
    EXPECT_EQ(off.y, 0.0f);
    EXPECT_LT(off.x, 0.0f);
    // Non-finite input keeps the pivot on the axis (NaN fails e > τ).
    const float nan = std::numeric_limits<float>::quiet_NaN();
    EXPECT_EQ(simffd_bend_pivot_offset(glm::vec2(nan, 0.0f), half, h, tau), glm::vec2(0.0f));
}

TEST(MatchLattice, BentPivotStretchesNoSpringBeyondTau) {
    // Thin and thick cross-sections (s/(2h) from 0.5 to 10), random bends about both axes up
    // to a bend strain e = 0.45, every τ: the bent lattice stretches no spring beyond (1+τ),
    // and no tetrahedron inverts. The same bends about the cross-section's centre stretch
    // the cooler fibres by up to e (what the relaxation used to have to undo, and failed to
    // on thick meshes).
    Rng rng(57);
    for (float width : {0.25f, 1.0f, 2.5f, 5.0f})  // length 5 over 20 cells: h = 0.25
        for (float tau : {0.0f, 0.05f, 0.1f})
            for (int trial = 0; trial < 4; ++trial) {
                SCOPED_TRACE("width " + std::to_string(width) + " tau " + std::to_string(tau));
                const int N = 20;
                Lattice l = make_lattice(random_frame(rng), glm::vec3(width, 0.7f * width, 5.0f),
                                         glm::ivec3(1, 1, N));
                const float h = l.cell_size().z;
                const glm::vec2 half = 0.5f * glm::vec2(l.extent.x, l.extent.y);
                auto strain = [&](glm::vec2 b) {
                    return (std::abs(b.x) * half.x + std::abs(b.y) * half.y) / h;
                };
                std::vector<glm::vec2> bend(N);
                float e_max = 0.0f, theta_max = 0.0f;
                for (auto& b : bend) {
                    const glm::vec2 t(rng.uni(-1.0f, 1.0f), rng.uni(-1.0f, 1.0f));
                    b = t * (rng.uni(0.0f, 0.45f) / strain(t));
                    e_max = std::max(e_max, strain(b));
                    theta_max = std::max(theta_max, glm::length(b));
                }
                const Springs springs = build_springs(l);
                for (Anchor a : {Anchor::start, Anchor::middle}) {
                    std::vector<glm::vec3> bent, centred;
                    match_lattice(l, bend, a, tau, bent);
                    match_lattice(l, bend, a, 1e30f, centred);
                    EXPECT_LE(max_stretch(springs, bent), 1.0f + tau + 1e-5f);
                    EXPECT_GT(max_stretch(springs, centred), 1.0f + tau + 0.05f)
                        << "premise: about the centre these bends over-stretch";
                    EXPECT_EQ(count_inverted_tets(l, bent), 0u);
                    // The hotter fibres shorten by about 2e − τ; exactly, to h·cos(θ/2) − 2u·sin(θ/2)
                    // at a distance u from the turning axis: 1 − cos(θ/2) ≤ θ²/8 more.
                    float shortest = 2.0f;
                    for (std::size_t i = 0; i < springs.edges.size(); ++i) {
                        const glm::uvec2 e = springs.edges[i];
                        shortest = std::min(shortest, glm::length(bent[e.x] - bent[e.y]) /
                                                          springs.edge_rest_lengths[i]);
                    }
                    EXPECT_GT(shortest,
                              1.0f - (2.0f * e_max - tau) - theta_max * theta_max / 8.0f - 1e-3f);
                    EXPECT_LT(shortest, 1.0f - (2.0f * e_max - tau) + 0.02f)
                        << "premise: the hotter side does shorten";
                }
            }
}

TEST(MatchDeformer, UniformTemperatureDoesNotBend) {
    MatchRun r;
    StageData s = r.run(uniform(900.0f), uniform(0.02f), 3);
    // Area-weighted means of a uniform field equal it only to float rounding (~1e-6
    // relative), so D = α·ΔT + β·ΔP is bounded by the rounding of the means, not zero.
    const MatchParams& mp = r.settings.match;
    const float dmax = 3 * (mp.alpha * 1e-6f * 900.0f + mp.beta * 1e-6f * 0.02f);
    for (auto d : s.drive) {
        EXPECT_LE(std::abs(d.x), dmax);
        EXPECT_LE(std::abs(d.y), dmax);
    }
    EXPECT_LE(max_dist(s.positions, r.mesh.positions), 1e-5f * r.length());
    EXPECT_LE(max_dist(s.lattice_relaxed, r.rest_lattice), 1e-5f * r.length());
}

TEST(MatchDeformer, HotterPlusYLiftsFreeEndAndKeepsAnchor) {
    MatchRun r;
    StageData s = r.run(gradient(800, 100, 0, 1), uniform(0.01f), 2);
    glm::vec3 ax = r.lattice.frame.y;
    EXPECT_NEAR(ax.z, 1.0f, 1e-5f) << "premise: lattice e_y = world +z";
    glm::vec3 d = r.slice_shift(s, r.lattice.cells.z);
    float up = glm::dot(d, r.lattice.frame.y), side = glm::dot(d, r.lattice.frame.x);
    EXPECT_GT(up, 1e-2f * r.length()) << "free end must move toward the hotter +y face";
    EXPECT_LT(std::abs(side), 0.05f * up) << "no sideways bend from a pure y gradient";
    EXPECT_TRUE(r.slice_bit_exact(s.lattice_deformed, 0));
    EXPECT_TRUE(r.slice_bit_exact(s.lattice_relaxed, 0));
    // The mesh follows: far-end vertices rise (world +z), near-end vertices barely move.
    glm::vec3 far = r.end_shift(s, true), near = r.end_shift(s, false);
    EXPECT_GT(far.y, 1e-2f * r.length());
    EXPECT_LT(std::abs(near.y), 0.1f * far.y);
    for (auto t : s.state) EXPECT_GT(t.y, 0.0f);
}

TEST(MatchDeformer, HotterMinusYLowersFreeEnd) {
    MatchRun r;
    StageData s = r.run(gradient(800, -100, 0, 1), uniform(0.01f), 2);
    glm::vec3 d = r.slice_shift(s, r.lattice.cells.z);
    EXPECT_LT(glm::dot(d, r.lattice.frame.y), -1e-2f * r.length());
    EXPECT_TRUE(r.slice_bit_exact(s.lattice_relaxed, 0));
    EXPECT_LT(r.end_shift(s, true).y, -1e-2f * r.length());
}

TEST(MatchDeformer, HotterPlusXAndMinusXTurnSideways) {
    for (float sign : {1.0f, -1.0f}) {
        MatchRun r;
        StageData s = r.run(gradient(800, 100 * sign, 1, 0), uniform(0.01f), 2);
        glm::vec3 d = r.slice_shift(s, r.lattice.cells.z);
        float side = glm::dot(d, r.lattice.frame.x), up = glm::dot(d, r.lattice.frame.y);
        EXPECT_GT(sign * side, 1e-2f * r.length()) << "sign " << sign;
        EXPECT_LT(std::abs(up), 0.05f * std::abs(side));
        EXPECT_TRUE(r.slice_bit_exact(s.lattice_relaxed, 0));
        EXPECT_GT(sign * r.end_shift(s, true).x, 1e-2f * r.length());
    }
}

TEST(MatchDeformer, BothPairsBendDiagonally) {
    MatchRun r;
    StageData s = r.run(gradient(800, 100, 1, 1), uniform(0.01f), 2);
    glm::vec3 d = r.slice_shift(s, r.lattice.cells.z);
    float side = glm::dot(d, r.lattice.frame.x), up = glm::dot(d, r.lattice.frame.y);
    EXPECT_GT(side, 1e-2f * r.length());
    EXPECT_GT(up, 1e-2f * r.length());
    // Square cross-section, symmetric field: the diagonal is within 20%.
    EXPECT_GT(side / up, 0.8f);
    EXPECT_LT(side / up, 1.25f);
    EXPECT_TRUE(r.slice_bit_exact(s.lattice_relaxed, 0));
}

TEST(MatchDeformer, BelowEitherThresholdNothingMoves) {
    {   // Temperatures all below 550 K (gradient present).
        MatchRun r;
        StageData s = r.run(gradient(500, 40, 1, 1), uniform(0.02f), 2);
        for (auto t : s.state) EXPECT_EQ(t, glm::vec2(0.0f));
        EXPECT_LE(max_dist(s.positions, r.mesh.positions), 1e-5f * r.length());
    }
    {   // Hot with a strong gradient, but pyrolysis below 1e-3 /s.
        MatchRun r;
        StageData s = r.run(gradient(800, 100, 1, 1), uniform(5e-4f), 2);
        for (auto t : s.state) EXPECT_EQ(t, glm::vec2(0.0f));
        EXPECT_LE(max_dist(s.positions, r.mesh.positions), 1e-5f * r.length());
    }
    {   // Only the cold face below threshold: still no drive (all four must pass).
        MatchRun r;
        StageData s = r.run([](glm::vec3 p) { return p.z > 0 ? 900.0f : 500.0f; }, uniform(0.02f), 2);
        for (auto t : s.state) EXPECT_EQ(t.y, 0.0f);
        EXPECT_LE(max_dist(s.positions, r.mesh.positions), 1e-5f * r.length());
    }
}

TEST(MatchDeformer, MiddleAnchorLiftsBothEnds) {
    MatchRun r;
    r.settings.match.anchor = Anchor::middle;
    StageData s = r.run(gradient(800, 100, 0, 1), uniform(0.01f), 2);
    const int N = r.lattice.cells.z;
    float up0 = glm::dot(r.slice_shift(s, 0), r.lattice.frame.y);
    float upN = glm::dot(r.slice_shift(s, N), r.lattice.frame.y);
    EXPECT_GT(up0, 1e-2f * r.length()) << "start end must lift (U shape)";
    EXPECT_GT(upN, 1e-2f * r.length()) << "far end must lift (U shape)";
    EXPECT_TRUE(r.slice_bit_exact(s.lattice_deformed, N / 2));
    EXPECT_TRUE(r.slice_bit_exact(s.lattice_relaxed, N / 2));
    EXPECT_GT(r.end_shift(s, false).y, 1e-2f * r.length());
    EXPECT_GT(r.end_shift(s, true).y, 1e-2f * r.length());
}

TEST(MatchDeformer, EndAnchorTurnsStartEnd) {
    MatchRun r;
    r.settings.match.anchor = Anchor::end;
    StageData s = r.run(gradient(800, 100, 0, 1), uniform(0.01f), 2);
    const int N = r.lattice.cells.z;
    EXPECT_GT(glm::dot(r.slice_shift(s, 0), r.lattice.frame.y), 1e-2f * r.length());
    EXPECT_TRUE(r.slice_bit_exact(s.lattice_relaxed, N));
}

TEST(MatchDeformer, AngleAccumulatesLinearlyAtConstantFields) {
    MatchRun r;
    r.settings.match.max_bend_strain = 0.0f;  // the cross-section limit is tested below
    std::vector<StageData> each;
    const float dt = 0.1f;
    r.run(gradient(800, 100, 1, 1), gradient(0.02f, 0.005f, 1, 0), 6, dt, &each);
    const auto& d0 = each[0].drive;
    bool any = false;
    for (std::size_t s = 0; s < each.size(); ++s) {
        ASSERT_TRUE(bit_equal_vec(each[s].drive, d0)) << "drive changed at constant fields";
        for (std::size_t k = 0; k < d0.size(); ++k) {
            glm::vec2 want = float(s + 1) * dt * d0[k];
            EXPECT_NEAR(each[s].state[k].x, want.x, 1e-5f * std::abs(want.x) + 1e-9f);
            EXPECT_NEAR(each[s].state[k].y, want.y, 1e-5f * std::abs(want.y) + 1e-9f);
            any |= d0[k] != glm::vec2(0.0f);
        }
    }
    EXPECT_TRUE(any) << "premise: a non-zero drive";
}

TEST(MatchDeformer, InstantaneousModeAndMaxAngle) {
    {
        MatchRun r;
        r.settings.match.instantaneous = true;
        r.settings.match.max_bend_strain = 0.0f;
        std::vector<StageData> each;
        r.run(gradient(800, 100, 1, 1), uniform(0.01f), 3, 0.5f, &each);
        for (auto& s : each) EXPECT_TRUE(bit_equal_vec(s.state, s.drive));
    }
    {
        MatchRun r;
        r.settings.match.max_angle = 0.02f;
        r.settings.match.max_bend_strain = 0.0f;
        StageData s = r.run(gradient(800, 100, 1, 1), uniform(0.01f), 5, 0.5f);
        bool reached = false;
        for (auto t : s.state) {
            EXPECT_LE(std::abs(t.x), 0.02f);
            EXPECT_LE(std::abs(t.y), 0.02f);
            reached |= std::abs(t.y) == 0.02f;
        }
        EXPECT_TRUE(reached) << "premise: the drive is strong enough to hit the clamp";
    }
}

TEST(MatchDeformer, HeatOnlyFarHalfKeepsNearHalfStraight) {
    MatchRun r;
    r.run(uniform(900), uniform(0.01f), 1);  // to learn the lattice
    float xmid = r.lattice.frame.origin.x + 0.5f * r.lattice.extent.z;
    StageData s = r.run([&](glm::vec3 p) { return p.x > xmid ? 800.0f + 100.0f * p.z / kHalf : 900.0f; },
                        uniform(0.01f), 2);
    const int N = r.lattice.cells.z;
    for (int k = 0; k < N; ++k) {
        // Cells touching the boundary may hold straddling triangles: judged only 1.5 cells away.
        bool heated = r.lattice.cell_center(0, 0, k).x > xmid + 1.5f * r.lattice.cell_size().z;
        bool cold = r.lattice.cell_center(0, 0, k).x < xmid - 1.5f * r.lattice.cell_size().z;
        if (cold) {
            EXPECT_EQ(s.state[k], glm::vec2(0.0f)) << "cell " << k;
        }
        if (heated) {
            EXPECT_GT(s.state[k].y, 0.0f) << "cell " << k;
        }
    }
    // Slices up to the first heated cell stay at rest (to rounding).
    for (int k = 0; k <= N / 2 - 2; ++k)
        EXPECT_LE(glm::length(r.slice_shift(s, k)), 1e-5f * r.length()) << "slice " << k;
    EXPECT_GT(glm::dot(r.slice_shift(s, N), r.lattice.frame.y), 1e-2f * r.length());
}

TEST(MatchDeformer, ThickObjectBendsToTheLimitWithoutTearing) {
    // A matchstick 20× thicker (s/(2h) ≈ 8, like a user's mesh normalized to the match's
    // length), heated hard on +y every step: each cell's bend saturates at the bend-strain
    // limit, and the bent lattice still stretches no spring beyond (1+τ) before relaxation,
    // inverts nothing, and lifts the free end visibly.
    MatchRun r;
    for (auto& p : r.mesh.positions) p.y *= 20.0f, p.z *= 20.0f;
    CpuDeformer d(r.mesh.view(), r.settings);
    const Lattice& l = d.binding().lattice;
    const float h = l.cell_size().z, tau = r.settings.relax.tau;
    const glm::vec2 half = 0.5f * glm::vec2(l.extent.x, l.extent.y);
    EXPECT_GT(half.y / h, 5.0f) << "premise: a thick cross-section";
    const FieldFn T = gradient(800, 100, 0, 0.05f);  // ±100 K across the thick section
    std::vector<float> t(r.mesh.positions.size()), pyro(t.size(), 0.01f);
    for (std::size_t i = 0; i < t.size(); ++i) t[i] = T(r.mesh.positions[i]);
    FieldsView fv{t.data(), pyro.data(), t.size(), FieldDomain::per_vertex};
    StageData s;
    float e_reached = 0.0f;
    for (int step = 0; step < 40; ++step) {
        d.step(fv, 0.25f);
        d.read_stages(s);
        EXPECT_LE(d.stats().max_stretch_before, 1.0f + tau + 1e-5f) << "step " << step;
        EXPECT_EQ(d.stats().inverted_tets, 0u) << "step " << step;
        for (auto b : s.state) {
            const float e = (std::abs(b.x) * half.x + std::abs(b.y) * half.y) / h;
            EXPECT_LE(e, r.settings.match.max_bend_strain * (1.0f + 1e-5f));
            e_reached = std::max(e_reached, e);
        }
    }
    EXPECT_GT(e_reached, 0.99f * r.settings.match.max_bend_strain) << "premise: the limit is reached";
    glm::vec3 tip(0.0f);
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i) {
            const auto v = l.vertex_index(i, j, l.cells.z);
            tip += 0.25f * (s.lattice_relaxed[v] - d.binding().rest_lattice[v]);
        }
    EXPECT_GT(glm::length(tip), 0.03f * glm::length(l.extent)) << "bends visibly";
}
