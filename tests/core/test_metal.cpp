// Heated metal that sags (docs/design.md §12): the cantilever moments against the analytic
// w·(L−z)²/2 + P·(L−z), the section modulus, the yield falling with T, and the behaviour
// through CpuDeformer on the built-in bar (along world x, held at x = 0, gravity −z): no bend
// below yield, a sag where hot and only there, more with a denser metal, no spring-back when
// the heat moves on or goes.
//
// Tolerances: moments 1e-4 relative (float positions, double sums); "no motion" 1e-6 of the
// 10 cm bar; a sag is asserted at >= 1e-2 of the bar's length, four orders above that.
#include <algorithm>
#include <cmath>
#include <functional>

#include <simffd/detail/shared_math.hpp>

#include "test_util.hpp"

namespace simffd::shared {
using glm::atan;  // GLSL's atan(y, x)
#include "metal_shared.glsl"
}  // namespace simffd::shared

using namespace simffd;
using namespace simffd_test;

namespace {

constexpr float kG = 9.81f;

DeformerSettings metal_settings() {
    DeformerSettings s;
    s.model = Model::metal;
    s.threads = 1;
    s.metal.tip_load = 3.0f;
    return s;
}

struct BarRun {
    Mesh mesh = make_bar(1500);
    DeformerSettings settings = metal_settings();
    std::unique_ptr<CpuDeformer> deformer;
    void start() { deformer = std::make_unique<CpuDeformer>(mesh.view(), settings); }
    // One step with the per-vertex temperature T(rest position) and no pyrolysis.
    const StageData& step(const std::function<float(glm::vec3)>& T, float dt = 0.25f) {
        std::vector<float> t(mesh.positions.size()), p(mesh.positions.size(), 0.0f);
        for (std::size_t i = 0; i < t.size(); ++i) t[i] = T(mesh.positions[i]);
        deformer->step(FieldsView{t.data(), p.data(), t.size(), FieldDomain::per_vertex}, dt);
        return deformer->stages();
    }
    // Mean world-z displacement of the vertices, and of those beyond x (the free side).
    float mean_dz(float beyond_x = -1.0f) const {
        double sum = 0.0;
        std::size_t n = 0;
        for (std::size_t v = 0; v < mesh.positions.size(); ++v)
            if (mesh.positions[v].x > beyond_x) {
                sum += deformer->stages().positions[v].z - mesh.positions[v].z;
                ++n;
            }
        return float(sum / double(n));
    }
};

// Hot (1500 K) within 1 cm of x = centre, ambient elsewhere: a torch's spot.
std::function<float(glm::vec3)> hot_spot(float centre) {
    return [centre](glm::vec3 p) { return std::abs(p.x - centre) < 1.0f ? 1500.0f : 293.15f; };
}
float cold(glm::vec3) { return 293.15f; }

TEST(Metal, CantileverMomentsMatchTheAnalyticSum) {
    const Mesh bar = make_bar(1500);
    for (Anchor anchor : {Anchor::start, Anchor::end}) {
        MetalParams p;
        p.anchor = anchor;
        p.tip_load = 0.7f;
        p.density = 2700.0f;
        const Lattice l = fit_match_lattice(bar.view(), p.cells, 0.0f);
        const std::vector<glm::vec4> cells = metal_cell_data(bar.view(), l, p);
        ASSERT_EQ(cells.size(), std::size_t(p.cells));
        const double L = 0.1, w = kG * 2700.0 * 1e-4, P = kG * 0.7;  // 1 cm² section: 1e-4 m²
        for (int k = 0; k < p.cells; ++k) {
            // The pivot in m from the bar's start (the fit pads by 1e-4 of the length anyway).
            const double z = 0.01 * double(l.cell_center(0, 0, k).x);
            const double arm = anchor == Anchor::start ? L - z : z;  // to the free end
            const double expected = w * arm * arm / 2.0 + P * arm;
            EXPECT_NEAR(cells[k].x, expected, 1e-4 * expected) << "cell " << k;
            EXPECT_NEAR(cells[k].y, 0.01 * 0.01 * 0.01 / 6.0, 1e-4 * 1.6667e-7);  // b·h²/6
            // Gravity −z is −e_y of the match lattice: the far part is pulled toward −e_y.
            EXPECT_NEAR(cells[k].z, 0.0f, 1e-6f);
            EXPECT_NEAR(cells[k].w, -1.0f, 1e-6f);
        }
        // The cells nearer the held end carry more.
        for (int k = 1; k < p.cells; ++k)
            EXPECT_EQ(anchor == Anchor::start, cells[k].x < cells[k - 1].x) << k;
    }
}

TEST(Metal, BothEndsHeldMomentsMatchTheSimplySupportedBeam) {
    const Mesh bar = make_bar(1500);
    MetalParams p;
    p.both_ends = true;
    p.tip_load = 0.7f;  // at mid-span
    const Lattice l = fit_match_lattice(bar.view(), p.cells, 0.0f);
    const std::vector<glm::vec4> cells = metal_cell_data(bar.view(), l, p);
    const double L = 0.1, w = kG * 7850.0 * 1e-4, P = kG * 0.7;
    for (int k = 0; k < p.cells; ++k) {
        const double z = 0.01 * double(l.cell_center(0, 0, k).x);
        const double expected = w * z * (L - z) / 2.0 + P * std::min(z, L - z) / 2.0;
        EXPECT_NEAR(cells[k].x, expected, 1e-4 * expected) << "cell " << k;
        EXPECT_NEAR(cells[k].w, 1.0f, 1e-6f);  // sagging: the far part turns up (−ĝ = +e_y)
    }
    // Symmetric, largest at mid-span.
    EXPECT_NEAR(cells[0].x, cells[p.cells - 1].x, 1e-4f * cells[0].x);
    EXPECT_GT(cells[p.cells / 2].x, 5.0f * cells[0].x);
}

TEST(Metal, GravityAlongTheBarGivesNoMoment) {
    const Mesh bar = make_bar(800);
    MetalParams p;
    p.gravity = {-9.81f, 0.0f, 0.0f};
    p.tip_load = 5.0f;
    for (glm::vec4 c : metal_cell_data(bar.view(), fit_match_lattice(bar.view(), p.cells), p)) {
        EXPECT_EQ(c.x, 0.0f);
        EXPECT_GT(c.y, 0.0f);
    }
}

TEST(Metal, YieldFallsWithTemperature) {
    const MetalParams p;
    float last = 2.0f;
    for (float t = 200.0f; t < 2000.0f; t += 25.0f) {
        const float f = shared::simffd_metal_yield_fraction(t, p.reference_temperature,
                                                            p.softening_temperature, p.min_yield_fraction);
        EXPECT_LE(f, last) << t;
        EXPECT_GE(f, p.min_yield_fraction - 1e-7f) << t;
        EXPECT_LE(f, 1.0f) << t;
        last = f;
    }
    EXPECT_EQ(shared::simffd_metal_yield_fraction(p.reference_temperature, p.reference_temperature,
                                                  p.softening_temperature, p.min_yield_fraction), 1.0f);
    EXPECT_NEAR(shared::simffd_metal_yield_fraction(p.softening_temperature + 1.0f, p.reference_temperature,
                                                    p.softening_temperature, p.min_yield_fraction),
                p.min_yield_fraction, 1e-7f);
    // So the risk of one cell rises with its temperature.
    const glm::vec4 cell(1.0f, 1.0e-7f, 0.0f, -1.0f), material(2.5e8f, 293.15f, 1373.0f, 0.02f);
    EXPECT_LT(shared::simffd_metal_risk(300.0f, cell, material), shared::simffd_metal_risk(1000.0f, cell, material));
}

TEST(Metal, NoBendBelowYield) {
    BarRun run;
    run.start();
    for (int i = 0; i < 8; ++i) run.step(cold);
    // Also hot but strong: a bar of full strength everywhere never yields.
    BarRun strong;
    strong.settings.metal.min_yield_fraction = 1.0f;
    strong.start();
    for (int i = 0; i < 8; ++i) strong.step(hot_spot(3.0f));
    for (BarRun* r : {&run, &strong}) {
        std::vector<float> risk;
        metal_risk(r->deformer->binding(), r->deformer->stages().face_values, r->settings.metal, risk);
        for (float x : risk) EXPECT_LT(x, 1.0f);
        for (glm::vec2 s : r->deformer->stages().state) EXPECT_EQ(s, glm::vec2(0.0f));
        EXPECT_LT(max_dist(r->deformer->stages().positions, r->mesh.positions), 1e-6f * 10.0f);
    }
}

TEST(Metal, SagsWhereHotAndOnlyThere) {
    BarRun run;
    run.start();
    for (int i = 0; i < 16; ++i) run.step(hot_spot(3.0f));
    const StageData& s = run.deformer->stages();
    std::vector<float> risk;
    metal_risk(run.deformer->binding(), s.face_values, run.settings.metal, risk);
    const Lattice& l = run.deformer->binding().lattice;
    for (int k = 0; k < l.cells.z; ++k) {
        const float x = l.cell_center(0, 0, k).x;
        if (std::abs(x - 3.0f) > 1.6f) {  // cold cells: no plastic bend
            EXPECT_EQ(s.state[k], glm::vec2(0.0f)) << k;
        } else if (std::abs(x - 3.0f) < 0.5f) {
            EXPECT_GT(risk[k], 1.0f) << k;
            EXPECT_LT(s.state[k].y, -0.05f) << k;  // toward −e_y = world down
        }
    }
    // The held side stays (nearly: relaxation spreads the hot cells' strain a little), the
    // free side comes down.
    float held = 0.0f;
    for (std::size_t v = 0; v < run.mesh.positions.size(); ++v)
        if (run.mesh.positions[v].x < 1.5f)
            held = std::max(held, glm::length(s.positions[v] - run.mesh.positions[v]));
    EXPECT_LT(run.mean_dz(), -0.1f);
    EXPECT_LT(held, 0.02f * std::abs(run.mean_dz(8.0f))) << held << " " << run.mean_dz(8.0f);
    EXPECT_LT(run.mean_dz(8.0f), -0.5f);  // the far end falls furthest
    EXPECT_LT(run.mean_dz(8.0f), run.mean_dz());
}

// Pin at x = 0, roller at x = 10: the middle sags, both end centres stay at their supports'
// height, the roller slides toward the pin (the sagging bar is shorter end to end).
TEST(Metal, BothEndsHeldSagsInTheMiddleAndStaysOnItsSupports) {
    BarRun run;
    run.settings.metal.both_ends = true;
    run.settings.metal.tip_load = 6.0f;
    run.start();
    for (int i = 0; i < 16; ++i) run.step(hot_spot(5.0f));
    const Lattice& l = run.deformer->binding().lattice;
    const StageData& s = run.deformer->stages();
    auto centre = [&](const std::vector<glm::vec3>& p, int slice) {
        glm::vec3 c(0.0f);
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 2; ++i) c += p[l.vertex_index(i, j, slice)];
        return 0.25f * c;
    };
    const std::vector<glm::vec3>& rest = run.deformer->binding().rest_lattice;
    const int n = l.cells.z;
    EXPECT_LT(glm::length(centre(s.lattice_deformed, 0) - centre(rest, 0)), 1e-5f);
    EXPECT_NEAR(centre(s.lattice_deformed, n).z, centre(rest, n).z, 1e-4f);   // on its roller
    EXPECT_NEAR(centre(s.lattice_deformed, n).y, centre(rest, n).y, 1e-4f);
    EXPECT_LT(centre(s.lattice_deformed, n).x, centre(rest, n).x - 1e-3f);    // slid inward
    const float middle = centre(s.lattice_deformed, n / 2).z - centre(rest, n / 2).z;
    EXPECT_LT(middle, -0.1f);
    // The lowest point is near the middle, and the vertices near the supports barely drop.
    EXPECT_LT(run.mean_dz(4.0f) - run.mean_dz(8.5f), 0.0f);
    for (std::size_t v = 0; v < run.mesh.positions.size(); ++v) {
        if (run.mesh.positions[v].x < 0.3f || run.mesh.positions[v].x > 9.7f) {
            EXPECT_GT(s.positions[v].z - run.mesh.positions[v].z, 0.2f * middle) << v;
        }
    }
}

TEST(Metal, BendsMoreWithHigherDensity) {
    float sag[2];
    for (int i = 0; i < 2; ++i) {
        BarRun run;
        run.settings.metal.tip_load = 0.0f;  // its own weight only
        run.settings.metal.yield_strength = 2.0e6f;
        run.settings.metal.density = i == 0 ? 7850.0f : 19300.0f;
        run.start();
        for (int k = 0; k < 8; ++k) run.step(hot_spot(2.0f));
        sag[i] = run.mean_dz(8.0f);
    }
    EXPECT_LT(sag[0], -0.1f);
    EXPECT_LT(sag[1], sag[0] - 0.1f);
}

TEST(Metal, NeverSpringsBackAsTheTorchMovesOnAndCools) {
    BarRun run;
    run.start();
    std::vector<glm::vec2> last(std::size_t(run.settings.metal.cells), glm::vec2(0.0f));
    float sag = 0.0f;
    auto check = [&](const std::function<float(glm::vec3)>& T, int steps) {
        for (int i = 0; i < steps; ++i) {
            const StageData& s = run.step(T);
            for (std::size_t k = 0; k < last.size(); ++k) {
                EXPECT_LE(s.state[k].y, last[k].y) << k;  // |θ| only grows (θy <= 0 here)
                EXPECT_EQ(s.state[k].x, 0.0f);
                last[k] = s.state[k];
            }
            EXPECT_LE(run.mean_dz(8.0f), sag + 1e-6f);
            sag = run.mean_dz(8.0f);
        }
    };
    check(hot_spot(2.0f), 6);  // the torch at 2 cm ...
    check(hot_spot(5.0f), 6);  // ... moves to 5 cm ...
    const float hot_sag = sag;
    check(cold, 6);            // ... and goes out
    EXPECT_LT(hot_sag, -0.1f);
    EXPECT_EQ(sag, hot_sag);   // cold: nothing moves any more
    for (glm::vec2 d : run.deformer->stages().drive) EXPECT_EQ(d, glm::vec2(0.0f));
}

TEST(Metal, MaxAngleCapsEachCell) {
    BarRun run;
    run.settings.metal.max_angle = 0.05f;
    run.settings.metal.plastic_rate = 10.0f;
    run.start();
    for (int i = 0; i < 4; ++i) run.step(hot_spot(3.0f));
    int capped = 0;
    for (glm::vec2 s : run.deformer->stages().state) {
        EXPECT_GE(s.y, -0.05f);
        if (std::abs(s.y + 0.05f) <= 1e-6f) ++capped;
    }
    EXPECT_GT(capped, 0) << "no cell reached the cap: the test would pass if nothing bent";
}

TEST(Metal, BadInputIsAnError) {
    const Mesh bar = make_bar(500);
    auto bad = [&](auto edit) {
        DeformerSettings s = metal_settings();
        edit(s.metal);
        EXPECT_THROW(validate_settings(s), Error);
        EXPECT_THROW(CpuDeformer(bar.view(), s), Error);
    };
    bad([](MetalParams& p) { p.cells = 0; });
    bad([](MetalParams& p) { p.density = 0.0f; });
    bad([](MetalParams& p) { p.density = NAN; });
    bad([](MetalParams& p) { p.yield_strength = -1.0f; });
    bad([](MetalParams& p) { p.softening_temperature = p.reference_temperature; });
    bad([](MetalParams& p) { p.min_yield_fraction = 0.0f; });
    bad([](MetalParams& p) { p.min_yield_fraction = 1.5f; });
    bad([](MetalParams& p) { p.plastic_rate = -1.0f; });
    bad([](MetalParams& p) { p.max_angle = -0.1f; });
    bad([](MetalParams& p) { p.tip_load = INFINITY; });
    bad([](MetalParams& p) { p.gravity.z = NAN; });
    bad([](MetalParams& p) { p.meters_per_unit = 0.0f; });
    bad([](MetalParams& p) { p.anchor = Anchor::middle; });
    // A mesh without volume (one triangle) or without a cross-section.
    const Mesh flat = make_mesh({{0, 0, 0}, {5, 0, 0}, {5, 1, 0}}, {0, 1, 2});
    EXPECT_THROW(CpuDeformer(flat.view(), metal_settings()), Error);
    // The drive refuses face values of another lattice.
    CpuDeformer d(bar.view(), metal_settings());
    std::vector<float> risk;
    std::vector<glm::vec4> wrong(3, glm::vec4(0.0f));
    EXPECT_THROW(metal_risk(d.binding(), wrong, metal_settings().metal, risk), Error);
}

// The per-step formulas are float on both backends: a cell whose M, W or yield moment leaves
// float's range (a risk of 0/0 or inf/inf = NaN, which GLM's and GLSL's max() treat apart) is
// refused when the cell data are made, naming the cell and the parameter.
TEST(Metal, CellDataOutOfFloatRangeIsAnError) {
    const Mesh bar = make_bar(500);
    auto message = [](const Mesh& mesh, auto edit) {
        DeformerSettings s = metal_settings();
        edit(s.metal);
        try {
            CpuDeformer d(mesh.view(), s);
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    auto expect_names = [](const std::string& m, const char* what) {
        EXPECT_NE(m.find("metal: cell 0: "), std::string::npos) << m;
        EXPECT_NE(m.find(what), std::string::npos) << m;
    };
    // W = (1e-15 m)³/6 underflows float to 0.
    expect_names(message(bar, [](MetalParams& p) { p.meters_per_unit = 1e-15f; }), "section modulus");
    expect_names(message(bar, [](MetalParams& p) { p.meters_per_unit = 1e-15f; }), "meters_per_unit");
    // M ≈ 1e125 N·m overflows float to inf.
    expect_names(message(bar, [](MetalParams& p) { p.meters_per_unit = 1e30f; }), "bending moment");
    // The mesh's own scale: a bar 1e11 m long (in cm) has M = inf in float at the default unit.
    Mesh huge = bar;
    for (glm::vec3& x : huge.positions) x *= 1e12f;
    expect_names(message(huge, [](MetalParams&) {}), "bending moment");
    expect_names(message(huge, [](MetalParams&) {}), "the mesh's scale");
    // M = 0 (gravity along the bar) over a yield moment that underflows to 0: 0/0.
    expect_names(message(bar, [](MetalParams& p) {
                     p.gravity = {-9.81f, 0.0f, 0.0f};
                     p.yield_strength = 1e-30f;
                     p.min_yield_fraction = 1e-12f;
                 }),
                 "yield_strength");
    // In range, however extreme the units: accepted, and every risk finite.
    for (float unit : {1e-6f, 1e3f}) {
        DeformerSettings s = metal_settings();
        s.metal.meters_per_unit = unit;
        CpuDeformer d(bar.view(), s);
        std::vector<float> t(bar.positions.size(), 1500.0f), p(bar.positions.size(), 0.0f);
        d.step(FieldsView{t.data(), p.data(), t.size(), FieldDomain::per_vertex}, 0.25f);
        std::vector<float> risk;
        metal_risk(d.binding(), d.stages().face_values, s.metal, risk);
        for (float r : risk) EXPECT_TRUE(std::isfinite(r)) << unit;
        for (glm::vec2 st : d.stages().state) EXPECT_TRUE(std::isfinite(st.x) && std::isfinite(st.y)) << unit;
    }
}

// The mass comes from the enclosed volume, so the mesh must be a closed solid: an open box
// (one cap missing: the volume depends on the origin), an open tube (both caps missing: the
// volume along its axis is 0) and a double-sided wavy sheet (closed, but no volume) are
// refused; the same closed box anywhere in space is not.
TEST(Metal, MeshMustBeAClosedSolid) {
    auto message = [](const Mesh& mesh) {
        try {
            CpuDeformer d(mesh.view(), metal_settings());
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    const Mesh box = make_box({0.0f, -0.5f, -0.5f}, {10.0f, 0.5f, 0.5f});
    EXPECT_EQ(message(box), "no error");
    Mesh moved = box;
    for (glm::vec3& x : moved.positions) x += glm::vec3(300.0f, -70.0f, 25.0f);
    EXPECT_EQ(message(moved), "no error");
    Mesh open = box, tube = box;
    open.indices.resize(open.indices.size() - 6);  // no cap at x = 10
    tube.indices.resize(tube.indices.size() - 12);  // no caps at x = 0 and 10
    for (const Mesh* m : {&open, &tube})
        EXPECT_NE(message(*m).find("metal: the mesh is not closed: "), std::string::npos) << message(*m);
    // A wavy 10 × 1 sheet, its triangles twice (both windings): closed, V at rounding level.
    Mesh sheet;
    const int nx = 40, ny = 4;
    for (int j = 0; j <= ny; ++j)
        for (int i = 0; i <= nx; ++i) {
            const float x = 10.0f * float(i) / nx, y = float(j) / ny - 0.5f;
            sheet.positions.push_back({x, y, 0.3f * std::sin(1.7f * x) + 0.2f * std::cos(2.3f * y + 0.4f * x)});
        }
    for (int side = 0; side < 2; ++side)
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i) {
                const std::uint32_t a = std::uint32_t(j * (nx + 1) + i), b = a + 1, c = a + nx + 1, d = c + 1;
                if (side == 0) sheet.indices.insert(sheet.indices.end(), {a, b, d, a, d, c});
                else sheet.indices.insert(sheet.indices.end(), {a, d, b, a, c, d});
            }
    EXPECT_NE(message(sheet).find("metal: the mesh encloses no volume"), std::string::npos) << message(sheet);
}

}  // namespace
