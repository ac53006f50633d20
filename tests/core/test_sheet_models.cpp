// The sheet's hinge folds and spring model (docs/design.md §5, docs/sheet_models.md): locality,
// the literal mode kept bit for bit, first-order edge lengths, axis angles, springs, and
// their behaviour through CpuDeformer. Tolerances as test_sheet.cpp.
#include <cmath>
#include <functional>

#include <simffd/detail/shared_math.hpp>

#include "sheet_test_util.hpp"

using namespace simffd;
using namespace simffd_test;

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
