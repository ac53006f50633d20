// The fixture and helpers of the library-API robustness tests (test_api.cpp,
// test_api_targets.cpp): both backends on a headless context with validation.
#pragma once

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

namespace simffd::robustness {


using namespace simffd;
using simffd::robustness::contains;
using simffd::robustness::message_of;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

enum class Backend { cpu, vulkan };

using gpu_test::ValidationLog;  // the GPU suite's: one way of counting messages

inline Mesh test_mesh(Model model, std::size_t vertices = 400) {
    Mesh m = model == Model::match ? make_matchstick(vertices) : make_sheet(vertices);
    compute_vertex_normals(m);
    return m;
}

inline DeformerSettings settings_for(Model model) {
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

inline std::vector<glm::vec3> points(const Mesh& m, FieldDomain domain) {
    if (domain == FieldDomain::per_vertex) return m.positions;
    std::vector<glm::vec3> c(m.indices.size() / 3);
    for (std::size_t t = 0; t < c.size(); ++t)
        c[t] = (m.positions[m.indices[3 * t]] + m.positions[m.indices[3 * t + 1]] +
                m.positions[m.indices[3 * t + 2]]) / 3.0f;
    return c;
}

inline Fields hot_top(const Mesh& m, FieldDomain domain) {
    Fields f;
    f.domain = domain;
    for (glm::vec3 q : points(m, domain)) {
        f.t.push_back(600.0f + 300.0f * q.z + 5.0f * q.x);
        f.p.push_back(0.01f + 0.02f * std::max(q.z, 0.0f) + 0.001f * q.y);
    }
    return f;
}

template <class T>
inline bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

inline ::testing::AssertionResult stages_equal(const StageData& a, const StageData& b) {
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
inline bool all_finite(const std::vector<glm::vec<N, float>>& v) {
    for (auto& x : v)
        for (int c = 0; c < N; ++c)
            if (!std::isfinite(x[c])) return false;
    return true;
}

// The state, lattices and outputs are finite and the state within ±1e4 (README, "Error
// policy"); with `intermediates`, the face values and drive too (not promised for finite
// inputs so large that their differences overflow).
inline ::testing::AssertionResult finite_and_bounded(const StageData& s, bool intermediates = true) {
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
        try {
            ctx_ = vk::Context::create_headless(gpu_test::validated_options(log_));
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

inline std::string backend_name(const ::testing::TestParamInfo<Backend>& info) {
    return info.param == Backend::cpu ? "Cpu" : "Vulkan";
}

}  // namespace simffd::robustness
