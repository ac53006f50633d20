// The burning driver: deterministic, a horizontal match runs hotter on top, charred stays
// charred, the flame heats in world space (a curled match heats differently).
#include <cstdlib>
#include <burn/burn.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include <simffd/error.hpp>
#include <simffd/mesh.hpp>

#include "app_test_util.hpp"
#include "mesh_io.hpp"

namespace {

using namespace simffd;

burn::Ignition match_ignition(const Mesh& m) {
    burn::Ignition ig;
    ig.point = burn::match_ignition_point(m.view());
    return ig;
}

// An n×n flat grid of spacing h in the xy plane, every vertex shared (no welding), so the
// simulation's nodes are the vertices and its Laplacian is known: axis edges 1/h², one
// diagonal per quad 1/(2h²).
Mesh grid_mesh(int n, float h) {
    Mesh m;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) m.positions.push_back({float(i) * h, float(j) * h, 0.0f});
    for (int j = 0; j + 1 < n; ++j)
        for (int i = 0; i + 1 < n; ++i) {
            std::uint32_t a = std::uint32_t(j * n + i), b = a + 1, c = a + std::uint32_t(n), d = c + 1;
            m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
        }
    return m;
}

// No heat sources or sinks: no cooling, no igniter, and temperatures below ignition.
burn::BurnParams diffusion_only() {
    burn::BurnParams p;
    p.cooling_rate = 0.0f;
    return p;
}
burn::Ignition no_igniter() {
    burn::Ignition ig;
    ig.duration = 0.0f;
    return ig;
}

// A hot spot (450 K, below ignition) at the centre of the grid, ambient elsewhere.
std::vector<float> hot_spot(const Mesh& m, float ambient) {
    std::vector<float> t(m.positions.size(), ambient);
    glm::vec3 c = 0.5f * (m.positions.front() + m.positions.back());
    for (std::size_t v = 0; v < t.size(); ++v)
        if (glm::length(m.positions[v] - c) < 0.25f) t[v] = 450.0f;
    return t;
}

double excess_heat(std::span<const float> t, float ambient) {
    double sum = 0.0;
    for (float x : t) sum += double(x) - ambient;
    return sum;
}

Mesh load_model(const std::string& relative) {
    const std::filesystem::path path = std::filesystem::path(SIMFFD_ASSIMP_MODELS) / relative;
    if (!std::filesystem::exists(path)) return {};
    Mesh m = app::load_mesh(path.string());
    app::normalize_mesh(m, 5.0f, {2.5f, 0.0f, 0.0f});  // as the app does for a match scene
    return m;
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

TEST(Burn, AutomaticIgnitersAreTheWholeMatchEndAndTheSheetCornerVertex) {
    Mesh match = make_matchstick(4000), sheet = make_sheet(2000);
    const std::vector<std::uint32_t> end = burn::match_igniter_vertices(match.view(), 0.03f);
    ASSERT_FALSE(end.empty());
    // Exactly the vertices within 3% of the length (0.15 cm) of the +x end.
    std::size_t expected = 0;
    for (const glm::vec3& p : match.positions) expected += p.x >= 5.0f - 0.15f;
    EXPECT_EQ(end.size(), expected);
    for (std::uint32_t v : end) EXPECT_GE(match.positions[v].x, 5.0f - 0.15f) << "vertex " << v;
    // The corner vertex and what lies within 0.35 of it; radius 0: the corner alone.
    const std::vector<std::uint32_t> corner = burn::sheet_igniter_vertices(sheet.view(), 0.0f);
    ASSERT_EQ(corner.size(), 1u);
    const glm::vec3 c = sheet.positions[corner[0]];
    EXPECT_NEAR(c.x, 0.0f, 1e-5f);
    EXPECT_NEAR(c.y, 0.0f, 1e-5f);
    const std::vector<std::uint32_t> region = burn::sheet_igniter_vertices(sheet.view(), 0.35f);
    std::size_t expected_region = 0;
    for (const glm::vec3& p : sheet.positions) expected_region += glm::length(p - c) <= 0.35f;
    EXPECT_EQ(region.size(), expected_region);
    EXPECT_GT(region.size(), 1u);
    burn::Ignition bad;
    bad.vertices = {std::uint32_t(match.positions.size())};
    EXPECT_THROW(burn::BurnSim(match.view(), {}, bad), Error);
}

TEST(Burn, SnappedPointLiesOnTheMesh) {
    Mesh m = make_matchstick(2000);
    for (glm::vec3 p : {glm::vec3(6.0f, 0.0f, 0.0f), glm::vec3(2.0f, 0.3f, 0.5f), glm::vec3(2.5f, 0.0f, 0.01f)}) {
        const glm::vec3 q = burn::nearest_surface_point(m.view(), p);
        // On some triangle: in its plane and inside its edges.
        bool on = false;
        for (std::size_t t = 0; t < m.indices.size() / 3 && !on; ++t) {
            glm::vec3 a = m.positions[m.indices[3 * t]], b = m.positions[m.indices[3 * t + 1]],
                      c = m.positions[m.indices[3 * t + 2]];
            glm::vec3 n = glm::cross(b - a, c - a);
            float area2 = glm::length(n);
            if (area2 <= 0.0f) continue;
            n /= area2;
            if (std::abs(glm::dot(q - a, n)) > 1e-5f) continue;
            float u = glm::dot(glm::cross(c - b, q - b), n) / area2, v = glm::dot(glm::cross(a - c, q - c), n) / area2;
            on = u >= -1e-4f && v >= -1e-4f && 1.0f - u - v >= -1e-4f;
        }
        EXPECT_TRUE(on) << "snapped (" << q.x << ", " << q.y << ", " << q.z << ") is on no triangle";
        // And no farther than any vertex.
        for (const glm::vec3& v : m.positions) ASSERT_LE(glm::length(q - p), glm::length(v - p) + 1e-5f);
    }
    // Beyond the tip: the centre of the (flat) tip face, 1 cm away.
    const glm::vec3 tip = burn::nearest_surface_point(m.view(), {6.0f, 0.0f, 0.0f});
    EXPECT_NEAR(tip.x, 5.0f, 1e-5f);
    EXPECT_NEAR(glm::length(tip - glm::vec3(6.0f, 0.0f, 0.0f)), 1.0f, 1e-4f);
}

TEST(Burn, ImplicitDiffusionConservesHeatWithoutSources) {
    const Mesh m = grid_mesh(41, 0.05f);
    const burn::BurnParams p = diffusion_only();
    for (float dt : {0.25f, 12.0f}) {
        burn::BurnSim sim(m.view(), p, no_igniter());
        sim.set_temperature(hot_spot(m, p.ambient_temperature));
        const double before = excess_heat(sim.temperature(), p.ambient_temperature);
        const float peak = sim.stats().max_temperature;
        for (int i = 0; i < 8; ++i) sim.step(m.positions, dt);
        const double after = excess_heat(sim.temperature(), p.ambient_temperature);
        // Heat moved (the peak fell) but its total stayed: within 1e-4 relative (the Jacobi
        // sweeps stop short of the exact backward-Euler solution, which conserves exactly;
        // measured 6e-6 at dt 0.25 s, 5e-5 at 12 s).
        EXPECT_LT(sim.stats().max_temperature, 449.0f) << "dt " << dt << ": nothing diffused (peak " << peak << ")";
        EXPECT_NEAR(after, before, 1e-4 * before) << "dt " << dt;
        EXPECT_FALSE(sim.ever_ignited());
    }
}

TEST(Burn, ImplicitDiffusionMatchesTheExplicitSolutionForSmallDt) {
    const int n = 41;
    const float h = 0.05f;
    const Mesh m = grid_mesh(n, h);
    const burn::BurnParams p = diffusion_only();
    burn::BurnSim sim(m.view(), p, no_igniter());
    std::vector<float> ref = hot_spot(m, p.ambient_temperature);
    sim.set_temperature(ref);
    // Reference: forward Euler on the same graph Laplacian, 100 substeps per step of 0.01 s
    // (D·h_sub·Σw = 0.004·1e-4·1200 ≈ 5e-4, far inside its stability limit).
    std::vector<std::vector<std::pair<std::size_t, double>>> nb(m.positions.size());
    for (std::size_t t = 0; t < m.indices.size(); t += 3)
        for (int e = 0; e < 3; ++e) {
            std::size_t a = m.indices[t + e], b = m.indices[t + (e + 1) % 3];
            double l = glm::length(m.positions[a] - m.positions[b]);
            nb[a].push_back({b, 1.0 / (l * l)});
            nb[b].push_back({a, 1.0 / (l * l)});
        }
    for (auto& list : nb) {  // every interior edge is seen from both triangles: once each
        std::sort(list.begin(), list.end());
        list.erase(std::unique(list.begin(), list.end()), list.end());
    }
    std::vector<double> x(ref.begin(), ref.end()), next(x.size());
    const double dt = 0.01, sub = dt / 100.0;
    for (int step = 0; step < 10; ++step) {
        sim.step(m.positions, float(dt));
        for (int s = 0; s < 100; ++s) {
            for (std::size_t i = 0; i < x.size(); ++i) {
                double acc = 0.0;
                for (auto [j, w] : nb[i]) acc += w * (x[j] - x[i]);
                next[i] = x[i] + sub * p.diffusivity * acc;
            }
            std::swap(x, next);
        }
    }
    // Backward Euler differs from the exact solution by O(dt): here ≈ 2% of the change at
    // the hot spot's rim, whose temperatures change by up to ~60 K in 0.1 s; 1.5 K bounds it.
    double worst = 0.0, moved = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) {
        worst = std::max(worst, std::abs(double(sim.temperature()[i]) - x[i]));
        moved = std::max(moved, std::abs(x[i] - double(ref[i])));
    }
    EXPECT_GT(moved, 10.0) << "the reference barely diffused: the test says nothing";
    EXPECT_LT(worst, 1.5) << "largest |implicit − explicit| " << worst << " K";
}

TEST(Burn, LargeStepsStayFiniteAndBounded) {
    const Mesh m = make_matchstick(3000);
    struct Case {
        float dt;
        float diffusivity;
        int max_substeps;
    };
    for (Case c : {Case{12.0f, 0.004f, 4096}, Case{60.0f, 0.004f, 4096}, Case{12.0f, 10.0f, 1},
                   Case{0.25f, 10.0f, 1}, Case{60.0f, 1e6f, 1}}) {
        burn::BurnParams p;
        p.diffusivity = c.diffusivity;
        p.max_substeps = c.max_substeps;
        const burn::Ignition ig = burn::auto_ignition(m.view(), true);
        burn::BurnSim sim(m.view(), p, ig);
        const float hi = std::max(p.flame_temperature, ig.temperature) * (1.0f + 1e-5f);
        const float lo = p.ambient_temperature * (1.0f - 1e-5f);
        for (int i = 0; i < 4; ++i) {
            ASSERT_NO_THROW(sim.step(m.positions, c.dt)) << "dt " << c.dt << " step " << i;
            for (std::size_t v = 0; v < m.positions.size(); ++v) {
                const float t = sim.temperature()[v];
                ASSERT_TRUE(t >= lo && t <= hi) << "dt " << c.dt << " D " << c.diffusivity << " max_substeps "
                                               << c.max_substeps << ": T " << t << " K at vertex " << v;
                ASSERT_TRUE(sim.fuel()[v] >= 0.0f && sim.fuel()[v] <= 1.0f);
                ASSERT_TRUE(sim.burnt_away()[v] >= 0.0f && sim.burnt_away()[v] <= 1.0f);
            }
            ASSERT_LE(sim.stats().max_temperature, hi);
        }
        EXPECT_TRUE(sim.ever_ignited()) << "dt " << c.dt;
    }
}

TEST(Burn, NonFiniteStateIsAnErrorNamingIt) {
    const Mesh m = make_matchstick(1000);
    burn::BurnSim sim(m.view(), {}, burn::auto_ignition(m.view(), true));
    std::vector<float> t(m.positions.size(), 300.0f);
    t[17] = std::numeric_limits<float>::quiet_NaN();
    try {
        sim.set_temperature(t);
        FAIL() << "a NaN temperature was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("temperature"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("vertex 17"), std::string::npos) << e.what();
    }
    t[17] = std::numeric_limits<float>::infinity();
    EXPECT_THROW(sim.set_temperature(t), Error);
    std::vector<glm::vec3> world = m.positions;
    world[5].y = std::numeric_limits<float>::quiet_NaN();
    try {
        sim.step(world, 0.25f);
        FAIL() << "a NaN world position was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("world position of vertex 5"), std::string::npos) << e.what();
    }
}

TEST(Burn, ThirdPartyMeshesIgniteWithTheAutomaticIgniter) {
    for (const char* file : {"OBJ/spider.obj", "PLY/Wuson.ply"}) {
        const Mesh m = load_model(file);
        if (m.positions.empty()) {
            // .ci/install-deps installs assimp-testmodels: without it CI is set up wrong.
            if (std::getenv("CI")) FAIL() << "assimp-testmodels not installed (CI=true)";
            GTEST_SKIP() << "assimp-testmodels not installed";
        }
        // The vertex igniters (match end, sheet corner) and the point igniter at the snapped
        // match point, as the app lights a match scene today.
        burn::Ignition point;
        point.point = burn::match_ignition_point(m.view());
        for (const burn::Ignition& ig : {burn::auto_ignition(m.view(), true), burn::auto_ignition(m.view(), false), point}) {
            burn::BurnSim sim(m.view(), {}, ig);
            float burning = 0.0f;
            for (int i = 0; i < 12 && burning == 0.0f; ++i) {  // 3 s
                sim.step(m.positions, 0.25f);
                burning = sim.stats().burning_fraction;
            }
            EXPECT_GT(burning, 0.0f) << file << ": nothing burns within 3 s";
            EXPECT_TRUE(sim.ever_ignited()) << file;
        }
    }
}

TEST(Burn, EverIgnitedIsFalseWhenTheIgniterIsTooCool) {
    const Mesh m = make_matchstick(1000);
    burn::Ignition ig = burn::auto_ignition(m.view(), true);
    ig.temperature = 400.0f;  // below ignition_temperature (520 K)
    burn::BurnSim cool(m.view(), {}, ig), lit(m.view(), {}, burn::auto_ignition(m.view(), true));
    for (int i = 0; i < 12; ++i) cool.step(m.positions, 0.25f), lit.step(m.positions, 0.25f);
    EXPECT_FALSE(cool.ever_ignited());
    EXPECT_EQ(cool.stats().burning_fraction, 0.0f);
    EXPECT_TRUE(lit.ever_ignited());
}

TEST(Burn, BurntAwayRisesOnlyAfterCharring) {
    // The sheet burns through within a few seconds of charring; the match keeps its char.
    struct Model {
        Mesh mesh;
        bool match;
    };
    for (const Model& model : {Model{make_sheet(3000), false}, Model{make_matchstick(3000), true}}) {
        const Mesh& m = model.mesh;
        burn::BurnSim sim(m.view(), {}, burn::auto_ignition(m.view(), model.match));
        const std::size_t nv = m.positions.size();
        std::vector<float> charred_at(nv, -1.0f), burnt(nv, 0.0f);
        float fastest_hole = std::numeric_limits<float>::infinity();  // s from charring to 0.5
        for (int i = 0; i < 80; ++i) {  // 20 s
            sim.step(m.positions, 0.25f);
            const float now = float(sim.time());
            for (std::size_t v = 0; v < nv; ++v) {
                const float b = sim.burnt_away()[v];
                if (sim.charred()[v] && charred_at[v] < 0.0f) charred_at[v] = now;
                if (!sim.charred()[v]) ASSERT_EQ(b, 0.0f) << "vertex " << v << " burns away uncharred";
                ASSERT_GE(b, burnt[v]) << "vertex " << v << ": burnt_away fell";
                ASSERT_LE(b, 1.0f);
                if (b >= 0.5f && burnt[v] < 0.5f) fastest_hole = std::min(fastest_hole, now - charred_at[v]);
                burnt[v] = b;
            }
        }
        ASSERT_GT(sim.stats().charred_fraction, 0.05f) << (model.match ? "match" : "sheet");
        double charred_burnt = 0.0;
        std::size_t charred = 0;
        for (std::size_t v = 0; v < nv; ++v)
            if (sim.charred()[v]) charred_burnt += burnt[v], ++charred;
        charred_burnt /= double(charred);
        if (model.match) {
            EXPECT_LT(charred_burnt, 0.5) << "the match lost most of its char";
        } else {
            EXPECT_LE(fastest_hole, 5.0f) << "no hole within 5 s of charring";
            EXPECT_GT(charred_burnt, 0.5) << "the charred sheet mostly stays";
        }
    }
}

TEST(Burn, ResultsDoNotDependOnTheThreadCount) {
    const Mesh m = make_matchstick(20000);
    std::vector<std::vector<float>> t;
    for (int threads : {1, 2, 3}) {
        burn::BurnParams p;
        p.threads = threads;
        burn::BurnSim sim(m.view(), p, burn::auto_ignition(m.view(), true));
        for (int i = 0; i < 8; ++i) sim.step(m.positions, 0.25f);
        ASSERT_GT(sim.stats().burning_fraction, 0.0f);
        t.emplace_back(sim.temperature().begin(), sim.temperature().end());
        t.back().insert(t.back().end(), sim.burnt_away().begin(), sim.burnt_away().end());
    }
    EXPECT_TRUE(t[0] == t[1]);
    EXPECT_TRUE(t[0] == t[2]);
}

TEST(Burn, WorkPerFrameDoesNotGrowWithTheMesh) {
    // The same scene at 2k, 20k and 200k vertices: the same reaction substeps and Jacobi
    // sweeps per frame, and a plume whose source and grid point counts are set by the
    // geometry, not the vertex count (bounded). Work is then O(V) by construction.
    std::vector<burn::BurnStats> stats;
    for (std::size_t v : {2000u, 20000u, 200000u}) {
        const Mesh m = make_matchstick(v);
        burn::BurnSim sim(m.view(), {}, burn::auto_ignition(m.view(), true));
        for (int i = 0; i < 8; ++i) sim.step(m.positions, 0.25f);
        stats.push_back(sim.stats());
    }
    for (const burn::BurnStats& s : stats) {
        EXPECT_EQ(s.substeps, stats[0].substeps);
        EXPECT_EQ(s.diffusion_iterations, stats[0].diffusion_iterations);
        EXPECT_GT(s.plume_sources, 0);
        EXPECT_LE(s.plume_sources, 1024);
        EXPECT_LE(s.plume_points, 2 * stats[0].plume_points);
    }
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

// Heating only (the metal model): nothing burns, chars or feeds a plume; the torch's hot
// spot follows its path along the bar, falling off with distance.
TEST(Burn, HeatingOnlyTorchMovesAlongItsPathAndNothingBurns) {
    const Mesh bar = make_bar(1500);
    burn::BurnParams p;
    p.heating_only = true;
    p.diffusivity = 0.12f;
    p.cooling_rate = 0.02f;
    burn::Ignition torch;
    torch.point = {2.0f, 0.0f, -0.9f};
    torch.path_end = {8.0f, 0.0f, -0.9f};
    torch.travel_time = 8.0f;
    torch.radius = 0.6f;
    torch.temperature = 1750.0f;
    torch.duration = 100.0f;
    torch.heat_transfer = 1.5f;
    burn::BurnSim sim(bar.view(), p, torch);
    auto hottest_x = [&] {
        std::size_t best = 0;
        for (std::size_t v = 0; v < bar.positions.size(); ++v)
            if (sim.temperature()[v] > sim.temperature()[best]) best = v;
        return bar.positions[best].x;
    };
    std::vector<float> peaks;
    for (int i = 1; i <= 32; ++i) {
        sim.step(bar.positions, 0.25f);
        if (i % 8 == 0) peaks.push_back(hottest_x());
        for (std::size_t v = 0; v < bar.positions.size(); ++v) {
            ASSERT_EQ(sim.pyrolysis_rate()[v], 0.0f);
            ASSERT_EQ(sim.fuel()[v], 0.0f);
            ASSERT_EQ(sim.charred()[v], 0);
            ASSERT_EQ(sim.burnt_away()[v], 0.0f);
        }
        EXPECT_EQ(sim.stats().plume_sources, 0);
    }
    // The spot travels with the torch (2 → 8 cm over 8 s), trailing it a little.
    for (std::size_t i = 1; i < peaks.size(); ++i) EXPECT_GT(peaks[i], peaks[i - 1] + 0.5f) << i;
    EXPECT_GT(peaks.back(), 6.5f);
    EXPECT_GT(sim.stats().max_temperature, 900.0f);
    // The held end, 2 cm behind the path, warms by diffusion only: far less than the spot.
    const float rise = sim.stats().max_temperature - p.ambient_temperature;
    for (std::size_t v = 0; v < bar.positions.size(); ++v)
        if (bar.positions[v].x < 0.2f) EXPECT_LT(sim.temperature()[v] - p.ambient_temperature, 0.25f * rise);
    // Bad torch paths are errors.
    torch.travel_time = -1.0f;
    EXPECT_THROW(burn::BurnSim(bar.view(), p, torch), Error);
    torch.travel_time = 1.0f;
    torch.path_end.x = NAN;
    EXPECT_THROW(burn::BurnSim(bar.view(), p, torch), Error);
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
