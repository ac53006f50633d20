// Shared by the GPU tests: a validated headless context per test (validation + sync
// validation; any message fails the test), skip-or-fail when there is no device, burn
// fields, and stage comparisons that print index, both values and max/mean error.
#pragma once

#include <atomic>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <limits>
#include <memory>
#include <mutex>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <simffd/simffd.hpp>
#include <simffd/vulkan.hpp>

namespace simffd::gpu_test {

inline bool in_ci() {
    const char* ci = std::getenv("CI");
    return ci && std::string(ci) == "true";
}

// Validation messages of one test, counted from the debug callback and printed as they come.
struct ValidationLog {
    std::mutex mutex;
    std::vector<std::string> messages;
    void add(const std::string& m) {
        std::lock_guard<std::mutex> lock(mutex);
        std::cerr << "[validation] " << m << "\n";
        messages.push_back(m);
    }
    std::size_t count() {
        std::lock_guard<std::mutex> lock(mutex);
        return messages.size();
    }
};

// Skips (locally) or fails (CI=true) the test for a NoDeviceError.
#define SIMFFD_NO_DEVICE(error)                                     \
    do {                                                            \
        if (::simffd::gpu_test::in_ci())                            \
            FAIL() << "no Vulkan device in CI: " << (error).what(); \
        else                                                        \
            GTEST_SKIP() << "no Vulkan device: " << (error).what(); \
    } while (0)

// Validation and synchronization validation on, every message counted in `log`.
inline vk::ContextOptions validated_options(const std::shared_ptr<ValidationLog>& log) {
    vk::ContextOptions options;
    options.validation = true;
    options.synchronization_validation = true;
    options.on_validation_message = [log](const std::string& m) { log->add(m); };
    return options;
}

// Every GPU test: a headless context with validation and synchronization validation; the
// test fails if any validation message was reported, teardown (leak reports) included.
class GpuTest : public ::testing::Test {
protected:
    void SetUp() override {
        try {
            ctx_ = vk::Context::create_headless(validated_options(log_));
        } catch (const vk::NoDeviceError& e) {
            SIMFFD_NO_DEVICE(e);
        }
    }
    void TearDown() override {
        ctx_.reset();  // deformers are gone by now: leaks would be reported here
        EXPECT_EQ(log_->count(), 0u) << "validation messages were reported (printed above)";
    }

    std::shared_ptr<ValidationLog> log_ = std::make_shared<ValidationLog>();
    std::shared_ptr<vk::Context> ctx_;
};

// A host-visible, mapped buffer on the context's device, for tests that play the caller.
struct TestBuffer {
    VkDevice device = VK_NULL_HANDLE;
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    unsigned char* mapped = nullptr;

    TestBuffer(const vk::Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage)
        : device(ctx.device()) {
        VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
        info.size = size;
        info.usage = usage;
        if (vkCreateBuffer(device, &info, nullptr, &buffer) != VK_SUCCESS)
            throw Error("test: vkCreateBuffer failed");
        VkMemoryRequirements req;
        vkGetBufferMemoryRequirements(device, buffer, &req);
        VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        alloc.allocationSize = req.size;
        alloc.memoryTypeIndex =
            ctx.find_memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT |
                                                         VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
        if (vkAllocateMemory(device, &alloc, nullptr, &memory) != VK_SUCCESS ||
            vkBindBufferMemory(device, buffer, memory, 0) != VK_SUCCESS ||
            vkMapMemory(device, memory, 0, VK_WHOLE_SIZE, 0, reinterpret_cast<void**>(&mapped)) !=
                VK_SUCCESS)
            throw Error("test: buffer memory setup failed");
    }
    ~TestBuffer() {
        vkDestroyBuffer(device, buffer, nullptr);
        vkFreeMemory(device, memory, nullptr);
    }
    TestBuffer(const TestBuffer&) = delete;
    TestBuffer& operator=(const TestBuffer&) = delete;
};

// Per-vertex fields of a burn in progress at step `step`: a hot side that grows, noise, and
// a few "no data" (NaN/Inf) values. Deterministic in (seed, step).
struct Fields {
    std::vector<float> temperature, rate;
    FieldsView view(FieldDomain domain = FieldDomain::per_vertex) const {
        FieldsView v;
        v.temperature = temperature.data();
        v.pyrolysis_rate = rate.data();
        v.count = temperature.size();
        v.domain = domain;
        return v;
    }
};

// Fields at `points` (vertices or triangle centroids) at burn step `step`: hotter where
// `side(p)` (about −1..1) is larger and as the burn goes on, with noise, and about 1% "no
// data" (NaN temperature, infinite rate). Deterministic in (seed, step).
template <class Side>
Fields burn_fields(const std::vector<glm::vec3>& points, Side side, int step, unsigned seed) {
    std::mt19937 rng(seed * 7919u + unsigned(step));
    std::uniform_real_distribution<float> noise(0.0f, 1.0f);
    Fields f;
    f.temperature.resize(points.size());
    f.rate.resize(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
        const float s = side(points[i]);
        f.temperature[i] = 560.0f + 30.0f * float(step) + 150.0f * s + 60.0f * noise(rng);
        f.rate[i] = 0.004f + 0.004f * std::max(s, 0.0f) + 0.004f * noise(rng);
        if (noise(rng) < 0.01f) f.temperature[i] = std::numeric_limits<float>::quiet_NaN();
        if (noise(rng) < 0.005f) f.rate[i] = std::numeric_limits<float>::infinity();
    }
    return f;
}

inline std::vector<glm::vec3> triangle_centroids(const Mesh& m) {
    std::vector<glm::vec3> c(m.indices.size() / 3);
    for (std::size_t t = 0; t < c.size(); ++t)
        c[t] = (m.positions[m.indices[3 * t]] + m.positions[m.indices[3 * t + 1]] +
                m.positions[m.indices[3 * t + 2]]) /
               3.0f;
    return c;
}

// Largest extent of the lattice: tolerances on positions scale with it.
inline float object_size(const Binding& b) {
    return std::max({b.lattice.extent.x, b.lattice.extent.y, b.lattice.extent.z});
}

// Adds a failure when any element differs from the reference by more than `tolerance` in
// some component, printing the first bad index, both values, the max and the mean error.
// Returns the max error (for the log of measured tolerances).
template <int N>
float expect_close(const std::string& what, const std::vector<glm::vec<N, float>>& gpu,
                   const std::vector<glm::vec<N, float>>& cpu, glm::vec<N, float> tolerance) {
    EXPECT_EQ(gpu.size(), cpu.size()) << what << ": element counts differ";
    if (gpu.size() != cpu.size()) return std::numeric_limits<float>::infinity();
    auto str = [](const glm::vec<N, float>& v) {
        std::ostringstream s;
        s.precision(9);
        s << "(";
        for (int c = 0; c < N; ++c) s << (c ? ", " : "") << v[c];
        return s.str() + ")";
    };
    double sum = 0.0;
    float worst = 0.0f;
    std::size_t worst_index = 0, bad = 0, first_bad = 0;
    for (std::size_t i = 0; i < gpu.size(); ++i) {
        bool ok = true;
        float e = 0.0f;
        for (int c = 0; c < N; ++c) {
            const float d = std::abs(gpu[i][c] - cpu[i][c]);
            const bool same =
                gpu[i][c] == cpu[i][c] || (std::isnan(gpu[i][c]) && std::isnan(cpu[i][c]));
            if (!same && !(d <= tolerance[c])) ok = false;
            e = std::max(e, same ? 0.0f : (d == d ? d : std::numeric_limits<float>::infinity()));
        }
        sum += e;
        if (e > worst) {
            worst = e;
            worst_index = i;
        }
        if (!ok && bad++ == 0) first_bad = i;
    }
    const double mean = gpu.empty() ? 0.0 : sum / double(gpu.size());
    if (bad > 0)
        ADD_FAILURE() << what << ": " << bad << " of " << gpu.size()
                      << " elements beyond tolerance " << str(tolerance) << "; first at index "
                      << first_bad << ": gpu " << str(gpu[first_bad]) << " cpu "
                      << str(cpu[first_bad]) << "; max error " << worst << " at index "
                      << worst_index << " (gpu " << str(gpu[worst_index]) << " cpu "
                      << str(cpu[worst_index]) << "), mean error " << mean;
    return worst;
}

template <int N>
float expect_close(const std::string& what, const std::vector<glm::vec<N, float>>& gpu,
                   const std::vector<glm::vec<N, float>>& cpu, float tolerance) {
    return expect_close(what, gpu, cpu, glm::vec<N, float>(tolerance));
}

// Bitwise equality of two stage sets (reproducibility).
template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() &&
           (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

inline void expect_same_bits(const StageData& a, const StageData& b) {
    EXPECT_TRUE(same_bits(a.face_values, b.face_values)) << "face values differ";
    EXPECT_TRUE(same_bits(a.drive, b.drive)) << "drive differs";
    EXPECT_TRUE(same_bits(a.state, b.state)) << "state differs";
    EXPECT_TRUE(same_bits(a.lattice_deformed, b.lattice_deformed)) << "deformed lattice differs";
    EXPECT_TRUE(same_bits(a.lattice_relaxed, b.lattice_relaxed)) << "relaxed lattice differs";
    EXPECT_TRUE(same_bits(a.positions, b.positions)) << "positions differ";
    EXPECT_TRUE(same_bits(a.normals, b.normals)) << "normals differ";
}

}  // namespace simffd::gpu_test
