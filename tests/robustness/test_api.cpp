// The library API on both backends (CpuDeformer and vk::VulkanDeformer on a headless context
// with validation and synchronization validation; any message fails the test): every bad
// input is rejected with a message naming the problem (and the first offending index), the
// object stays usable (or destroyable) after the exception, and NaN/Inf fields are "no data".
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <numeric>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

#include <simffd/simffd.hpp>
#include <simffd/vulkan.hpp>

#include "gpu_test_support.hpp"
#include "robustness_util.hpp"

namespace {

using namespace simffd;
using simffd::robustness::contains;
using simffd::robustness::message_of;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

enum class Backend { cpu, vulkan };

using gpu_test::ValidationLog;  // the GPU suite's: one way of counting messages

Mesh test_mesh(Model model, std::size_t vertices = 400) {
    Mesh m = model == Model::match ? make_matchstick(vertices) : make_sheet(vertices);
    compute_vertex_normals(m);
    return m;
}

DeformerSettings settings_for(Model model) {
    DeformerSettings s;
    s.model = model;
    s.threads = 2;
    s.match.cells = 12;
    s.match.temperature_threshold = 0.0f;
    s.match.pyrolysis_threshold = 0.0f;
    s.match.alpha = 4e-3f;
    s.sheet.cells_x = 8;
    s.sheet.cells_y = 6;
    s.sheet.temperature_threshold = 0.0f;
    s.sheet.pyrolysis_threshold = 0.0f;
    s.sheet.alpha = 4e-3f;
    s.relax.iterations = 8;
    return s;
}

// Per-vertex (or per-triangle) fields hotter on +z (match: bends up; sheet: top hotter).
struct Fields {
    std::vector<float> t, p;
    FieldDomain domain = FieldDomain::per_vertex;
    FieldsView view() const { return {t.data(), p.data(), t.size(), domain}; }
};

std::vector<glm::vec3> points(const Mesh& m, FieldDomain domain) {
    if (domain == FieldDomain::per_vertex) return m.positions;
    std::vector<glm::vec3> c(m.indices.size() / 3);
    for (std::size_t t = 0; t < c.size(); ++t)
        c[t] = (m.positions[m.indices[3 * t]] + m.positions[m.indices[3 * t + 1]] +
                m.positions[m.indices[3 * t + 2]]) / 3.0f;
    return c;
}

Fields hot_top(const Mesh& m, FieldDomain domain) {
    Fields f;
    f.domain = domain;
    for (glm::vec3 q : points(m, domain)) {
        f.t.push_back(600.0f + 300.0f * q.z + 5.0f * q.x);
        f.p.push_back(0.01f + 0.02f * std::max(q.z, 0.0f) + 0.001f * q.y);
    }
    return f;
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

::testing::AssertionResult stages_equal(const StageData& a, const StageData& b) {
    const char* differ = !same_bits(a.face_values, b.face_values) ? "face_values"
                         : !same_bits(a.drive, b.drive)            ? "drive"
                         : !same_bits(a.state, b.state)            ? "state"
                         : !same_bits(a.lattice_deformed, b.lattice_deformed) ? "lattice_deformed"
                         : !same_bits(a.lattice_relaxed, b.lattice_relaxed)   ? "lattice_relaxed"
                         : !same_bits(a.positions, b.positions)    ? "positions"
                         : !same_bits(a.normals, b.normals)        ? "normals"
                                                                   : nullptr;
    if (!differ) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << "stage " << differ << " differs";
}

template <int N>
bool all_finite(const std::vector<glm::vec<N, float>>& v) {
    for (auto& x : v)
        for (int c = 0; c < N; ++c)
            if (!std::isfinite(x[c])) return false;
    return true;
}

// The state, lattices and outputs are finite and the state within ±1e4 (README, "Error
// policy"); with `intermediates`, the face values and drive too (not promised for finite
// inputs so large that their differences overflow).
::testing::AssertionResult finite_and_bounded(const StageData& s, bool intermediates = true) {
    if (intermediates && !all_finite(s.face_values)) return ::testing::AssertionFailure() << "face_values not finite";
    if (intermediates && !all_finite(s.drive)) return ::testing::AssertionFailure() << "drive not finite";
    if (!all_finite(s.state)) return ::testing::AssertionFailure() << "state not finite";
    for (std::size_t i = 0; i < s.state.size(); ++i)
        if (std::abs(s.state[i].x) > 1e4f || std::abs(s.state[i].y) > 1e4f)
            return ::testing::AssertionFailure() << "state of cell " << i << " beyond ±1e4";
    if (!all_finite(s.lattice_deformed) || !all_finite(s.lattice_relaxed))
        return ::testing::AssertionFailure() << "lattice not finite";
    if (!all_finite(s.positions)) return ::testing::AssertionFailure() << "positions not finite";
    if (!all_finite(s.normals)) return ::testing::AssertionFailure() << "normals not finite";
    return ::testing::AssertionSuccess();
}

class Api : public ::testing::TestWithParam<Backend> {
protected:
    void SetUp() override {
        if (GetParam() != Backend::vulkan) return;
        vk::ContextOptions options;
        options.validation = true;
        options.synchronization_validation = true;
        auto log = log_;
        options.on_validation_message = [log](const std::string& m) { log->add(m); };
        try {
            ctx_ = vk::Context::create_headless(options);
        } catch (const vk::NoDeviceError& e) {
            SIMFFD_NO_DEVICE(e);
        }
    }
    void TearDown() override {
        ctx_.reset();  // every deformer is gone: leaks would be reported now
        EXPECT_EQ(log_->count(), 0u) << "validation messages were reported (printed above)";
    }

    std::unique_ptr<Deformer> make(const MeshView& mesh, const DeformerSettings& s) {
        if (GetParam() == Backend::cpu) return std::make_unique<CpuDeformer>(mesh, s);
        return std::make_unique<vk::VulkanDeformer>(ctx_, mesh, s);
    }
    std::string construction_error(const MeshView& mesh, const DeformerSettings& s) {
        return message_of([&] { make(mesh, s); });
    }
    StageData stages(Deformer& d) {
        StageData s;
        d.read_stages(s);
        return s;
    }

    std::shared_ptr<ValidationLog> log_ = std::make_shared<ValidationLog>();
    std::shared_ptr<vk::Context> ctx_;
};

// ---- meshes -------------------------------------------------------------------------------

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

// ---- the Vulkan deformer's own inputs ----------------------------------------------------

struct Buffer {
    VkDevice device;
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    unsigned char* mapped = nullptr;
    Buffer(const vk::Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage) : device(ctx.device()) {
        VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
        info.size = size;
        info.usage = usage;
        if (vkCreateBuffer(device, &info, nullptr, &buffer) != VK_SUCCESS) throw Error("vkCreateBuffer");
        VkMemoryRequirements req;
        vkGetBufferMemoryRequirements(device, buffer, &req);
        VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        alloc.allocationSize = req.size;
        alloc.memoryTypeIndex = ctx.find_memory_type(
            req.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
        if (vkAllocateMemory(device, &alloc, nullptr, &memory) != VK_SUCCESS ||
            vkBindBufferMemory(device, buffer, memory, 0) != VK_SUCCESS ||
            vkMapMemory(device, memory, 0, VK_WHOLE_SIZE, 0, reinterpret_cast<void**>(&mapped)) != VK_SUCCESS)
            throw Error("buffer memory");
    }
    ~Buffer() {
        vkDestroyBuffer(device, buffer, nullptr);
        vkFreeMemory(device, memory, nullptr);
    }
};

using VulkanOnly = Api;

TEST_P(VulkanOnly, SetOutputRejectsSmallBuffersAndBadOffsetsAndKeepsTheOldTarget) {
    const Mesh m = test_mesh(Model::match);
    const std::size_t nv = m.positions.size();
    vk::VulkanDeformer d(ctx_, m.view(), settings_for(Model::match));
    const VkDeviceSize bytes = nv * 24 + 64;
    Buffer good(*ctx_, bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
    std::memset(good.mapped, 0xAB, bytes);
    // An offset that is a multiple of 4 but not of minStorageBufferOffsetAlignment.
    vk::VertexBufferTarget t;
    t.buffer = good.buffer;
    t.offset = 4;
    t.size = bytes - 4;
    ASSERT_NO_THROW(d.set_output(t));

    Buffer small(*ctx_, 256, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    vk::VertexBufferTarget bad = t;
    bad.buffer = small.buffer;
    bad.offset = 0;
    bad.size = 256;
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }),
                         "the buffer is too small: " + std::to_string(nv) + " vertices at stride 24 need " +
                             std::to_string((nv - 1) * 24 + 24) + " bytes"));
    bad = t;
    bad.size = (nv - 1) * 24 + 23;  // one byte short
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }), "too small"));
    bad = t;
    bad.offset = 2;
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }), "must be multiples of 4"));
    bad = t;
    bad.position_offset = 6;
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }), "must be multiples of 4"));
    bad = t;
    bad.stride = 8;
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }), "stride 8 must be >= 12"));
    bad = t;
    bad.stride = 26;
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }), "stride 26"));
    bad = t;
    bad.buffer = VK_NULL_HANDLE;
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }), "VK_NULL_HANDLE"));
    bad = t;
    bad.stride = 24;
    bad.normal_offset = 20;
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }), "normal_offset 20 + 12 bytes exceeds the stride 24"));

    // The accepted target is still the one written, exactly where it says.
    const Fields f = hot_top(m, FieldDomain::per_vertex);
    d.step(f.view(), 0.5f);
    StageData s;
    d.read_stages(s);
    EXPECT_EQ(good.mapped[0], 0xAB);
    EXPECT_EQ(good.mapped[3], 0xAB);
    for (std::size_t v = 0; v < nv; ++v) {
        float p[6];
        std::memcpy(p, good.mapped + 4 + v * 24, sizeof p);
        ASSERT_EQ(glm::vec3(p[0], p[1], p[2]), s.positions[v]) << "vertex " << v;
        ASSERT_EQ(glm::vec3(p[3], p[4], p[5]), s.normals[v]) << "vertex " << v;
    }
    EXPECT_EQ(good.mapped[4 + nv * 24], 0xAB);
}

TEST_P(VulkanOnly, DeviceFieldsRejectNullAndSmallBuffers) {
    const Mesh m = test_mesh(Model::match);
    const std::size_t nv = m.positions.size();
    vk::VulkanDeformer d(ctx_, m.view(), settings_for(Model::match));
    Buffer fields(*ctx_, 2 * nv * 4, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    vk::DeviceFields df;
    df.temperature = fields.buffer;
    EXPECT_TRUE(contains(message_of([&] { d.set_device_fields(df); }), "must both be given"));
    df.pyrolysis_rate = fields.buffer;
    df.pyrolysis_rate_offset = nv * 4;
    df.temperature_size = nv * 4 - 4;
    EXPECT_TRUE(contains(message_of([&] { d.set_device_fields(df); }),
                         "temperature holds " + std::to_string(nv * 4 - 4) + " bytes; " + std::to_string(nv * 4) +
                             " are needed"));
    df.temperature_size = VK_WHOLE_SIZE;
    df.pyrolysis_rate_offset = 6;
    EXPECT_TRUE(contains(message_of([&] { d.set_device_fields(df); }), "offsets must be multiples of 4"));
    // Host fields still work after the failed calls; record() without fields says so.
    vk::VulkanDeformer fresh(ctx_, m.view(), settings_for(Model::match));
    EXPECT_TRUE(contains(message_of([&] { ctx_->submit_and_wait([&](VkCommandBuffer c) { fresh.record(c, 0.1f); }); }),
                         "no fields"));
    EXPECT_TRUE(contains(message_of([&] { ctx_->submit_and_wait([&](VkCommandBuffer c) { fresh.record(c, kNaN); }); }),
                         "dt must be > 0 and finite"));
    EXPECT_NO_THROW(d.step(hot_top(m, FieldDomain::per_vertex).view(), 0.1f));
    EXPECT_NO_THROW(fresh.step(hot_top(m, FieldDomain::per_vertex).view(), 0.1f));
}

// ---- Inverse map (issue 16) ----------------------------------------------------------------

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

// A lattice at 1e14 (coordinates as large as validate_mesh allows, give or take) or at
// 1e-12 maps like one at 1: every cell centre inside, back to itself to 1e-5 of the size.
// At 1e14 the float determinant of every tet overflowed, so every tet was "flat": nothing
// was inside and rest points came back off by the whole length; at 1e-12 it underflowed.
TEST(InverseMapScale, LatticesAtAnyScaleMapLikeAtUnitScale) {
    for (float scale : {1.0f, 1e14f, 1e-12f, 3e-5f, 2e9f}) {
        SCOPED_TRACE(scale);
        Mesh mesh = make_matchstick(400);
        for (auto& p : mesh.positions) p = p * scale + glm::vec3(0.5f, -2.0f, 1.0f) * scale;
        const Lattice l = fit_match_lattice(mesh.view(), 12);
        // A sheared copy of the rest lattice, so the tets are not axis-aligned.
        std::vector<glm::vec3> deformed = l.rest_vertices();
        for (auto& v : deformed) v.x += 0.05f * v.z;
        for (glm::mat4 to_world : {glm::mat4(1.0f), glm::rotate(glm::mat4(1.0f), 0.3f, glm::vec3(0, 0, 1))}) {
            InverseMap map(l, deformed, to_world);
            int outside = 0;
            float worst = 0.0f;
            const float size = std::max({l.extent.x, l.extent.y, l.extent.z});
            for (int k = 0; k < l.cells.z; ++k)
                for (int j = 0; j < l.cells.y; ++j)
                    for (int i = 0; i < l.cells.x; ++i) {
                        const glm::vec3 rest = l.cell_center(i, j, k);
                        glm::vec3 object = rest;
                        object.x += 0.05f * rest.z;
                        const glm::vec3 world = glm::vec3(to_world * glm::vec4(object, 1.0f));
                        glm::vec3 back;
                        if (!map.map(world, back)) ++outside;
                        worst = std::max(worst, glm::length(back - rest) / size);
                    }
            EXPECT_EQ(outside, 0) << "cell centres reported outside";
            EXPECT_LT(worst, 1e-5f) << "rest points come back off, relative to the size";
        }
    }
}

// A singular or non-finite object_to_world is refused: it used to give NaN for every point.
TEST(InverseMapScale, SingularAndNonFiniteTransformsAreRefused) {
    const Mesh mesh = make_matchstick(400);
    const Lattice l = fit_match_lattice(mesh.view(), 8);
    const std::vector<glm::vec3> rest = l.rest_vertices();
    auto error = [&](const glm::mat4& m) { return message_of([&] { InverseMap map(l, rest, m); }); };
    EXPECT_TRUE(contains(error(glm::scale(glm::mat4(1.0f), glm::vec3(1.0f, 1.0f, 0.0f))), "object_to_world is singular"));
    EXPECT_TRUE(contains(error(glm::mat4(0.0f)), "object_to_world is singular"));
    glm::mat4 rank2(1.0f);
    rank2[2] = glm::vec4(1.0f, 1.0f, 0.0f, 0.0f);  // e_z' = e_x' + e_y'
    rank2[0] = glm::vec4(1.0f, 0.0f, 0.0f, 0.0f);
    rank2[1] = glm::vec4(0.0f, 1.0f, 0.0f, 0.0f);
    EXPECT_TRUE(contains(error(rank2), "object_to_world is singular"));
    // Columns nearly dependent relative to their lengths (the float determinant, 1e-12, is
    // still > 0). An extreme but regular scale (1, 1, 1e-20) is not singular: it inverts exactly.
    glm::mat4 nearly(1.0f);
    nearly[2] = glm::vec4(1.0f, 1.0f, 1e-12f, 0.0f);
    EXPECT_TRUE(contains(error(nearly), "singular"));
    EXPECT_EQ(error(glm::scale(glm::mat4(1.0f), glm::vec3(1.0f, 1.0f, 1e-20f))), "(no error)");
    glm::mat4 projective(1.0f);
    projective[3][3] = 0.0f;  // the 4×4 is singular, its 3×3 part is not
    EXPECT_TRUE(contains(error(projective), "singular"));
    glm::mat4 nan(1.0f);
    nan[3][1] = kNaN;
    EXPECT_TRUE(contains(error(nan), "object_to_world must be finite (element [3][1] is nan)"));
    glm::mat4 inf(1.0f);
    inf[0][0] = kInf;
    EXPECT_TRUE(contains(error(inf), "object_to_world must be finite"));
    // Large or small but regular transforms are fine.
    for (float k : {1e-20f, 1e20f}) {
        const glm::mat4 m = glm::scale(glm::mat4(1.0f), glm::vec3(k));
        InverseMap map(l, rest, m);
        glm::vec3 back;
        const glm::vec3 centre = l.cell_center(0, 0, 3);
        EXPECT_TRUE(map.map(glm::vec3(m * glm::vec4(centre, 1.0f)), back)) << k;
        EXPECT_LT(glm::length(back - centre), 1e-5f * l.extent.z) << k;
    }
}

std::string backend_name(const ::testing::TestParamInfo<Backend>& info) {
    return info.param == Backend::cpu ? "Cpu" : "Vulkan";
}

INSTANTIATE_TEST_SUITE_P(Backends, Api, ::testing::Values(Backend::cpu, Backend::vulkan), backend_name);
INSTANTIATE_TEST_SUITE_P(Backends, VulkanOnly, ::testing::Values(Backend::vulkan), backend_name);

// ---- Procedural meshes (issue 16) ----------------------------------------------------------

// A huge vertex count used to loop forever (the size search overflowed an int): now an
// Error naming the function and the limit, for both makers, and the limit itself works.
TEST(ProceduralMeshes, HugeSizesAreRejected) {
    for (std::size_t n : {SIZE_MAX, SIZE_MAX / 2, kMaxProceduralVertices + 1, std::size_t(1) << 40}) {
        SCOPED_TRACE(n);
        EXPECT_TRUE(contains(message_of([&] { make_sheet(n); }), "make_sheet: target_vertices"));
        EXPECT_TRUE(contains(message_of([&] { make_matchstick(n); }), "make_matchstick: target_vertices"));
        EXPECT_TRUE(contains(message_of([&] { make_sheet(n); }), "beyond the limit of 16777216"));
    }
    EXPECT_NO_THROW(make_sheet(0));
    EXPECT_NO_THROW(make_matchstick(0));
    EXPECT_LE(make_sheet(100000).positions.size(), 100000u);
}

// ---- CPU thread counts (extends tests/core's per-vertex checks) ----------------------------

// Per-triangle fields with "no data" values, the sheet's random fold axes: threads 1, 2 and
// hardware concurrency give the same bits.
TEST(CpuThreads, PerTriangleFieldsWithNoDataBitIdenticalAcrossThreadCounts) {
    for (Model model : {Model::match, Model::sheet}) {
        SCOPED_TRACE(model == Model::match ? "match" : "sheet");
        const Mesh m = test_mesh(model, 12000);
        Fields f = hot_top(m, FieldDomain::per_triangle);
        for (std::size_t i = 0; i < f.t.size(); i += 13) f.t[i] = kNaN;
        for (std::size_t i = 5; i < f.p.size(); i += 17) f.p[i] = -kInf;
        std::vector<StageData> runs;
        for (int threads : {1, 2, 0}) {
            DeformerSettings s = settings_for(model);
            s.sheet.axis_policy = FoldAxisPolicy::random;
            s.sheet.seed = 7;
            s.sheet.cells_x = 24;
            s.sheet.cells_y = 16;
            s.relax.iterations = 32;
            s.threads = threads;
            CpuDeformer d(m.view(), s);
            for (int i = 0; i < 3; ++i) d.step(f.view(), 0.4f);
            runs.push_back(d.stages());
        }
        EXPECT_TRUE(stages_equal(runs[0], runs[1])) << "threads 1 vs 2";
        EXPECT_TRUE(stages_equal(runs[0], runs[2])) << "threads 1 vs hardware concurrency";
        EXPECT_TRUE(finite_and_bounded(runs[0]));
    }
}

}  // namespace
