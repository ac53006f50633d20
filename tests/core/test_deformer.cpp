// CpuDeformer (docs/design.md §7): thread-count independence, reset, input validation, stage
// data consistency with the stand-alone stages, object_to_world, NaN robustness.
//
// Tolerances, S = mesh bounding-box diagonal: positions recomputed from the stand-alone
// stages 1e-6·S (same formulas; only the thread split may differ), unit normals 1e-5;
// "no motion" 1e-5·S. Thread independence and reset are bit-exact.
#include <cmath>
#include <functional>
#include <limits>

#include "test_util.hpp"

using namespace simffd;
using namespace simffd_test;

namespace {

const float kNaN = std::numeric_limits<float>::quiet_NaN();
const float kInf = std::numeric_limits<float>::infinity();

struct Fields {
    std::vector<float> T, P;
    FieldDomain domain = FieldDomain::per_vertex;
    FieldsView view() const { return {T.data(), P.data(), T.size(), domain}; }
};

// Hot match: +y (world z) and +x (world y) sides hotter, pyrolysis above threshold.
Fields match_fields(const Mesh& m, float scale = 1.0f) {
    Fields f;
    for (auto p : m.positions) {
        f.T.push_back(800.0f + scale * 100.0f * (p.z + 0.5f * p.y) / 0.11f);
        f.P.push_back(0.01f + 0.002f * p.z / 0.11f);
    }
    return f;
}

// Sheet: per-vertex, the top hotter in a blob near one corner.
Fields sheet_fields(const Mesh& m) {
    Fields f;
    glm::vec3 lo(INFINITY);
    for (auto p : m.positions) lo = glm::min(lo, p);
    for (auto p : m.positions) {
        float r = glm::length(glm::vec2(p.x - lo.x - 2.0f, p.y - lo.y - 2.0f));
        bool top = p.z > lo.z + 0.01f;
        f.T.push_back(700.0f + (top ? 200.0f * std::exp(-r * r) : 0.0f));
        f.P.push_back(0.02f);
    }
    return f;
}

DeformerSettings match_settings(int threads = 1) {
    DeformerSettings s;
    s.model = Model::match;
    s.threads = threads;
    return s;
}
DeformerSettings sheet_settings(int threads = 1, int n = 16) {
    DeformerSettings s;
    s.model = Model::sheet;
    s.sheet.cells_x = n;
    s.sheet.cells_y = n;
    s.threads = threads;
    return s;
}

void expect_stages_bit_equal(const StageData& a, const StageData& b, const char* what) {
    EXPECT_TRUE(bit_equal_vec(a.face_values, b.face_values)) << what << ": face_values";
    EXPECT_TRUE(bit_equal_vec(a.drive, b.drive)) << what << ": drive";
    EXPECT_TRUE(bit_equal_vec(a.state, b.state)) << what << ": state";
    EXPECT_TRUE(bit_equal_vec(a.lattice_deformed, b.lattice_deformed)) << what << ": lattice_deformed";
    EXPECT_TRUE(bit_equal_vec(a.lattice_relaxed, b.lattice_relaxed)) << what << ": lattice_relaxed";
    EXPECT_TRUE(bit_equal_vec(a.positions, b.positions)) << what << ": positions";
    EXPECT_TRUE(bit_equal_vec(a.normals, b.normals)) << what << ": normals";
}

bool stage_all_finite(const StageData& s) {
    for (auto v : s.face_values) if (!all_finite(v)) return false;
    for (auto v : s.drive) if (!all_finite(v)) return false;
    for (auto v : s.state) if (!all_finite(v)) return false;
    for (auto v : s.lattice_deformed) if (!all_finite(v)) return false;
    for (auto v : s.lattice_relaxed) if (!all_finite(v)) return false;
    for (auto v : s.positions) if (!all_finite(v)) return false;
    for (auto v : s.normals) if (!all_finite(v)) return false;
    return true;
}

}  // namespace

TEST(Deformer, MatchBitIdenticalAcrossThreadCounts) {
    Mesh m = make_matchstick(20000);  // > 8192 vertices: the apply stage really splits
    compute_vertex_normals(m);
    Fields f = match_fields(m, 3.0f);  // strong: relaxation has work to do
    std::vector<StageData> runs;
    std::vector<StepStats> stats;
    for (int threads : {1, 2}) {
        CpuDeformer d(m.view(), match_settings(threads));
        for (int i = 0; i < 3; ++i) d.step(f.view(), 0.5f);
        runs.push_back(d.stages());
        stats.push_back(d.stats());
    }
    expect_stages_bit_equal(runs[0], runs[1], "threads 1 vs 2");
    EXPECT_EQ(stats[0].max_stretch_before, stats[1].max_stretch_before);
    EXPECT_EQ(stats[0].max_stretch_after, stats[1].max_stretch_after);
    EXPECT_EQ(stats[0].inverted_tets, stats[1].inverted_tets);
    EXPECT_GT(max_dist(runs[0].positions, m.positions), 1e-2f * 5.0f) << "premise: it bent";
}

TEST(Deformer, SheetBitIdenticalAcrossThreadCounts) {
    Mesh m = make_sheet(20000);
    compute_vertex_normals(m);
    Fields f = sheet_fields(m);
    std::vector<StageData> runs;
    for (int threads : {1, 2}) {
        CpuDeformer d(m.view(), sheet_settings(threads, 64));  // 8450 lattice vertices
        for (int i = 0; i < 2; ++i) d.step(f.view(), 0.5f);
        runs.push_back(d.stages());
    }
    expect_stages_bit_equal(runs[0], runs[1], "threads 1 vs 2");
    EXPECT_GT(max_dist(runs[0].lattice_deformed, runs[0].lattice_relaxed) +
                  max_dist(runs[0].positions, m.positions),
              0.0f)
        << "premise: it moved";
}

TEST(Deformer, ResetReturnsToRest) {
    for (int model = 0; model < 2; ++model) {
        Mesh m = model == 0 ? make_matchstick(2000) : make_sheet(2000);
        compute_vertex_normals(m);
        Fields f = model == 0 ? match_fields(m) : sheet_fields(m);
        DeformerSettings s = model == 0 ? match_settings() : sheet_settings();
        CpuDeformer fresh(m.view(), s);
        fresh.step(f.view(), 0.5f);
        CpuDeformer d(m.view(), s);
        for (int i = 0; i < 4; ++i) d.step(f.view(), 0.5f);
        EXPECT_FALSE(bit_equal_vec(d.stages().state, fresh.stages().state)) << "premise: state accumulated";
        d.reset();
        d.step(f.view(), 0.5f);
        expect_stages_bit_equal(d.stages(), fresh.stages(), model == 0 ? "match reset" : "sheet reset");

        // After reset, fields that do not drive leave the object at rest.
        Fields cold = f;
        for (auto& t : cold.T) t = 300.0f;
        d.reset();
        d.step(cold.view(), 0.5f);
        for (auto st : d.stages().state) EXPECT_EQ(st, glm::vec2(0.0f));
        EXPECT_LE(max_dist(d.stages().positions, m.positions), 1e-5f * bbox_diag(m.positions));
        EXPECT_LE(max_dist(d.stages().normals, m.normals), 1e-4f);
    }
}

TEST(Deformer, RejectsBadTimeStep) {
    Mesh m = make_matchstick(500);
    Fields f = match_fields(m);
    CpuDeformer d(m.view(), match_settings());
    for (float dt : {0.0f, -0.1f, -0.0f, kNaN, kInf, -kInf}) error_message([&] { d.step(f.view(), dt); });
    // A rejected step leaves no trace: the next good step equals a fresh deformer's.
    d.step(f.view(), 0.25f);
    CpuDeformer fresh(m.view(), match_settings());
    fresh.step(f.view(), 0.25f);
    expect_stages_bit_equal(d.stages(), fresh.stages(), "after rejected steps");
}

TEST(Deformer, RejectsMismatchedFields) {
    Mesh m = make_matchstick(500);
    Fields f = match_fields(m);
    CpuDeformer d(m.view(), match_settings());
    FieldsView v = f.view();
    v.count = f.T.size() - 1;
    error_message([&] { d.step(v, 0.1f); });
    v = f.view();
    v.count = f.T.size() + 1;
    error_message([&] { d.step(v, 0.1f); });
    v = f.view();
    v.domain = FieldDomain::per_triangle;  // vertex count given for triangles
    error_message([&] { d.step(v, 0.1f); });
    v = f.view();
    v.temperature = nullptr;
    error_message([&] { d.step(v, 0.1f); });
    v = f.view();
    v.pyrolysis_rate = nullptr;
    error_message([&] { d.step(v, 0.1f); });
    // Per-triangle with the right count works.
    Fields t;
    t.domain = FieldDomain::per_triangle;
    t.T.assign(m.indices.size() / 3, 800.0f);
    t.P.assign(m.indices.size() / 3, 0.01f);
    EXPECT_NO_THROW(d.step(t.view(), 0.1f));
}

TEST(Deformer, RejectsBadSettingsAndMesh) {
    Mesh m = make_matchstick(300);
    int which = 0;
    auto bad = [&](std::function<void(DeformerSettings&)> mutate, Model model = Model::match) {
        SCOPED_TRACE("bad setting #" + std::to_string(++which));
        DeformerSettings s = model == Model::match ? match_settings() : sheet_settings();
        mutate(s);
        error_message([&] { validate_settings(s); });
        error_message([&] { CpuDeformer d(m.view(), s); });
    };
    EXPECT_NO_THROW(validate_settings(match_settings()));
    EXPECT_NO_THROW(validate_settings(sheet_settings()));
    bad([](DeformerSettings& s) { s.match.cells = 0; });
    bad([](DeformerSettings& s) { s.match.cells = kMaxCellsPerAxis + 1; });
    bad([](DeformerSettings& s) { s.match.alpha = kNaN; });
    bad([](DeformerSettings& s) { s.match.max_angle = -1.0f; });
    bad([](DeformerSettings& s) { s.relax.omega = 2.5f; });
    bad([](DeformerSettings& s) { s.relax.iterations = 0; });
    bad([](DeformerSettings& s) { s.padding = kNaN; });
    bad([](DeformerSettings& s) { s.sheet.cells_x = 0; }, Model::sheet);
    bad([](DeformerSettings& s) { s.sheet.falloff = 0.0f; }, Model::sheet);
    bad([](DeformerSettings& s) { s.sheet.lift = kInf; }, Model::sheet);
    // Invalid mesh.
    Mesh broken = m;
    broken.indices[10] = 1u << 30;
    error_message([&] { CpuDeformer d(broken.view(), match_settings()); });
}

TEST(Deformer, StageSizesAndBinding) {
    Mesh m = make_matchstick(1000);
    DeformerSettings s = match_settings();
    s.match.cells = 12;
    CpuDeformer d(m.view(), s);
    const Binding& b = d.binding();
    Lattice want = fit_match_lattice(m.view(), 12, s.padding);
    EXPECT_EQ(b.lattice.cells, want.cells);
    EXPECT_TRUE(bit_equal(b.lattice.extent, want.extent));
    EXPECT_TRUE(bit_equal(b.lattice.frame.origin, want.frame.origin));
    EXPECT_TRUE(bit_equal_vec(b.rest_lattice, want.rest_vertices()));
    EXPECT_EQ(b.pinned, match_pinned(b.lattice, Anchor::start));
    Binding mb = make_binding(m.view(), s);
    EXPECT_EQ(mb.faces.triangles, b.faces.triangles);
    EXPECT_EQ(mb.faces.offsets, b.faces.offsets);
    EXPECT_EQ(mb.springs.neighbours, b.springs.neighbours);

    Fields f = match_fields(m);
    d.step(f.view(), 0.5f);
    StageData st;
    d.read_stages(st);
    EXPECT_EQ(st.face_values.size(), proxy_face_count(b.lattice, Model::match));
    EXPECT_EQ(st.drive.size(), b.lattice.cell_count());
    EXPECT_EQ(st.state.size(), b.lattice.cell_count());
    EXPECT_EQ(st.lattice_deformed.size(), b.lattice.vertex_count());
    EXPECT_EQ(st.lattice_relaxed.size(), b.lattice.vertex_count());
    EXPECT_EQ(st.positions.size(), m.positions.size());

    // Sheet: no pins.
    Mesh sh = make_sheet(500);
    CpuDeformer ds(sh.view(), sheet_settings(1, 8));
    for (auto p : ds.binding().pinned) EXPECT_EQ(p, 0);
}

TEST(Deformer, StagesAgreeWithStandAloneFunctions) {
    for (int model = 0; model < 2; ++model) {
        Mesh m = model == 0 ? make_matchstick(3000) : make_sheet(3000);
        compute_vertex_normals(m);
        Fields f = model == 0 ? match_fields(m, 2.0f) : sheet_fields(m);
        DeformerSettings s = model == 0 ? match_settings() : sheet_settings();
        s.match.max_bend_strain = 0.0f;  // the state checked below is the plain accumulation
        CpuDeformer d(m.view(), s);
        d.step(f.view(), 0.5f);
        d.step(f.view(), 0.5f);
        const StageData& st = d.stages();
        const Binding& b = d.binding();
        const Model mdl = model == 0 ? Model::match : Model::sheet;
        SCOPED_TRACE(model == 0 ? "match" : "sheet");

        std::vector<glm::vec4> fv;
        average_faces(b.faces, m.view(), f.view(), fv);
        EXPECT_TRUE(bit_equal_vec(fv, st.face_values));
        std::vector<glm::vec2> drive;
        if (mdl == Model::match) match_drive(b.lattice, fv, s.match, drive);
        else sheet_drive(b.lattice, fv, s.sheet, drive);
        EXPECT_TRUE(bit_equal_vec(drive, st.drive));
        for (std::size_t k = 0; k < drive.size(); ++k) {
            EXPECT_NEAR(st.state[k].x, 2.0f * 0.5f * drive[k].x, 1e-6f + 1e-5f * std::abs(drive[k].x));
            EXPECT_NEAR(st.state[k].y, 2.0f * 0.5f * drive[k].y, 1e-6f + 1e-5f * std::abs(drive[k].y));
        }
        std::vector<glm::vec3> lat;
        if (mdl == Model::match) match_lattice(b.lattice, st.state, s.match.anchor, s.relax.tau, lat);
        else sheet_lattice(b.lattice, st.state, s.sheet, lat, 1);
        EXPECT_TRUE(bit_equal_vec(lat, st.lattice_deformed));
        std::vector<glm::vec3> rel = st.lattice_deformed;
        relax(b.springs, b.pinned, rel, s.relax, 1);
        EXPECT_TRUE(bit_equal_vec(rel, st.lattice_relaxed));

        const std::size_t n = m.positions.size();
        std::vector<glm::vec3> p(n), q(n);
        apply_deformation(b.lattice, st.lattice_relaxed, m.view(), {&p[0].x, 12, &q[0].x, 12},
                          s.object_to_world, 1);
        EXPECT_LE(max_dist(p, st.positions), 1e-6f * bbox_diag(m.positions));
        if (s.normals == NormalMode::smooth) {  // the same function on the same positions
            smooth_normals(b.corners, st.positions, m.view(), s.object_to_world, q, 1);
            EXPECT_TRUE(bit_equal_vec(q, st.normals));
        }
        EXPECT_LE(max_dist(q, st.normals), 1e-5f);
        for (auto nn : st.normals) ASSERT_NEAR(glm::length(nn), 1.0f, 1e-4f);

        StepStats ss = d.stats();
        EXPECT_NEAR(ss.max_stretch_before, max_stretch(b.springs, st.lattice_deformed), 1e-6f);
        EXPECT_NEAR(ss.max_stretch_after, max_stretch(b.springs, st.lattice_relaxed), 1e-6f);
        EXPECT_LE(ss.max_stretch_after, ss.max_stretch_before + 1e-6f);
        EXPECT_EQ(ss.inverted_tets, count_inverted_tets(b.lattice, st.lattice_relaxed));
        EXPECT_GT(max_dist(st.positions, m.positions), 1e-3f * bbox_diag(m.positions)) << "premise";
    }
}

TEST(Deformer, ObjectToWorldAppliedOnTop) {
    Mesh m = make_matchstick(800);
    compute_vertex_normals(m);
    DeformerSettings s = match_settings();
    s.object_to_world = glm::rotate(glm::translate(glm::mat4(1.0f), glm::vec3(10, -3, 2)), 1.1f,
                                    glm::vec3(0, 0, 1));
    CpuDeformer d(m.view(), s);
    Fields cold = match_fields(m);
    for (auto& t : cold.T) t = 300.0f;
    d.step(cold.view(), 0.1f);
    const float S = bbox_diag(m.positions) + 12.0f;
    glm::mat3 R(s.object_to_world);
    for (std::size_t v = 0; v < m.positions.size(); ++v) {
        glm::vec3 want = glm::vec3(s.object_to_world * glm::vec4(m.positions[v], 1.0f));
        ASSERT_LE(glm::length(d.stages().positions[v] - want), 1e-5f * S);
        ASSERT_LE(glm::length(d.stages().normals[v] - R * m.normals[v]), 1e-4f);
    }
    // Rest-space quantities are unaffected by the transform.
    CpuDeformer d0(m.view(), match_settings());
    d0.step(cold.view(), 0.1f);
    EXPECT_TRUE(bit_equal_vec(d.stages().lattice_relaxed, d0.stages().lattice_relaxed));
}

TEST(Deformer, ExplicitFrame) {
    Mesh m = make_matchstick(500);
    DeformerSettings s = match_settings();
    s.explicit_frame = true;
    Rng rng(80);
    s.frame = random_frame(rng);
    s.match.cells = 7;
    CpuDeformer d(m.view(), s);
    const Lattice& l = d.binding().lattice;
    EXPECT_EQ(l.cells, glm::ivec3(1, 1, 7));
    EXPECT_LE(glm::length(l.frame.x - s.frame.x), 1e-6f);
    EXPECT_LE(glm::length(l.frame.y - s.frame.y), 1e-6f);
    EXPECT_LE(glm::length(l.frame.z - s.frame.z), 1e-6f);
    for (auto p : m.positions) {
        glm::vec3 g = l.to_grid(p);
        ASSERT_TRUE(g.x > 0 && g.y > 0 && g.z > 0 && g.x < 1 && g.y < 1 && g.z < 7);
    }
}

TEST(Deformer, CopiesTheMesh) {
    Mesh m = make_matchstick(800);
    compute_vertex_normals(m);
    Mesh original = m;
    Fields f = match_fields(original);
    CpuDeformer d(m.view(), match_settings());
    for (auto& p : m.positions) p = glm::vec3(kNaN);  // the caller reuses its buffer
    m.indices.assign(m.indices.size(), 0);
    d.step(f.view(), 0.5f);
    CpuDeformer ref(original.view(), match_settings());
    ref.step(f.view(), 0.5f);
    expect_stages_bit_equal(d.stages(), ref.stages(), "after the caller's mesh changed");
}

TEST(Deformer, NonFiniteFieldsNeverReachOutputs) {
    for (int model = 0; model < 2; ++model) {
        Mesh m = model == 0 ? make_matchstick(2000) : make_sheet(2000);
        compute_vertex_normals(m);
        Fields f = model == 0 ? match_fields(m) : sheet_fields(m);
        Rng rng(81);
        for (std::size_t i = 0; i < f.T.size(); ++i) {
            if (rng.uni() < 0.15f) f.T[i] = kNaN;
            if (rng.uni() < 0.05f) f.P[i] = rng.uni() < 0.5f ? kInf : -kInf;
        }
        CpuDeformer d(m.view(), model == 0 ? match_settings() : sheet_settings());
        for (int i = 0; i < 3; ++i) d.step(f.view(), 0.5f);
        EXPECT_TRUE(stage_all_finite(d.stages())) << (model == 0 ? "match" : "sheet");
        EXPECT_TRUE(std::isfinite(d.stats().max_stretch_after));
        // All no-data: empty faces everywhere, nothing moves.
        Fields none = f;
        for (auto& t : none.T) t = kNaN;
        CpuDeformer e(m.view(), model == 0 ? match_settings() : sheet_settings());
        e.step(none.view(), 0.5f);
        EXPECT_TRUE(stage_all_finite(e.stages()));
        for (auto fv : e.stages().face_values) EXPECT_EQ(fv, glm::vec4(0.0f));
        EXPECT_LE(max_dist(e.stages().positions, m.positions), 1e-5f * bbox_diag(m.positions));
    }
}

TEST(Deformer, ValidateSettingsRejectsBadExplicitFrame) {
    // deformer.hpp: validate_settings "throws for any parameter out of its documented
    // range"; Frame is documented as orthonormal and right-handed.
    Mesh m = make_matchstick(300);
    for (int c = 0; c < 2; ++c) {
        DeformerSettings s = match_settings();
        s.explicit_frame = true;
        if (c == 0) s.frame.x = glm::vec3(2, 0, 0);
        else s.frame.z = glm::vec3(0, 0, -1);  // left-handed
        SCOPED_TRACE(c == 0 ? "non-unit axis" : "left-handed");
        error_message([&] { validate_settings(s); });
        error_message([&] { CpuDeformer d(m.view(), s); });
    }
}
