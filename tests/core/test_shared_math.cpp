// shaders/simffd_shared.glsl through <simffd/detail/shared_math.hpp>: the math both
// backends share (docs/design.md §2, §4, §5).
//
// Tolerances: unit-cube quantities (barycentrics, local coordinates) 1e-5 absolute;
// rotations 1e-5 absolute (unit vectors); window values 1e-6.
#include <cmath>
#include <limits>
#include <set>

#include <simffd/detail/shared_math.hpp>

#include "test_util.hpp"

using namespace simffd_test;
namespace sh = simffd::shared;

namespace {
glm::vec3 corner_pos(int c) { return glm::vec3(c & 1, (c >> 1) & 1, (c >> 2) & 1); }
}  // namespace

TEST(SharedMath, PickTetBarycentricsInsideUnitCell) {
    Rng rng(30);
    for (int parity = 0; parity < 2; ++parity) {
        std::set<int> seen;
        for (int n = 0; n < 20000; ++n) {
            glm::vec3 local(rng.uni(), rng.uni(), rng.uni());
            sh::TetPick t = sh::simffd_pick_tet(local, parity);
            ASSERT_GE(t.tet, 0);
            ASSERT_LE(t.tet, 4);
            seen.insert(t.tet);
            glm::ivec4 want = sh::simffd_tet_corners(t.tet, parity);
            ASSERT_EQ(t.corners, want);
            float sum = 0.0f;
            glm::vec3 q(0.0f);
            for (int c = 0; c < 4; ++c) {
                ASSERT_GE(t.weights[c], -1e-5f) << "parity " << parity << " tet " << t.tet;
                ASSERT_LE(t.weights[c], 1.0f + 1e-5f);
                sum += t.weights[c];
                q += t.weights[c] * corner_pos(t.corners[c]);
            }
            ASSERT_NEAR(sum, 1.0f, 1e-5f);
            ASSERT_LE(glm::length(q - local), 1e-5f);
        }
        EXPECT_EQ(seen.size(), 5u) << "all five tets must be reachable";
    }
}

TEST(SharedMath, PickTetOutsideExtrapolatesAffinely) {
    Rng rng(31);
    for (int parity = 0; parity < 2; ++parity)
        for (int n = 0; n < 5000; ++n) {
            glm::vec3 local(rng.uni(-3, 4), rng.uni(-3, 4), rng.uni(-3, 4));
            sh::TetPick t = sh::simffd_pick_tet(local, parity);
            glm::vec3 q(0.0f);
            float sum = 0.0f;
            for (int c = 0; c < 4; ++c) q += t.weights[c] * corner_pos(t.corners[c]), sum += t.weights[c];
            ASSERT_NEAR(sum, 1.0f, 1e-5f);
            ASSERT_LE(glm::length(q - local), 1e-5f * (1.0f + glm::length(local)));
        }
}

TEST(SharedMath, TetCornersFollowSpecTableAndMirror) {
    const glm::ivec4 even[5] = {{0, 1, 2, 4}, {3, 1, 2, 7}, {5, 1, 4, 7}, {6, 2, 4, 7}, {1, 2, 4, 7}};
    for (int t = 0; t < 5; ++t) {
        EXPECT_EQ(sh::simffd_tet_corners(t, 0), even[t]);
        EXPECT_EQ(sh::simffd_tet_corners(t, 1), even[t] ^ glm::ivec4(1));
    }
    for (int c = 0; c < 8; ++c) EXPECT_EQ(glm::vec3(sh::simffd_corner_offset(c)), corner_pos(c));
}

TEST(SharedMath, DeformNormalMatchesCofactorForBothOrientations) {
    Rng rng(32);
    for (int n = 0; n < 500; ++n) {
        Affine A = random_affine(rng);
        glm::vec3 x0 = rng.vec(), x1 = rng.vec(), x2 = rng.vec(), x3 = rng.vec();
        glm::mat3 D = sh::simffd_edge_matrix(x0, x1, x2, x3);
        if (std::abs(glm::determinant(D)) < 0.05f) continue;
        glm::mat3 Dd = sh::simffd_edge_matrix(A(x0), A(x1), A(x2), A(x3));
        glm::vec3 nrm = rng.unit();
        glm::vec3 want = glm::normalize(glm::determinant(A.A) * glm::transpose(glm::inverse(A.A)) * nrm);
        glm::vec3 got = sh::simffd_deform_normal(D, Dd, nrm);
        ASSERT_LE(glm::length(got - want), 1e-3f) << "det D " << glm::determinant(D);
    }
    // Degenerate deformed tet: zero vector, never NaN.
    glm::mat3 D(1.0f), flat(glm::vec3(1, 0, 0), glm::vec3(0, 1, 0), glm::vec3(0, 0, 0));
    glm::vec3 z = sh::simffd_deform_normal(D, glm::mat3(0.0f), glm::vec3(0, 0, 1));
    EXPECT_EQ(z, glm::vec3(0.0f));
    glm::vec3 f = sh::simffd_deform_normal(D, flat, glm::vec3(0, 0, 1));
    EXPECT_TRUE(all_finite(f));
}

TEST(SharedMath, RotationIsRodrigues) {
    Rng rng(33);
    for (int n = 0; n < 500; ++n) {
        glm::vec3 axis = rng.unit();
        float angle = rng.uni(-3.0f, 3.0f);
        glm::mat3 R = sh::simffd_rotation(axis * angle);
        glm::mat3 want = glm::mat3(glm::rotate(glm::mat4(1.0f), angle, axis));
        for (int c = 0; c < 3; ++c) ASSERT_LE(glm::length(R[c] - want[c]), 1e-5f);
        ASSERT_NEAR(glm::determinant(R), 1.0f, 1e-5f);
        ASSERT_LE(glm::length(R * axis - axis), 1e-5f);
    }
    EXPECT_EQ(sh::simffd_rotation(glm::vec3(0.0f)), glm::mat3(1.0f));
    // Convention used by the match model: rotating about −e_x by θ>0 turns e_z toward +e_y.
    glm::vec3 z = sh::simffd_rotation(glm::vec3(-0.3f, 0, 0)) * glm::vec3(0, 0, 1);
    EXPECT_GT(z.y, 0.0f);
}

TEST(SharedMath, DriveThresholdsAndEmptyFaces) {
    const float a = 4e-4f, b = 0.5f, tt = 550.0f, pt = 1e-3f;
    glm::vec4 hot(800, 0.02f, 1.0f, 0), warm(700, 0.01f, 2.0f, 0);
    EXPECT_NEAR(sh::simffd_drive(hot, warm, a, b, tt, pt), a * 100.0f + b * 0.01f, 1e-7f);
    EXPECT_NEAR(sh::simffd_drive(warm, hot, a, b, tt, pt), -(a * 100.0f + b * 0.01f), 1e-7f);
    // At exactly the threshold: active (">=").
    EXPECT_NE(sh::simffd_drive(glm::vec4(tt, pt, 1, 0), hot, a, b, tt, pt), 0.0f);
    // Any of the four below threshold, or an empty face: zero.
    EXPECT_EQ(sh::simffd_drive(glm::vec4(549, 0.02f, 1, 0), hot, a, b, tt, pt), 0.0f);
    EXPECT_EQ(sh::simffd_drive(hot, glm::vec4(549, 0.02f, 1, 0), a, b, tt, pt), 0.0f);
    EXPECT_EQ(sh::simffd_drive(glm::vec4(800, 0.0009f, 1, 0), hot, a, b, tt, pt), 0.0f);
    EXPECT_EQ(sh::simffd_drive(hot, glm::vec4(800, 0.0009f, 1, 0), a, b, tt, pt), 0.0f);
    EXPECT_EQ(sh::simffd_drive(glm::vec4(800, 0.02f, 0, 0), warm, a, b, tt, pt), 0.0f);
    EXPECT_EQ(sh::simffd_drive(warm, glm::vec4(900, 0.03f, 0, 0), a, b, tt, pt), 0.0f);
}

TEST(SharedMath, AccumulateAndClamp) {
    EXPECT_FLOAT_EQ(sh::simffd_accumulate(0.5f, 0.2f, 0.5f, 0.0f, false), 0.6f);
    EXPECT_FLOAT_EQ(sh::simffd_accumulate(0.5f, 0.2f, 0.5f, 0.0f, true), 0.2f);
    EXPECT_FLOAT_EQ(sh::simffd_accumulate(0.5f, 2.0f, 1.0f, 1.0f, false), 1.0f);
    EXPECT_FLOAT_EQ(sh::simffd_accumulate(-0.5f, -2.0f, 1.0f, 1.0f, false), -1.0f);
    EXPECT_FLOAT_EQ(sh::simffd_accumulate(0.0f, 3.0f, 1.0f, 0.5f, true), 0.5f);
}

TEST(SharedMath, WindowShapes) {
    const float f = 1.5707963f;
    EXPECT_NEAR(sh::simffd_window(0.0f, f, sh::SIMFFD_WINDOW_COSINE), 1.0f, 1e-6f);
    EXPECT_EQ(sh::simffd_window(f, f, sh::SIMFFD_WINDOW_COSINE), 0.0f);
    EXPECT_EQ(sh::simffd_window(2.5f, f, sh::SIMFFD_WINDOW_COSINE), 0.0f);
    // With the default f = π/2 the window is cos(b) (the paper's cos(dist_v)).
    for (float b : {0.1f, 0.5f, 1.0f, 1.5f})
        EXPECT_NEAR(sh::simffd_window(b, f, sh::SIMFFD_WINDOW_COSINE), std::cos(b), 1e-6f);
    for (float b : {0.3f, 1.2f, 2.9f}) {
        EXPECT_EQ(sh::simffd_window(b, 2.0f, 0), sh::simffd_window(-b, 2.0f, 0));
        EXPECT_EQ(sh::simffd_window(b, 2.0f, 1), sh::simffd_window(-b, 2.0f, 1));
    }
    EXPECT_NEAR(sh::simffd_window(0.0f, f, sh::SIMFFD_WINDOW_GAUSSIAN), 1.0f, 1e-6f);
    EXPECT_GT(sh::simffd_window(1.0f, f, sh::SIMFFD_WINDOW_GAUSSIAN), 0.0f);
    EXPECT_EQ(sh::simffd_window(2.0f * f + 0.01f, f, sh::SIMFFD_WINDOW_GAUSSIAN), 0.0f);
}

TEST(SharedMath, IsFiniteByBits) {
    EXPECT_TRUE(sh::simffd_is_finite(0.0f));
    EXPECT_TRUE(sh::simffd_is_finite(-3.0e38f));
    EXPECT_TRUE(sh::simffd_is_finite(std::numeric_limits<float>::denorm_min()));
    EXPECT_FALSE(sh::simffd_is_finite(std::numeric_limits<float>::quiet_NaN()));
    EXPECT_FALSE(sh::simffd_is_finite(std::numeric_limits<float>::infinity()));
    EXPECT_FALSE(sh::simffd_is_finite(-std::numeric_limits<float>::infinity()));
}

TEST(SharedMath, FoldAxisPolicies) {
    int random_x = 0, differ_seed = 0;
    for (int j = 0; j < 16; ++j)
        for (int i = 0; i < 16; ++i) {
            EXPECT_EQ(sh::simffd_fold_axis(i, j, sh::SIMFFD_AXIS_X, 7u), 0);
            EXPECT_EQ(sh::simffd_fold_axis(i, j, sh::SIMFFD_AXIS_Y, 7u), 1);
            EXPECT_EQ(sh::simffd_fold_axis(i, j, sh::SIMFFD_AXIS_ALTERNATE, 7u), (i + j) & 1);
            int r = sh::simffd_fold_axis(i, j, sh::SIMFFD_AXIS_RANDOM, 7u);
            EXPECT_TRUE(r == 0 || r == 1);
            EXPECT_EQ(r, sh::simffd_fold_axis(i, j, sh::SIMFFD_AXIS_RANDOM, 7u));
            random_x += r == 0;
            differ_seed += r != sh::simffd_fold_axis(i, j, sh::SIMFFD_AXIS_RANDOM, 8u);
        }
    // 256 fair coin flips: far from all-equal; another seed changes many of them.
    EXPECT_GT(random_x, 80);
    EXPECT_LT(random_x, 176);
    // Deterministic and seeded: another seed gives another pattern. (The hash mixes the
    // seed weakly: adjacent seeds flip only ~15% of cells; the spec asks for no more.)
    EXPECT_GT(differ_seed, 0);
}
