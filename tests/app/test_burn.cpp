// The burning driver: deterministic, a horizontal match runs hotter on top, charred stays
// charred, the flame heats in world space (a curled match heats differently).
#include <burn/burn.hpp>

#include <gtest/gtest.h>

#include <simffd/error.hpp>
#include <simffd/mesh.hpp>

namespace {

using namespace simffd;

burn::Ignition match_ignition(const Mesh& m) {
    burn::Ignition ig;
    ig.point = burn::match_ignition_point(m.view());
    return ig;
}

TEST(Burn, IgnitionPointsAreTheMatchHeadAndTheSheetCorner) {
    Mesh match = make_matchstick(2000), sheet = make_sheet(2000);
    glm::vec3 head = burn::match_ignition_point(match.view());
    EXPECT_NEAR(head.x, 5.0f, 1e-4f);
    EXPECT_NEAR(head.z, 0.0f, 1e-4f);
    glm::vec3 corner = burn::sheet_ignition_point(sheet.view());
    EXPECT_NEAR(corner.x, 0.0f, 1e-5f);
    EXPECT_NEAR(corner.y, 0.0f, 1e-5f);
}

TEST(Burn, IsDeterministic) {
    Mesh m = make_matchstick(2000);
    burn::BurnSim a(m.view(), {}, match_ignition(m), 7), b(m.view(), {}, match_ignition(m), 7);
    for (int i = 0; i < 10; ++i) {
        a.step(m.positions, 0.25f);
        b.step(m.positions, 0.25f);
    }
    for (std::size_t v = 0; v < m.positions.size(); ++v) {
        ASSERT_EQ(a.temperature()[v], b.temperature()[v]) << "vertex " << v;
        ASSERT_EQ(a.pyrolysis_rate()[v], b.pyrolysis_rate()[v]) << "vertex " << v;
    }
}

TEST(Burn, HorizontalMatchIsHotterOnTop) {
    Mesh m = make_matchstick(4000);
    burn::BurnSim sim(m.view(), {}, match_ignition(m), 0);
    for (int i = 0; i < 16; ++i) sim.step(m.positions, 0.25f);
    // Mean T of the top and the bottom face of the stick near the burning head.
    double top = 0, bottom = 0;
    int nt = 0, nb = 0;
    for (std::size_t v = 0; v < m.positions.size(); ++v) {
        glm::vec3 p = m.positions[v];
        if (p.x < 3.4f || p.x > 4.3f) continue;
        if (p.z > 0.1f) top += sim.temperature()[v], ++nt;
        if (p.z < -0.1f) bottom += sim.temperature()[v], ++nb;
    }
    ASSERT_GT(nt, 0);
    ASSERT_GT(nb, 0);
    top /= nt, bottom /= nb;
    EXPECT_GT(top, 550.0);
    EXPECT_GT(top, bottom + 30.0) << "top " << top << " K, bottom " << bottom << " K";
    EXPECT_GT(sim.stats().burning_fraction, 0.0f);
}

TEST(Burn, FuelOnlyDecreasesAndCharredStaysCharred) {
    Mesh m = make_matchstick(1500);
    burn::BurnSim sim(m.view(), {}, match_ignition(m), 0);
    std::vector<float> fuel(sim.fuel().begin(), sim.fuel().end());
    std::vector<std::uint8_t> charred(m.positions.size(), 0);
    for (int i = 0; i < 48; ++i) {
        sim.step(m.positions, 0.25f);
        for (std::size_t v = 0; v < fuel.size(); ++v) {
            ASSERT_LE(sim.fuel()[v], fuel[v]) << "vertex " << v;
            ASSERT_GE(sim.pyrolysis_rate()[v], 0.0f);
            if (charred[v]) {
                ASSERT_TRUE(sim.charred()[v]) << "vertex " << v << " un-charred";
                ASSERT_EQ(sim.pyrolysis_rate()[v], 0.0f);
            }
            fuel[v] = sim.fuel()[v];
            charred[v] = sim.charred()[v];
        }
    }
    EXPECT_GT(sim.stats().charred_fraction, 0.05f);
}

TEST(Burn, FlameHeatsInWorldSpace) {
    // The same rest mesh, but the world positions of the cold tail moved right above the
    // burning head: the tail heats up only in the second run (paper §6).
    Mesh m = make_matchstick(2000);
    std::vector<glm::vec3> folded = m.positions;
    for (auto& p : folded)
        if (p.x < 1.0f) p = glm::vec3(4.2f + p.x * 0.5f, p.y, 0.5f + p.z);
    burn::BurnSim straight(m.view(), {}, match_ignition(m), 0), curled(m.view(), {}, match_ignition(m), 0);
    for (int i = 0; i < 12; ++i) {
        straight.step(m.positions, 0.25f);
        curled.step(folded, 0.25f);
    }
    float tail_straight = 0, tail_curled = 0;
    for (std::size_t v = 0; v < m.positions.size(); ++v)
        if (m.positions[v].x < 1.0f) {
            tail_straight = std::max(tail_straight, straight.temperature()[v]);
            tail_curled = std::max(tail_curled, curled.temperature()[v]);
        }
    EXPECT_LT(tail_straight, 300.0f);
    EXPECT_GT(tail_curled, tail_straight + 100.0f);
}

TEST(Burn, RejectsBadParametersAndInputs) {
    Mesh m = make_matchstick(500);
    burn::BurnParams p;
    p.plume_radius = -1.0f;
    EXPECT_THROW(burn::BurnSim(m.view(), p, match_ignition(m)), Error);
    p = {};
    p.ignition_temperature = 100.0f;
    EXPECT_THROW(burn::BurnSim(m.view(), p, match_ignition(m)), Error);
    burn::BurnSim sim(m.view(), {}, match_ignition(m));
    EXPECT_THROW(sim.step(std::vector<glm::vec3>(3), 0.1f), Error);
    EXPECT_THROW(sim.step(m.positions, 0.0f), Error);
}

}  // namespace
