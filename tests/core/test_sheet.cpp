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

#include "test_util.hpp"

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

SheetParams params(FoldAxisPolicy p, int nx, int ny) {
    SheetParams sp;
    sp.cells_x = nx;
    sp.cells_y = ny;
    sp.axis_policy = p;
    return sp;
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

namespace {
struct SheetRun {
    Mesh mesh = make_sheet(3000);
    DeformerSettings settings;
    Lattice lattice;
    std::vector<glm::vec3> rest_lattice;
    SheetRun() {
        settings.model = Model::sheet;
        settings.sheet.cells_x = 8;
        settings.sheet.cells_y = 6;
        settings.threads = 1;
        lattice = fit_sheet_lattice(mesh.view(), 8, 6, settings.padding);
    }
    // Displacement along the lattice normal e_z.
    float lift(glm::vec3 moved, glm::vec3 rest) const { return glm::dot(moved - rest, lattice.frame.z); }
    // Lattice grid coordinates of a rest point, relative to the sheet's centre.
    glm::vec2 from_centre(glm::vec3 p) const {
        glm::vec3 g = lattice.to_grid(p);
        return {g.x - 0.5f * float(lattice.cells.x), g.y - 0.5f * float(lattice.cells.y)};
    }
    // Per-triangle fields from the triangle's centroid and whether it faces +e_z.
    StageData run(const std::function<float(glm::vec3, bool)>& T, float P, int steps = 1, float dt = 0.5f) {
        CpuDeformer d(mesh.view(), settings);
        EXPECT_TRUE(bit_equal(d.binding().lattice.frame.z, lattice.frame.z));
        EXPECT_TRUE(bit_equal(d.binding().lattice.frame.origin, lattice.frame.origin));
        MeshView v = mesh.view();
        std::vector<float> t(v.triangle_count()), p(v.triangle_count(), P);
        for (std::size_t i = 0; i < t.size(); ++i)
            t[i] = T(tri_centroid(v, i), glm::dot(tri_normal_raw(v, i), lattice.frame.z) > 0);
        StageData s;
        for (int i = 0; i < steps; ++i) d.step({t.data(), p.data(), t.size(), FieldDomain::per_triangle}, dt);
        d.read_stages(s);
        rest_lattice = d.binding().rest_lattice;
        return s;
    }
};
}  // namespace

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

// ---------------------------------------------------------------------------------------
// Issue 13: hinge folds (local, any axis angle), the literal mode kept bit for bit, and the
// spring model. Tolerances: "stays put" is 1e-6·S (S = lattice diagonal), "moves" 1e-3·S.

namespace {

SheetParams hinge_params(FoldAxisPolicy policy, int nx, int ny) {
    SheetParams sp = params(policy, nx, ny);
    sp.fold_mode = FoldMode::hinge;
    sp.lift = 4.0f;
    return sp;
}

// Largest |L/L0 − 1| over the lattice springs.
double max_strain(const Lattice& l, const std::vector<glm::vec3>& x) {
    const Springs s = build_springs(l);
    double worst = 0.0;
    for (std::size_t e = 0; e < s.edges.size(); ++e) {
        const double L = glm::length(glm::dvec3(x[s.edges[e].y]) - glm::dvec3(x[s.edges[e].x]));
        worst = std::max(worst, std::abs(L / double(s.edge_rest_lengths[e]) - 1.0));
    }
    return worst;
}

}  // namespace

// A single hot cell moves the vertices next to it, and those a few cells away along its
// axis (beyond the reach f_u) or across it (beyond f) stay exactly where they were. The
// literal mode, as a premise, does move the far vertices along the axis (issue 13).
TEST(SheetHinge, SingleHotCellIsLocal) {
    const int N = 16;
    Lattice l = make_lattice(Frame{}, glm::vec3(8, 8, 0.1f), glm::ivec3(N, N, 1));
    const float S = lattice_size(l);
    const auto rest = l.rest_vertices();
    std::vector<glm::vec2> fold(l.cell_count(), glm::vec2(0.0f));
    const int ci = 7, cj = 8;
    fold[ci + N * cj].x = 0.1f;
    for (auto policy : {FoldAxisPolicy::x, FoldAxisPolicy::angle}) {
        SheetParams sp = hinge_params(policy, N, N);
        sp.seed = 3;
        sp.sink = 0.0f;  // the pure hinge: the sink would lower the cell's own corners too
        std::vector<glm::vec3> def;
        sheet_lattice(l, fold, sp, def, 1);
        int near_moved = 0;
        for (int k = 0; k <= 1; ++k)
            for (int j = 0; j <= N; ++j)
                for (int i = 0; i <= N; ++i) {
                    const std::size_t v = l.vertex_index(i, j, k);
                    // Distance of the vertex from the cell centre, in cells.
                    const float dx = float(i) - (ci + 0.5f), dy = float(j) - (cj + 0.5f);
                    const float moved = glm::length(def[v] - rest[v]);
                    if (std::abs(dx) <= 0.5f && std::abs(dy) <= 0.5f) near_moved += moved > 1e-3f * S;
                    const float reach = std::sqrt(sp.reach * sp.reach + sp.falloff * sp.falloff);
                    if (std::hypot(dx, dy) > reach + 0.01f) {
                        ASSERT_LE(moved, 1e-6f * S) << "policy " << int(policy) << " vertex " << i << "," << j << "," << k;
                    }
                }
        // All 8 corners of the hot cell move for an e_x axis; an oblique axis may pass
        // (nearly) through two opposite corners, which a rotation about it leaves in place.
        EXPECT_GE(near_moved, policy == FoldAxisPolicy::x ? 8 : 4) << "policy " << int(policy);
    }
    // Premise: the literal eq. 4–6 moves the vertex 6 cells along the e_x axis.
    SheetParams lit = params(FoldAxisPolicy::x, N, N);
    std::vector<glm::vec3> def;
    sheet_lattice(l, fold, lit, def, 1);
    const std::size_t far = l.vertex_index(ci + 7, cj, 0);
    EXPECT_GT(glm::length(def[far] - rest[far]), 1e-3f * S);
}

// fold_mode literal is the pre-issue-13 sheet_lattice: bit for bit the plain loop over all
// cells in ascending order of simffd_fold_displacement (eq. 4–6, docs/design.md §5).
TEST(SheetHinge, LiteralModeIsEq456BitForBit) {
    Rng rng(131);
    for (auto policy : {FoldAxisPolicy::alternate, FoldAxisPolicy::x, FoldAxisPolicy::y, FoldAxisPolicy::random})
        for (auto window : {FoldWindow::cosine, FoldWindow::gaussian}) {
            Lattice l = make_lattice(random_frame(rng), glm::vec3(8.2f, 6.1f, 0.1f), glm::ivec3(13, 9, 1));
            SheetParams sp = params(policy, 13, 9);
            sp.fold_mode = FoldMode::literal;
            sp.window = window;
            sp.seed = 5;
            std::vector<glm::vec2> fold(l.cell_count());
            for (auto& a : fold) a = glm::vec2(rng.uni() < 0.3f ? 0.0f : rng.uni(-0.2f, 0.2f), 0.0f);
            std::vector<glm::vec3> def;
            sheet_lattice(l, fold, sp, def, 2);
            const auto rest = l.rest_vertices();
            const glm::vec3 h = l.cell_size();
            for (std::size_t v = 0; v < rest.size(); ++v) {
                glm::vec3 sum(0.0f);
                for (int j = 0; j < l.cells.y; ++j)
                    for (int i = 0; i < l.cells.x; ++i) {
                        const bool y = shared::simffd_fold_axis(i, j, int(sp.axis_policy), sp.seed) == 1;
                        const float A = fold[i + l.cells.x * j].x;
                        if (A == 0.0f) continue;
                        sum += shared::simffd_fold_displacement(
                            rest[v] - l.cell_center(i, j, 0), y ? l.frame.y : l.frame.x,
                            y ? l.frame.x : l.frame.y, l.frame.z, y ? h.x : h.y, A, sp.lift, sp.pull,
                            sp.falloff, int(sp.window));
                    }
                ASSERT_TRUE(bit_equal(def[v], rest[v] + sum))
                    << "policy " << int(policy) << " window " << int(window) << " vertex " << v;
            }
        }
}

// The hinge is a rotation: for small folds on a thin lattice, spring lengths change by
// O(A²) (halving A quarters the strain), while the literal mode's pull changes them by O(A).
TEST(SheetHinge, PreservesEdgeLengthsToFirstOrder) {
    const int N = 12;
    Lattice l = make_lattice(Frame{}, glm::vec3(6, 6, 1e-4f), glm::ivec3(N, N, 1));
    Rng rng(132);
    std::vector<glm::vec2> unit(l.cell_count());
    for (auto& a : unit) a = glm::vec2(rng.uni() < 0.5f ? 0.0f : rng.uni(0.5f, 1.0f), 0.0f);
    auto strain = [&](const SheetParams& sp, float scale) {
        std::vector<glm::vec2> fold(unit);
        for (auto& a : fold) a.x *= scale;
        std::vector<glm::vec3> def;
        sheet_lattice(l, fold, sp, def, 1);
        return max_strain(l, def);
    };
    for (auto policy : {FoldAxisPolicy::alternate, FoldAxisPolicy::angle}) {
        SheetParams sp = hinge_params(policy, N, N);
        sp.sink = 0.53f;
        const double e1 = strain(sp, 0.02f), e2 = strain(sp, 0.01f);
        EXPECT_GT(e1, 1e-6) << "premise: the fold deforms";
        EXPECT_NEAR(e1 / e2, 4.0, 0.6) << "hinge strain must be quadratic; policy " << int(policy);
        EXPECT_LT(e1, 0.1 * 0.08 * 4.0) << "and small: below (λA)² scale";
    }
    SheetParams lit = params(FoldAxisPolicy::alternate, N, N);
    const double l1 = strain(lit, 0.02f), l2 = strain(lit, 0.01f);
    EXPECT_NEAR(l1 / l2, 2.0, 0.3) << "premise: the literal pull strains to first order";
}

TEST(SheetHinge, AngleAxesDeterministicSeededAndThreadIndependent) {
    const int N = 40;
    Lattice l = make_lattice(Frame{}, glm::vec3(8, 8, 0.1f), glm::ivec3(N, N, 1));
    Rng rng(133);
    std::vector<glm::vec2> fold(l.cell_count());
    for (auto& a : fold) a = glm::vec2(rng.uni(-0.05f, 0.05f), 0.0f);
    SheetParams sp = hinge_params(FoldAxisPolicy::angle, N, N);
    sp.seed = 11;
    std::vector<glm::vec3> a, b, c, d;
    sheet_lattice(l, fold, sp, a, 1);
    sheet_lattice(l, fold, sp, b, 2);
    sheet_lattice(l, fold, sp, c, 1);
    EXPECT_TRUE(bit_equal_vec(a, b));
    EXPECT_TRUE(bit_equal_vec(a, c));
    sp.seed = 12;
    sheet_lattice(l, fold, sp, d, 1);
    EXPECT_GT(max_dist(a, d), 1e-3f * lattice_size(l)) << "the seed picks the axes";
    // The angle policy really gives angles other than the two lattice axes, spread over [0, π).
    int oblique = 0;
    for (int j = 0; j < N; ++j)
        for (int i = 0; i < N; ++i) {
            glm::vec2 u = shared::simffd_fold_direction(i, j, int(FoldAxisPolicy::angle), 11u);
            EXPECT_NEAR(glm::length(u), 1.0f, 1e-6f);
            EXPECT_GE(u.y, 0.0f);
            oblique += std::abs(u.x) < 0.9f && std::abs(u.y) < 0.9f;
        }
    EXPECT_GT(oblique, N * N / 4);
}

TEST(SheetHinge, ZeroFoldIsIdentityAndValidation) {
    Lattice l = make_lattice(Frame{}, glm::vec3(8, 6, 0.1f), glm::ivec3(8, 6, 1));
    std::vector<glm::vec2> fold(l.cell_count(), glm::vec2(0.0f));
    std::vector<glm::vec3> def;
    sheet_lattice(l, fold, hinge_params(FoldAxisPolicy::angle, 8, 6), def, 1);
    EXPECT_TRUE(bit_equal_vec(def, l.rest_vertices()));
    SheetParams bad = hinge_params(FoldAxisPolicy::x, 8, 6);
    bad.reach = 0.0f;
    EXPECT_THROW(validate_sheet_params(bad), Error);
    bad = SheetParams{};
    bad.spring_iterations = 3;
    EXPECT_THROW(validate_sheet_params(bad), Error);
    bad = SheetParams{};
    bad.max_contraction = 0.95f;
    EXPECT_THROW(validate_sheet_params(bad), Error);
}

// The spring model: the hotter face's fibres contract, and the sheet curls toward that face
// by itself: its rim rises above its centre (hot top) or sinks below it (hot bottom).
TEST(SheetSprings, CurlsTowardTheHotterFace) {
    const int N = 8;
    Lattice l = make_lattice(Frame{}, glm::vec3(4, 4, 0.25f), glm::ivec3(N, N, 1));
    const Springs springs = build_springs(l);
    const auto rest = l.rest_vertices();
    const float S = lattice_size(l);
    for (float sign : {1.0f, -1.0f}) {
        std::vector<glm::vec2> fold(l.cell_count(), glm::vec2(sign * 0.1f, 0.0f));
        SheetParams sp = params(FoldAxisPolicy::x, N, N);
        sp.method = SheetMethod::springs;
        sp.spring_iterations = 200;
        std::vector<glm::vec3> x = rest;
        for (int step = 0; step < 10; ++step) sheet_springs(l, springs, fold, sp, x, 1);
        double rim = 0.0, centre = 0.0;
        int nr = 0, nc = 0;
        for (int j = 0; j <= N; ++j)
            for (int i = 0; i <= N; ++i) {
                const std::size_t v = l.vertex_index(i, j, 0);
                const double z = glm::dot(x[v] - rest[v], l.frame.z);
                if (i == 0 || j == 0 || i == N || j == N) rim += z, ++nr;
                if (std::abs(i - N / 2) <= 1 && std::abs(j - N / 2) <= 1) centre += z, ++nc;
            }
        const double curl = rim / nr - centre / nc;
        EXPECT_GT(sign * curl, 1e-2 * S) << "sign " << sign;
        // The hot face really contracted: its in-plane extent is smaller than the other's.
        const auto extent = [&](int k) {
            return glm::length(x[l.vertex_index(N, N / 2, k)] - x[l.vertex_index(0, N / 2, k)]);
        };
        EXPECT_LT(extent(sign > 0 ? 1 : 0), extent(sign > 0 ? 0 : 1));
    }
}

TEST(SheetSprings, ZeroFoldStaysAtRestAndDeterministic) {
    const int N = 24;
    Lattice l = make_lattice(Frame{}, glm::vec3(6, 5, 0.2f), glm::ivec3(N, N, 1));
    const Springs springs = build_springs(l);
    const auto rest = l.rest_vertices();
    SheetParams sp = params(FoldAxisPolicy::x, N, N);
    sp.method = SheetMethod::springs;
    std::vector<glm::vec2> zero(l.cell_count(), glm::vec2(0.0f));
    std::vector<glm::vec3> x = rest;
    sheet_springs(l, springs, zero, sp, x, 1);
    EXPECT_LE(max_dist(x, rest), 1e-6f * lattice_size(l));
    Rng rng(134);
    std::vector<glm::vec2> fold(l.cell_count());
    for (auto& a : fold) a = glm::vec2(rng.uni(-0.1f, 0.1f), 0.0f);
    std::vector<glm::vec3> a = rest, b = rest, c = rest;
    sheet_springs(l, springs, fold, sp, a, 1);
    sheet_springs(l, springs, fold, sp, b, 2);
    sheet_springs(l, springs, fold, sp, c, 1);
    EXPECT_TRUE(bit_equal_vec(a, b));
    EXPECT_TRUE(bit_equal_vec(a, c));
    EXPECT_GT(max_dist(a, rest), 1e-4f * lattice_size(l));
}

// Through CpuDeformer: a heated central patch with hinge folds leaves the sheet's far
// vertices where they were (the literal mode lifts them: HeatedPatchLiftsDistantVertices).
TEST(SheetDeformer, HingeHeatedPatchKeepsDistantVerticesStill) {
    SheetRun r;
    r.settings.sheet.fold_mode = FoldMode::hinge;
    r.settings.sheet.axis_policy = FoldAxisPolicy::angle;
    r.settings.sheet.lift = 4.0f;
    StageData s = r.run(
        [&](glm::vec3 p, bool top) {
            glm::vec2 g = r.from_centre(p);
            return std::abs(g.x) < 1.0f && std::abs(g.y) < 1.0f && top ? 800.0f : 700.0f;
        },
        0.01f, 3);
    const float S = lattice_size(r.lattice);
    float far_move = 0.0f, near_move = 0.0f;
    for (std::size_t v = 0; v < s.positions.size(); ++v) {
        glm::vec2 g = r.from_centre(r.mesh.positions[v]);
        const float m = glm::length(s.positions[v] - r.mesh.positions[v]);
        if (std::hypot(g.x, g.y) > 4.5f) far_move = std::max(far_move, m);
        if (std::abs(g.x) < 1.0f && std::abs(g.y) < 1.0f) near_move = std::max(near_move, m);
    }
    EXPECT_GT(near_move, 1e-3f * S);
    EXPECT_LE(far_move, 1e-5f * S);
}

// The spring model through CpuDeformer: warm-started from the previous step, deterministic,
// reset() returns to rest.
TEST(SheetDeformer, SpringModelDeterministicAndResets) {
    SheetRun r;
    r.settings.sheet.method = SheetMethod::springs;
    r.settings.sheet.spring_iterations = 16;
    auto hot = [&](glm::vec3, bool top) { return top ? 800.0f : 700.0f; };
    StageData a = r.run(hot, 0.01f, 3), b = r.run(hot, 0.01f, 3);
    EXPECT_TRUE(bit_equal_vec(a.lattice_relaxed, b.lattice_relaxed));
    EXPECT_GT(max_dist(a.lattice_deformed, r.rest_lattice), 1e-3f * lattice_size(r.lattice));
    CpuDeformer d(r.mesh.view(), r.settings);
    std::vector<float> t(r.mesh.positions.size()), p(t.size(), 0.01f);
    for (std::size_t v = 0; v < t.size(); ++v) t[v] = r.mesh.positions[v].z > 0.0f ? 800.0f : 700.0f;
    d.step({t.data(), p.data(), t.size()}, 0.5f);
    ASSERT_GT(max_dist(d.stages().lattice_deformed, r.rest_lattice), 1e-3f * lattice_size(r.lattice))
        << "premise: the step moved the lattice";
    d.reset();
    EXPECT_TRUE(bit_equal_vec(d.stages().lattice_deformed, r.rest_lattice));
}
