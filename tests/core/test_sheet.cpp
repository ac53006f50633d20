// Sheet crumpling (docs/design.md §5): drive, the fold-accumulation formula (re-derived here in
// double precision), axis policies, mirror symmetry, thread independence, and the
// observable behaviour through CpuDeformer on the procedural sheet.
//
// Tolerances, S = lattice extent diagonal: identity 1e-6·S; formula re-derivation
// 1e-4·S (a float sum over all cells of terms up to ~S); mirror symmetry 1e-5·S; a "real"
// motion is asserted to be at least 1e-3·S.
#include <cmath>
#include <functional>

#include <simffd/detail/shared_math.hpp>

#include "sheet_test_util.hpp"

using namespace simffd;
using namespace simffd_test;

namespace {

// docs/design.md §5 in double precision.
std::vector<glm::dvec3> reference_sheet(const Lattice& l, const std::vector<glm::vec2>& fold,
                                        const SheetParams& sp) {
    auto rest = l.rest_vertices();
    std::vector<glm::dvec3> out(rest.begin(), rest.end());
    glm::dvec3 n(l.frame.z);
    glm::dvec3 h(l.cell_size());
    for (int j = 0; j < l.cells.y; ++j)
        for (int i = 0; i < l.cells.x; ++i) {
            double A = fold[i + l.cells.x * j].x;
            if (A == 0.0) continue;
            int axis = simffd::shared::simffd_fold_axis(i, j, int(sp.axis_policy), sp.seed);
            glm::dvec3 u = axis == 0 ? glm::dvec3(l.frame.x) : glm::dvec3(l.frame.y);
            glm::dvec3 v = axis == 0 ? glm::dvec3(l.frame.y) : glm::dvec3(l.frame.x);
            double hv = axis == 0 ? h.y : h.x;
            glm::dvec3 c(l.cell_center(i, j, 0));
            for (std::size_t r = 0; r < rest.size(); ++r) {
                glm::dvec3 d = glm::dvec3(rest[r]) - c;
                double a = glm::dot(d, u), b = glm::dot(d, v) / hv, f = sp.falloff, w = 0.0;
                if (sp.window == FoldWindow::cosine) {
                    w = std::abs(b) < f ? std::cos(b * M_PI / (2.0 * f)) : 0.0;
                } else {
                    double x = b / f;
                    w = std::abs(x) < 2.0 ? std::exp(-2.0 * x * x) : 0.0;
                }
                out[r] += A * std::abs(a) * w * (double(sp.lift) * n - double(sp.pull) * b * v);
            }
        }
    return out;
}


// Axis of cell (i,j) inferred from the deformation of a one-hot fold: the vertex 3 cells
// along x (|b̃| = 0.5 if the axis is e_x) moves, the one 3 cells along y (|b̃| = 2.5 > f)
// does not; and vice versa.
int inferred_axis(const Lattice& l, const SheetParams& sp, int i, int j) {
    std::vector<glm::vec2> fold(l.cell_count(), glm::vec2(0.0f));
    fold[i + l.cells.x * j].x = 0.1f;
    std::vector<glm::vec3> def;
    sheet_lattice(l, fold, sp, def, 1);
    auto rest = l.rest_vertices();
    int ix = i + 3 <= l.cells.x ? i + 3 : i - 2;  // vertex column 3 cells off the centre
    int jy = j + 3 <= l.cells.y ? j + 3 : j - 2;
    float mx = glm::length(def[l.vertex_index(ix, j, 0)] - rest[l.vertex_index(ix, j, 0)]);
    float my = glm::length(def[l.vertex_index(i, jy, 0)] - rest[l.vertex_index(i, jy, 0)]);
    if (mx > 0 && my == 0) return 0;
    if (my > 0 && mx == 0) return 1;
    return -1;
}

}  // namespace

TEST(SheetDrive, TopMinusBottomWithThresholds) {
    Lattice l = make_lattice(Frame{}, glm::vec3(4, 2, 0.1f), glm::ivec3(4, 1, 1));
    SheetParams sp = params(FoldAxisPolicy::x, 4, 1);
    std::vector<glm::vec4> f(8, glm::vec4(700, 0.01f, 0.5f, 0));
    f[2 * 0 + kTop] = {800, 0.03f, 0.5f, 0};     // cell 0: top hotter
    f[2 * 1 + kBottom] = {800, 0.01f, 0.5f, 0};  // cell 1: bottom hotter
    f[2 * 2 + kTop] = {800, 0.01f, 0.0f, 0};     // cell 2: top empty
    f[2 * 3 + kBottom] = {450, 0.01f, 0.5f, 0};  // cell 3: bottom below threshold
    std::vector<glm::vec2> d;
    sheet_drive(l, f, sp, d);
    ASSERT_EQ(d.size(), 4u);
    EXPECT_NEAR(d[0].x, sp.alpha * 100 + sp.beta * 0.02f, 1e-6f);
    EXPECT_NEAR(d[1].x, -sp.alpha * 100, 1e-6f);
    EXPECT_EQ(d[2].x, 0.0f);
    EXPECT_EQ(d[3].x, 0.0f);
    for (auto x : d) EXPECT_EQ(x.y, 0.0f);
}

TEST(SheetLattice, ZeroFoldIsIdentity) {
    Rng rng(60);
    Lattice l = make_lattice(random_frame(rng), glm::vec3(8.2f, 6.1f, 0.1f), glm::ivec3(16, 12, 1));
    std::vector<glm::vec2> fold(l.cell_count(), glm::vec2(0.0f));
    std::vector<glm::vec3> def;
    for (auto p : {FoldAxisPolicy::alternate, FoldAxisPolicy::random}) {
        sheet_lattice(l, fold, params(p, 16, 12), def, 1);
        EXPECT_LE(max_dist(def, l.rest_vertices()), 1e-6f * (lattice_size(l) + glm::length(l.frame.origin)));
    }
}

TEST(SheetLattice, MatchesSpecFormula) {
    Rng rng(61);
    for (auto policy : {FoldAxisPolicy::alternate, FoldAxisPolicy::x, FoldAxisPolicy::y, FoldAxisPolicy::random})
        for (auto window : {FoldWindow::cosine, FoldWindow::gaussian}) {
            Lattice l = make_lattice(random_frame(rng), glm::vec3(8.2f, 6.1f, 0.1f), glm::ivec3(8, 6, 1));
            SheetParams sp = params(policy, 8, 6);
            sp.window = window;
            sp.seed = 77;
            sp.falloff = window == FoldWindow::cosine ? 1.5707963f : 1.2f;
            std::vector<glm::vec2> fold(l.cell_count());
            for (auto& a : fold) a = glm::vec2(rng.uni() < 0.3f ? 0.0f : rng.uni(-0.2f, 0.2f), 0.0f);
            std::vector<glm::vec3> def;
            sheet_lattice(l, fold, sp, def, 1);
            auto want = reference_sheet(l, fold, sp);
            ASSERT_EQ(def.size(), want.size());
            const double S = lattice_size(l);
            for (std::size_t v = 0; v < def.size(); ++v)
                ASSERT_LE(glm::length(glm::dvec3(def[v]) - want[v]), 1e-4 * S)
                    << "policy " << int(policy) << " window " << int(window) << " vertex " << v;
        }
}

TEST(SheetLattice, SingleFoldLiftsTowardTopAndPullsTowardAxis) {
    Lattice l = make_lattice(Frame{}, glm::vec3(8, 8, 0.1f), glm::ivec3(8, 8, 1));
    SheetParams sp = params(FoldAxisPolicy::x, 8, 8);
    std::vector<glm::vec2> fold(l.cell_count(), glm::vec2(0.0f));
    const int ci = 3, cj = 4;
    fold[ci + 8 * cj].x = 0.1f;  // hotter top
    std::vector<glm::vec3> def;
    sheet_lattice(l, fold, sp, def, 1);
    auto rest = l.rest_vertices();
    glm::vec3 c = l.cell_center(ci, cj, 0);
    int lifted = 0;
    for (std::size_t v = 0; v < rest.size(); ++v) {
        glm::vec3 d = def[v] - rest[v];
        float b = (rest[v].y - c.y) / l.cell_size().y;
        float a = rest[v].x - c.x;
        EXPECT_GE(d.z, 0.0f) << "vertex " << v << " must not move away from the hot top";
        EXPECT_EQ(d.x, 0.0f) << "axis e_x: no motion along the axis";
        if (std::abs(b) >= sp.falloff) {
            EXPECT_EQ(d, glm::vec3(0.0f)) << "vertex " << v << " outside the window moved";
        } else if (std::abs(a) > 0.5f) {
            EXPECT_GT(d.z, 0.0f);
            EXPECT_LT(d.y * b, 0.0f) << "vertex " << v << " must be pulled toward the axis";
            ++lifted;
        }
    }
    EXPECT_GT(lifted, 8);
    // The lift grows with the distance along the axis (|a|).
    auto dz = [&](int i, int j) { auto v = l.vertex_index(i, j, 0); return def[v].z - rest[v].z; };
    EXPECT_GT(dz(8, cj), dz(6, cj));
    EXPECT_GT(dz(0, cj), dz(2, cj));
}

TEST(SheetLattice, MirrorSymmetricFieldGivesMirrorSymmetricLattice) {
    Rng rng(62);
    const int NX = 8, NY = 6;
    Lattice l = make_lattice(random_frame(rng), glm::vec3(8.2f, 6.1f, 0.1f), glm::ivec3(NX, NY, 1));
    auto rest = l.rest_vertices();
    glm::vec3 centre = l.frame.origin + 0.5f * l.extent.x * l.frame.x + 0.5f * l.extent.y * l.frame.y;
    for (int mirror_axis = 0; mirror_axis < 2; ++mirror_axis)
        for (auto policy : {FoldAxisPolicy::x, FoldAxisPolicy::y}) {
            std::vector<glm::vec2> fold(l.cell_count(), glm::vec2(0.0f));
            for (int j = 0; j < NY; ++j)
                for (int i = 0; i < NX; ++i) {
                    int mi = mirror_axis == 0 ? NX - 1 - i : i, mj = mirror_axis == 0 ? j : NY - 1 - j;
                    if (mi + NX * mj < i + NX * j) continue;
                    float a = rng.uni(-0.2f, 0.2f);
                    fold[i + NX * j].x = a;
                    fold[mi + NX * mj].x = a;
                }
            std::vector<glm::vec3> def;
            sheet_lattice(l, fold, params(policy, NX, NY), def, 1);
            glm::vec3 m = mirror_axis == 0 ? l.frame.x : l.frame.y;
            auto reflect = [&](glm::vec3 p) { return p - 2.0f * glm::dot(p - centre, m) * m; };
            const float S = lattice_size(l);
            for (int k = 0; k <= 1; ++k)
                for (int j = 0; j <= NY; ++j)
                    for (int i = 0; i <= NX; ++i) {
                        int mi = mirror_axis == 0 ? NX - i : i, mj = mirror_axis == 0 ? j : NY - j;
                        glm::vec3 p = def[l.vertex_index(i, j, k)], q = def[l.vertex_index(mi, mj, k)];
                        ASSERT_LE(glm::length(reflect(p) - q), 1e-5f * S)
                            << "mirror " << mirror_axis << " policy " << int(policy) << " vertex " << i << "," << j;
                    }
            EXPECT_GT(max_dist(def, rest), 1e-3f * S) << "premise: the fold moved something";
        }
}

TEST(SheetLattice, FoldAxisPoliciesPerCell) {
    const int NX = 6, NY = 6;
    Lattice l = make_lattice(Frame{}, glm::vec3(6, 6, 0.1f), glm::ivec3(NX, NY, 1));
    for (auto policy : {FoldAxisPolicy::alternate, FoldAxisPolicy::x, FoldAxisPolicy::y, FoldAxisPolicy::random}) {
        SheetParams sp = params(policy, NX, NY);
        sp.seed = 3;
        int n0 = 0;
        for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i) {
                int want = policy == FoldAxisPolicy::x   ? 0
                           : policy == FoldAxisPolicy::y ? 1
                           : policy == FoldAxisPolicy::alternate
                               ? ((i + j) & 1)
                               : simffd::shared::simffd_fold_axis(i, j, simffd::shared::SIMFFD_AXIS_RANDOM, 3u);
                int got = inferred_axis(l, sp, i, j);
                EXPECT_EQ(got, want) << "policy " << int(policy) << " cell " << i << "," << j;
                n0 += got == 0;
            }
        if (policy == FoldAxisPolicy::random) {
            EXPECT_GT(n0, 0) << "random policy picked e_y everywhere";
            EXPECT_LT(n0, NX * NY) << "random policy picked e_x everywhere";
        }
    }
}

TEST(SheetLattice, RandomPolicyDeterministicAndSeeded) {
    Lattice l = make_lattice(Frame{}, glm::vec3(8, 8, 0.1f), glm::ivec3(16, 16, 1));
    Rng rng(63);
    std::vector<glm::vec2> fold(l.cell_count());
    for (auto& a : fold) a = glm::vec2(rng.uni(-0.1f, 0.1f), 0.0f);
    SheetParams sp = params(FoldAxisPolicy::random, 16, 16);
    std::vector<glm::vec3> a, b, c;
    sp.seed = 11;
    sheet_lattice(l, fold, sp, a, 1);
    sheet_lattice(l, fold, sp, b, 2);
    sp.seed = 12;
    sheet_lattice(l, fold, sp, c, 1);
    EXPECT_TRUE(bit_equal_vec(a, b));
    EXPECT_GT(max_dist(a, c), 1e-3f * lattice_size(l)) << "the seed must matter";
}

TEST(SheetLattice, ResultIndependentOfThreadCount) {
    const int N = 64;  // 65·65·2 = 8450 lattice vertices: two threads really split
    Lattice l = make_lattice(Frame{}, glm::vec3(8, 8, 0.1f), glm::ivec3(N, N, 1));
    Rng rng(64);
    std::vector<glm::vec2> fold(l.cell_count());
    for (auto& a : fold) a = glm::vec2(rng.uni(-0.05f, 0.05f), 0.0f);
    SheetParams sp = params(FoldAxisPolicy::alternate, N, N);
    std::vector<glm::vec3> a, b, c;
    sheet_lattice(l, fold, sp, a, 1);
    sheet_lattice(l, fold, sp, b, 2);
    sheet_lattice(l, fold, sp, c, 0);
    EXPECT_TRUE(bit_equal_vec(a, b));
    EXPECT_TRUE(bit_equal_vec(a, c));
}

// ---------------------------------------------------------------------------------------
// Through CpuDeformer

TEST(SheetDeformer, HotterTopCurlsTowardTop) {
    for (float sign : {1.0f, -1.0f}) {
        SheetRun r;
        StageData s = r.run([&](glm::vec3, bool top) { return 750.0f + sign * (top ? 50.0f : -50.0f); }, 0.01f);
        const float S = lattice_size(r.lattice);
        for (auto a : s.state) EXPECT_GT(sign * a.x, 0.0f);
        for (std::size_t v = 0; v < s.lattice_deformed.size(); ++v)
            EXPECT_GE(sign * r.lift(s.lattice_deformed[v], r.rest_lattice[v]), -1e-6f * S);
        double mean = 0.0;
        for (std::size_t v = 0; v < s.positions.size(); ++v) mean += sign * r.lift(s.positions[v], r.mesh.positions[v]);
        mean /= double(s.positions.size());
        EXPECT_GT(mean, 1e-3 * S) << "sign " << sign;
    }
}

TEST(SheetDeformer, HeatedPatchLiftsDistantVertices) {
    SheetRun r;
    // Heat the 2×2 central cells' top only.
    StageData s = r.run(
        [&](glm::vec3 p, bool top) {
            glm::vec2 g = r.from_centre(p);
            return std::abs(g.x) < 1.0f && std::abs(g.y) < 1.0f && top ? 800.0f : 700.0f;
        },
        0.01f);
    const float S = lattice_size(r.lattice);
    int heated = 0;
    for (auto a : s.state) heated += a.x != 0.0f;
    EXPECT_GT(heated, 0);
    EXPECT_LE(heated, 4) << "premise: only the central patch is heated";
    float far_lift = 0.0f;
    for (std::size_t v = 0; v < s.positions.size(); ++v) {
        glm::vec2 g = r.from_centre(r.mesh.positions[v]);
        if (std::abs(g.x) > 2.5f || std::abs(g.y) > 2.5f)
            far_lift = std::max(far_lift, r.lift(s.positions[v], r.mesh.positions[v]));
    }
    EXPECT_GT(far_lift, 1e-3f * S) << "vertices away from the heated cells must lift";
}

TEST(SheetDeformer, BelowThresholdOrUniformIsIdentity) {
    for (int c = 0; c < 2; ++c) {
        SheetRun r;
        StageData s = c == 0 ? r.run([](glm::vec3, bool top) { return top ? 490.0f : 400.0f; }, 0.01f, 3)
                             : r.run([](glm::vec3, bool) { return 900.0f; }, 0.01f, 3);
        for (auto a : s.state) EXPECT_EQ(a, glm::vec2(0.0f));
        const float S = lattice_size(r.lattice);
        EXPECT_LE(max_dist(s.lattice_deformed, r.rest_lattice), 1e-6f * S);
        EXPECT_LE(max_dist(s.positions, r.mesh.positions), 1e-5f * S);
    }
}
