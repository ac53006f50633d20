// The library API on both backends (CpuDeformer and vk::VulkanDeformer on a headless context
// with validation and synchronization validation; any message fails the test): every bad
// input is rejected with a message naming the problem (and the first offending index), the
// object stays usable (or destroyable) after the exception, and NaN/Inf fields are "no data".

#include "api_fixture.hpp"

namespace {

using namespace simffd;
using namespace simffd::robustness;


TEST_P(Api, BadMeshesAreRejectedNamingTheFirstBadIndex) {
    const Mesh good = test_mesh(Model::match);
    const std::size_t nv = good.positions.size();
    struct Case {
        std::string name;
        std::function<void(Mesh&, MeshView&)> mutate;
        std::string expect;
    };
    const std::vector<Case> cases = {
        {"no vertices", [](Mesh&, MeshView& v) { v.vertex_count = 0; }, "mesh has no vertices"},
        {"null positions", [](Mesh&, MeshView& v) { v.positions = nullptr; }, "mesh has no vertices"},
        {"no indices", [](Mesh&, MeshView& v) { v.index_count = 0; }, "mesh has no triangles"},
        {"null indices", [](Mesh&, MeshView& v) { v.indices = nullptr; }, "mesh has no triangles"},
        {"index count not a multiple of 3", [](Mesh&, MeshView& v) { v.index_count -= 1; },
         "is not a multiple of 3"},
        {"position stride too small", [](Mesh&, MeshView& v) { v.position_stride = 8; }, "position stride 8"},
        {"position stride not a multiple of 4", [](Mesh&, MeshView& v) { v.position_stride = 14; },
         "position stride 14"},
        {"normal stride too small", [](Mesh&, MeshView& v) { v.normal_stride = 4; }, "normal stride 4"},
        {"normal stride not a multiple of 4", [](Mesh&, MeshView& v) { v.normal_stride = 13; },
         "normal stride 13"},
        {"index out of range (first of two)",
         [nv](Mesh& m, MeshView&) { m.indices[7] = std::uint32_t(nv + 5), m.indices[20] = std::uint32_t(nv + 9); },
         "mesh index 7 (= " + std::to_string(nv + 5) + ") is out of range"},
        {"index UINT32_MAX", [](Mesh& m, MeshView&) { m.indices[m.indices.size() - 1] = UINT32_MAX; },
         "mesh index " + std::to_string(good.indices.size() - 1) + " (= 4294967295)"},
        {"index == vertex count", [nv](Mesh& m, MeshView&) { m.indices[0] = std::uint32_t(nv); },
         "mesh index 0 (= " + std::to_string(nv) + ")"},
        {"NaN position", [](Mesh& m, MeshView&) { m.positions[5].y = kNaN, m.positions[9].x = kNaN; },
         "mesh position 5 "},
        {"+Inf position", [](Mesh& m, MeshView&) { m.positions[9].z = kInf; }, "mesh position 9 "},
        {"-Inf position", [](Mesh& m, MeshView&) { m.positions[11].x = -kInf; }, "mesh position 11 "},
        {"position beyond 1e15", [](Mesh& m, MeshView&) { m.positions[2].x = 2e15f; }, "mesh position 2 "},
        {"NaN normal", [](Mesh& m, MeshView&) { m.normals[3].x = kNaN, m.normals[30].x = kNaN; }, "mesh normal 3 "},
        {"-Inf normal", [](Mesh& m, MeshView&) { m.normals[4].z = -kInf; }, "mesh normal 4 "},
        {"collinear vertices only",
         [](Mesh& m, MeshView&) {
             for (std::size_t i = 0; i < m.positions.size(); ++i)
                 m.positions[i] = glm::vec3(float(i), 2.0f * float(i), -float(i));
         },
         "only zero-area triangles"},
        {"every triangle repeats a vertex",
         [](Mesh& m, MeshView&) {
             for (std::size_t t = 0; t < m.indices.size(); t += 3) m.indices[t + 1] = m.indices[t];
         },
         "only zero-area triangles"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.name);
        Mesh m = good;
        MeshView v = m.view();
        c.mutate(m, v);
        EXPECT_TRUE(contains(message_of([&] { validate_mesh(v); }), c.expect));
        for (Model model : {Model::match, Model::sheet})
            EXPECT_TRUE(contains(construction_error(v, settings_for(model)), c.expect));
    }
    // Interleaved {position, normal} at stride 24: the bad normal is found through the stride.
    std::vector<float> interleaved;
    for (std::size_t i = 0; i < nv; ++i)
        for (glm::vec3 x : {good.positions[i], good.normals[i]}) interleaved.insert(interleaved.end(), {x.x, x.y, x.z});
    interleaved[6 * 17 + 4] = kInf;
    MeshView v;
    v.positions = interleaved.data();
    v.position_stride = 24;
    v.normals = interleaved.data() + 3;
    v.normal_stride = 24;
    v.vertex_count = nv;
    v.indices = good.indices.data();
    v.index_count = good.indices.size();
    EXPECT_TRUE(contains(construction_error(v, settings_for(Model::match)), "mesh normal 17 "));
    // Still works with a good mesh afterwards (and nothing leaked: checked at teardown).
    auto d = make(good.view(), settings_for(Model::match));
    EXPECT_NO_THROW(d->step(hot_top(good, FieldDomain::per_vertex).view(), 0.1f));
}

// ---- settings -----------------------------------------------------------------------------

TEST_P(Api, SettingsOutOfRangeAreRejectedNamingTheParameter) {
    const Mesh match = test_mesh(Model::match), sheet = test_mesh(Model::sheet);
    struct Case {
        std::string name;
        std::function<void(DeformerSettings&)> mutate;
        std::string expect;
    };
    const std::vector<Case> cases = {
        {"match cells 0", [](auto& s) { s.match.cells = 0; }, "match: cells must be within 1..1024"},
        {"match cells -3", [](auto& s) { s.match.cells = -3; }, "match: cells must be within 1..1024"},
        {"match cells > kMaxCellsPerAxis", [](auto& s) { s.match.cells = kMaxCellsPerAxis + 1; },
         "match: cells must be within 1..1024"},
        {"sheet cells_x 0", [](auto& s) { s.sheet.cells_x = 0; }, "sheet: cells_x and cells_y must be within 1..1024"},
        {"sheet cells_y > kMaxCellsPerAxis", [](auto& s) { s.sheet.cells_y = kMaxCellsPerAxis + 1; },
         "sheet: cells_x and cells_y must be within 1..1024"},
        {"negative tau", [](auto& s) { s.relax.tau = -0.01f; }, "relax: tau must be >= 0"},
        {"NaN tau", [](auto& s) { s.relax.tau = kNaN; }, "relax: tau must be >= 0 and finite"},
        {"Inf tau", [](auto& s) { s.relax.tau = kInf; }, "relax: tau must be >= 0 and finite"},
        {"K = 0", [](auto& s) { s.relax.iterations = 0; }, "relax: iterations must be within 1..4096"},
        {"K = -1", [](auto& s) { s.relax.iterations = -1; }, "relax: iterations must be within 1..4096"},
        {"K = 4097", [](auto& s) { s.relax.iterations = 4097; }, "relax: iterations must be within 1..4096"},
        {"omega 0", [](auto& s) { s.relax.omega = 0.0f; }, "relax: omega must be within (0, 2)"},
        {"omega 2", [](auto& s) { s.relax.omega = 2.0f; }, "relax: omega must be within (0, 2)"},
        {"omega -1", [](auto& s) { s.relax.omega = -1.0f; }, "relax: omega must be within (0, 2)"},
        {"omega NaN", [](auto& s) { s.relax.omega = kNaN; }, "relax: omega must be within (0, 2)"},
        {"match alpha beyond kMaxGain", [](auto& s) { s.match.alpha = 1.5f * kMaxGain; }, "match: alpha, beta must be within ±1e6"},
        {"match beta beyond -kMaxGain", [](auto& s) { s.match.beta = -1.5f * kMaxGain; }, "match: alpha, beta must be within ±1e6"},
        {"match alpha NaN", [](auto& s) { s.match.alpha = kNaN; }, "match: parameters must be finite"},
        {"match threshold Inf", [](auto& s) { s.match.temperature_threshold = kInf; }, "match: parameters must be finite"},
        {"match max_angle < 0", [](auto& s) { s.match.max_angle = -0.1f; }, "match: max_angle must be >= 0"},
        {"sheet alpha beyond kMaxGain", [](auto& s) { s.sheet.alpha = 2.0f * kMaxGain; }, "sheet: alpha, beta, lift, pull must be within ±1e6"},
        {"sheet lift beyond kMaxGain", [](auto& s) { s.sheet.lift = 2.0f * kMaxGain; }, "sheet: alpha, beta, lift, pull must be within ±1e6"},
        {"sheet pull beyond -kMaxGain", [](auto& s) { s.sheet.pull = -2.0f * kMaxGain; }, "sheet: alpha, beta, lift, pull must be within ±1e6"},
        {"sheet lift Inf", [](auto& s) { s.sheet.lift = kInf; }, "sheet: parameters must be finite"},
        {"sheet max_fold < 0", [](auto& s) { s.sheet.max_fold = -1.0f; }, "sheet: max_fold must be >= 0"},
        {"sheet falloff 0", [](auto& s) { s.sheet.falloff = 0.0f; }, "sheet: falloff must be within (0, 1000]"},
        {"sheet falloff NaN", [](auto& s) { s.sheet.falloff = kNaN; }, "sheet: "},
        {"sheet unknown window", [](auto& s) { s.sheet.window = FoldWindow(7); }, "sheet: unknown window"},
        {"sheet unknown axis policy", [](auto& s) { s.sheet.axis_policy = FoldAxisPolicy(-1); }, "sheet: unknown fold-axis policy"},
        {"padding < 0", [](auto& s) { s.padding = -0.5f; }, "padding must be within 0..10"},
        {"padding NaN", [](auto& s) { s.padding = kNaN; }, "padding must be within 0..10"},
        {"padding > 10", [](auto& s) { s.padding = 11.0f; }, "padding must be within 0..10"},
        {"object_to_world NaN", [](auto& s) { s.object_to_world[3][1] = kNaN; }, "object_to_world must be finite"},
        {"object_to_world singular", [](auto& s) { s.object_to_world[2] = glm::vec4(0.0f); }, "object_to_world must be invertible"},
        {"threads < 0", [](auto& s) { s.threads = -2; }, "threads must be >= 0"},
        {"unknown model", [](auto& s) { s.model = Model(9); }, "unknown model"},
        {"explicit frame not unit", [](auto& s) { s.explicit_frame = true, s.frame.x = {2, 0, 0}; }, "lattice frame axes must be unit length"},
        {"explicit frame left-handed", [](auto& s) { s.explicit_frame = true, s.frame.z = {0, 0, -1}; }, "lattice frame must be right-handed"},
        {"explicit frame origin NaN", [](auto& s) { s.explicit_frame = true, s.frame.origin.y = kNaN; }, "lattice frame origin must be finite"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.name);
        for (Model model : {Model::match, Model::sheet}) {
            DeformerSettings s = settings_for(model);
            c.mutate(s);
            if (c.name != "unknown model") s.model = model;
            EXPECT_TRUE(contains(message_of([&] { validate_settings(s); }), c.expect));
            EXPECT_TRUE(contains(construction_error((model == Model::match ? match : sheet).view(), s), c.expect));
        }
    }
}

// Enum values outside their declared range (a cast from a file or a wire format) are
// rejected by name on both backends, never silently mapped to a default.
TEST_P(Api, UnknownEnumValuesAreRejected) {
    const Mesh m = test_mesh(Model::match);
    DeformerSettings s = settings_for(Model::match);
    s.match.anchor = Anchor(7);
    EXPECT_TRUE(contains(construction_error(m.view(), s), "match: unknown anchor"));
    auto d = make(m.view(), settings_for(Model::match));
    Fields f = hot_top(m, FieldDomain::per_triangle);
    f.domain = FieldDomain(5);
    EXPECT_TRUE(contains(message_of([&] { d->step(f.view(), 0.1f); }), "unknown field domain"));
}

// The documented maximum resolution is accepted and gives finite results; one more is not.
TEST_P(Api, LatticeResolutionLimits) {
    const Mesh match = test_mesh(Model::match), sheet = test_mesh(Model::sheet);
    DeformerSettings s = settings_for(Model::match);
    s.match.cells = kMaxCellsPerAxis;
    auto d = make(match.view(), s);
    EXPECT_EQ(d->binding().lattice.cells.z, kMaxCellsPerAxis);
    d->step(hot_top(match, FieldDomain::per_vertex).view(), 0.5f);
    EXPECT_TRUE(finite_and_bounded(stages(*d)));

    s = settings_for(Model::sheet);
    s.sheet.cells_x = kMaxCellsPerAxis;
    s.sheet.cells_y = 1;
    d = make(sheet.view(), s);
    d->step(hot_top(sheet, FieldDomain::per_triangle).view(), 0.5f);
    EXPECT_TRUE(finite_and_bounded(stages(*d)));
    d.reset();

    // kMaxCells: a sheet cannot exceed it (1024 × 1024 × 1 is exactly 2^20), a lattice can.
    Lattice l;
    l.cells = {kMaxCellsPerAxis, kMaxCellsPerAxis, 1};
    EXPECT_NO_THROW(validate_lattice(l));
    l.cells = {kMaxCellsPerAxis, kMaxCellsPerAxis, 2};
    EXPECT_TRUE(contains(message_of([&] { validate_lattice(l); }), "lattice has 2097152 cells; at most 1048576"));
    l.cells = {kMaxCellsPerAxis, kMaxCellsPerAxis, kMaxCellsPerAxis};  // 2^30: no overflow either
    EXPECT_TRUE(contains(message_of([&] { validate_lattice(l); }), "at most 1048576"));
    l.cells = {1, 0, 1};
    EXPECT_TRUE(contains(message_of([&] { validate_lattice(l); }), "lattice resolution along axis 1 is 0"));
    l.cells = {1, 1, kMaxCellsPerAxis + 1};
    EXPECT_TRUE(contains(message_of([&] { validate_lattice(l); }), "lattice resolution along axis 2 is 1025"));
    l.cells = {1, 1, 1};
    l.extent = {1.0f, kNaN, 1.0f};
    EXPECT_TRUE(contains(message_of([&] { validate_lattice(l); }), "lattice extent along axis 1"));
}

// ---- fields and dt ------------------------------------------------------------------------

TEST_P(Api, BadFieldsAndTimeStepsAreRejectedAndTheStateIsUntouched) {
    for (Model model : {Model::match, Model::sheet}) {
        SCOPED_TRACE(model == Model::match ? "match" : "sheet");
        const Mesh m = test_mesh(model);
        const DeformerSettings s = settings_for(model);
        const Fields f = hot_top(m, FieldDomain::per_vertex);
        const std::string nv = std::to_string(m.positions.size()), nt = std::to_string(m.indices.size() / 3);
        auto d = make(m.view(), s);
        d->step(f.view(), 0.25f);  // some state to keep

        FieldsView v = f.view();
        v.count = f.t.size() - 1;
        EXPECT_TRUE(contains(message_of([&] { d->step(v, 0.25f); }),
                             std::to_string(v.count) + " values given, the mesh has " + nv + " vertices"));
        v.count = f.t.size() + 1;
        EXPECT_TRUE(contains(message_of([&] { d->step(v, 0.25f); }), "the mesh has " + nv + " vertices"));
        v = f.view();
        v.domain = FieldDomain::per_triangle;  // vertex count given for triangles
        EXPECT_TRUE(contains(message_of([&] { d->step(v, 0.25f); }), "the mesh has " + nt + " triangles"));
        v = f.view();
        v.temperature = nullptr;
        EXPECT_TRUE(contains(message_of([&] { d->step(v, 0.25f); }), "temperature and pyrolysis_rate must both be given"));
        v = f.view();
        v.pyrolysis_rate = nullptr;
        EXPECT_TRUE(contains(message_of([&] { d->step(v, 0.25f); }), "must both be given"));
        v = f.view();
        v.count = 0;
        EXPECT_TRUE(contains(message_of([&] { d->step(v, 0.25f); }), "0 values given"));
        for (float dt : {0.0f, -0.0f, -1.0f, kNaN, kInf, -kInf}) {
            SCOPED_TRACE(dt);
            EXPECT_TRUE(contains(message_of([&] { d->step(f.view(), dt); }), "dt must be > 0 and finite"));
        }
        // The failed calls changed nothing: the next step equals the second step of a fresh
        // deformer, bit for bit.
        d->step(f.view(), 0.25f);
        auto fresh = make(m.view(), s);
        fresh->step(f.view(), 0.25f);
        fresh->step(f.view(), 0.25f);
        EXPECT_TRUE(stages_equal(stages(*d), stages(*fresh)));
        // A tiny positive dt (a denormal) is valid.
        EXPECT_NO_THROW(d->step(f.view(), std::numeric_limits<float>::denorm_min()));
        EXPECT_TRUE(finite_and_bounded(stages(*d)));
    }
}

// NaN/Inf field values are "no data": the output equals the output with those triangles'
// fields absent (the same mesh without those triangles), and stays finite. To rounding, not
// bit for bit: the averaging is a fixed-order parallel reduction (issue 12: blocks, lanes,
// a tree, and the per-vertex form for blocks without no-data values), so removing
// triangles moves the others to other lanes; face values agree to 1e-5 relative, the rest
// of the step to 1e-4 of the object size.
TEST_P(Api, NonFiniteFieldsEqualAbsentTriangles) {
    for (Model model : {Model::match, Model::sheet})
        for (FieldDomain domain : {FieldDomain::per_triangle, FieldDomain::per_vertex}) {
            SCOPED_TRACE(std::string(model == Model::match ? "match " : "sheet ") +
                         (domain == FieldDomain::per_vertex ? "per vertex" : "per triangle"));
            const Mesh m = test_mesh(model, 1200);
            const std::size_t nt = m.indices.size() / 3;
            Fields bad = hot_top(m, domain);
            Fields clean = bad;
            const float poison[] = {kNaN, kInf, -kInf, -kNaN};
            std::vector<bool> gone(nt, false);
            int k = 0;
            for (std::size_t i = 3; i < bad.t.size(); i += 7, ++k) {  // every 7th element
                (k % 2 ? bad.p[i] : bad.t[i]) = poison[k % 4];
                clean.t[i] = 12345.0f;  // unused in the reference: its triangles are gone
                clean.p[i] = 12345.0f;
                if (domain == FieldDomain::per_triangle) gone[i] = true;
            }
            if (domain == FieldDomain::per_vertex)
                for (std::size_t t = 0; t < nt; ++t)
                    for (int c = 0; c < 3; ++c)
                        if (m.indices[3 * t + c] % 7 == 3) gone[t] = true;
            // The reference: the same vertices (same lattice), without those triangles.
            Mesh reduced = m;
            reduced.indices.clear();
            Fields ref = clean;
            if (domain == FieldDomain::per_triangle) ref.t.clear(), ref.p.clear();
            for (std::size_t t = 0; t < nt; ++t)
                if (!gone[t]) {
                    reduced.indices.insert(reduced.indices.end(), &m.indices[3 * t], &m.indices[3 * t] + 3);
                    if (domain == FieldDomain::per_triangle) ref.t.push_back(clean.t[t]), ref.p.push_back(clean.p[t]);
                }
            ASSERT_GT(std::count(gone.begin(), gone.end(), true), 10);
            ASSERT_LT(reduced.indices.size(), m.indices.size());

            DeformerSettings s = settings_for(model);
            s.normals = NormalMode::tet;  // smooth normals depend on the triangles removed here
            auto a = make(m.view(), s);
            auto b = make(reduced.view(), s);
            for (int step = 0; step < 3; ++step) {
                a->step(bad.view(), 0.3f);
                b->step(ref.view(), 0.3f);
            }
            const StageData sa = stages(*a), sb = stages(*b);
            EXPECT_TRUE(finite_and_bounded(sa));
            ASSERT_EQ(sa.face_values.size(), sb.face_values.size());
            for (std::size_t f = 0; f < sa.face_values.size(); ++f)
                for (int c = 0; c < 3; ++c)
                    EXPECT_NEAR(sa.face_values[f][c], sb.face_values[f][c],
                                1e-5f * std::abs(sb.face_values[f][c]) + 1e-30f)
                        << "face " << f << " component " << c;
            float size = 0.0f, worst = 0.0f;
            for (std::size_t v = 0; v < m.positions.size(); ++v) {
                size = std::max(size, glm::length(m.positions[v] - m.positions[0]));
                worst = std::max(worst, glm::length(sa.positions[v] - sb.positions[v]));
            }
            EXPECT_LE(worst, 1e-4f * size);
            float moved = 0.0f;
            for (std::size_t v = 0; v < m.positions.size(); ++v)
                moved = std::max(moved, glm::length(sa.positions[v] - m.positions[v]));
            EXPECT_GT(moved, 1e-3f) << "premise: the fields deform the mesh";
        }
}

// Every field value NaN/Inf: every face is empty, nothing moves.
TEST_P(Api, FieldsWithNoDataAtAllLeaveTheRestShape) {
    const Mesh m = test_mesh(Model::match);
    Fields f = hot_top(m, FieldDomain::per_vertex);
    for (std::size_t i = 0; i < f.t.size(); ++i) (i % 2 ? f.t[i] : f.p[i]) = i % 3 ? kNaN : kInf;
    auto d = make(m.view(), settings_for(Model::match));
    d->step(f.view(), 0.5f);
    const StageData s = stages(*d);
    EXPECT_TRUE(finite_and_bounded(s));
    for (const glm::vec4& fv : s.face_values) EXPECT_EQ(fv.z, 0.0f);
    for (std::size_t v = 0; v < m.positions.size(); ++v)
        ASSERT_NEAR(glm::length(s.positions[v] - m.positions[v]), 0.0f, 1e-5f) << "vertex " << v;
}

// Finite but enormous fields and dt: the state stays finite and within ±1e4.
TEST_P(Api, HugeFieldsAndTimeStepsStayFiniteAndBounded) {
    for (Model model : {Model::match, Model::sheet}) {
        SCOPED_TRACE(model == Model::match ? "match" : "sheet");
        const Mesh m = test_mesh(model);
        Fields f = hot_top(m, FieldDomain::per_vertex);
        for (std::size_t i = 0; i < f.t.size(); ++i) {
            f.t[i] = m.positions[i].z > 0.0f ? 3e38f : -3e38f;
            f.p[i] = i % 2 ? 3e38f : 1e-30f;
        }
        DeformerSettings s = settings_for(model);
        s.match.alpha = s.sheet.alpha = kMaxGain;
        s.match.beta = s.sheet.beta = -kMaxGain;
        s.sheet.lift = kMaxGain;
        s.sheet.pull = -kMaxGain;
        auto d = make(m.view(), s);
        for (float dt : {1e30f, 3e38f, 1e-30f}) {
            d->step(f.view(), dt);
            EXPECT_TRUE(finite_and_bounded(stages(*d), false)) << "dt " << dt;
        }
    }
}

constexpr float kFloatMax = std::numeric_limits<float>::max();

// Far and overflowing points: finite, outside, on both backends. The world is the object
// scaled by 1/10, so world_to_object multiplies by 10 and a finite point at 1e38 overflows
// in object space: that used to give NaN (and the affine extrapolation of a point at 1e30
// overflowed as well).
TEST_P(Api, InverseMapGivesFarPointsFiniteRestPointsOutside) {
    const Mesh m = test_mesh(Model::match);
    DeformerSettings s = settings_for(Model::match);
    s.object_to_world = glm::scale(glm::mat4(1.0f), glm::vec3(0.1f));
    auto d = make(m.view(), s);
    d->step(hot_top(m, FieldDomain::per_vertex).view(), 0.5f);
    const std::vector<glm::vec3> world = {
        {1e38f, 0.0f, 0.0f},   {-1e38f, 1e38f, 0.5f},    {kFloatMax, kFloatMax, kFloatMax},
        {-kFloatMax, 0.0f, 0.0f}, {0.0f, 0.0f, 1e30f},   {3e6f, -2e6f, 1e5f},
        {1e20f, 1e20f, -1e20f}, {0.25f, 0.0f, 1e9f}};
    std::vector<glm::vec3> rest(world.size(), glm::vec3(kNaN));
    std::vector<std::uint8_t> inside(world.size(), 7);
    if (GetParam() == Backend::cpu) {
        const StageData st = stages(*d);
        InverseMap map(d->binding().lattice, st.lattice_relaxed, s.object_to_world);
        map.map_batch(world, rest, inside);
    } else {
        static_cast<vk::VulkanDeformer&>(*d).map_world_to_rest(world, rest, inside);
    }
    // The CPU map of the same relaxed lattice (the tables the GPU searched): the same
    // pull-back, to float rounding (the kernel's division need not be correctly rounded).
    const StageData st = stages(*d);
    std::vector<glm::vec3> rest_cpu(world.size());
    InverseMap(d->binding().lattice, st.lattice_relaxed, s.object_to_world).map_batch(world, rest_cpu, {});
    for (std::size_t i = 0; i < world.size(); ++i) {
        SCOPED_TRACE(i);
        EXPECT_LE(glm::length(rest[i] - rest_cpu[i]), 1e-4f * (glm::length(rest_cpu[i]) + 1.0f))
            << "gpu (" << rest[i].x << ", " << rest[i].y << ", " << rest[i].z << ") cpu (" << rest_cpu[i].x
            << ", " << rest_cpu[i].y << ", " << rest_cpu[i].z << ")";
        EXPECT_TRUE(std::isfinite(rest[i].x) && std::isfinite(rest[i].y) && std::isfinite(rest[i].z))
            << rest[i].x << " " << rest[i].y << " " << rest[i].z;
        EXPECT_EQ(inside[i], 0u);
    }
    // Still NaN for a non-finite point.
    std::vector<glm::vec3> nan_world = {{kNaN, 0.0f, 0.0f}, {0.0f, kInf, 0.0f}};
    std::vector<glm::vec3> nan_rest(2);
    std::vector<std::uint8_t> nan_inside(2, 7);
    if (GetParam() == Backend::cpu) {
        const StageData st = stages(*d);
        InverseMap(d->binding().lattice, st.lattice_relaxed, s.object_to_world).map_batch(nan_world, nan_rest, nan_inside);
    } else {
        static_cast<vk::VulkanDeformer&>(*d).map_world_to_rest(nan_world, nan_rest, nan_inside);
    }
    EXPECT_TRUE(std::isnan(nan_rest[0].x) && std::isnan(nan_rest[1].y));
    EXPECT_EQ(nan_inside[0], 0u);
    EXPECT_EQ(nan_inside[1], 0u);
}

INSTANTIATE_TEST_SUITE_P(Backends, Api, ::testing::Values(Backend::cpu, Backend::vulkan), backend_name);

}  // namespace
