// Internal helpers shared by the burning simulation's source files (not installed).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include <glm/glm.hpp>

#include <simffd/detail/parallel.hpp>
#include <simffd/error.hpp>
#include <simffd/mesh.hpp>

namespace simffd::burn::detail {

// The core's persistent thread pool; fn(begin, end). Every output element depends only on
// its own index, so results do not depend on the thread count.
using simffd::detail::parallel_for;

inline std::uint32_t hash32(std::uint32_t x) {
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return x;
}

// exp(x) in float, inline and branch-free (the per-vertex reaction loop calls it several
// times per substep, and libm's calls dominated a frame).
// 2^(x·log2 e) split into an integer power (exponent bits) and a degree-6 polynomial on
// [−½ ln2, ½ ln2]: relative error < 2e-7. x is clamped to [−87, 88]: below, ~1e-38 rather
// than 0, which every caller treats alike. Inputs are finite (NaN state is caught after the
// step).
inline float fast_exp(float x) {
    x = std::min(std::max(x, -87.0f), 88.0f);
    const float t = x * 1.44269504f;
    const float k = (t + 12582912.0f) - 12582912.0f;  // round to nearest: + 1.5·2^23
    const float f = (t - k) * 0.693147181f;
    float p = 1.0f / 720.0f;
    p = p * f + 1.0f / 120.0f;
    p = p * f + 1.0f / 24.0f;
    p = p * f + 1.0f / 6.0f;
    p = p * f + 0.5f;
    p = p * f + 1.0f;
    p = p * f + 1.0f;
    const std::uint32_t bits = std::uint32_t(int(k) + 127) << 23;  // k in [−126, 127]
    float scale;
    std::memcpy(&scale, &bits, sizeof scale);
    return p * scale;
}

// 1 − exp(−x) for x >= 0 without the cancellation of small x.
inline float one_minus_exp_neg(float x) {
    const float series = x * (1.0f - 0.5f * x * (1.0f - x / 3.0f));
    return x < 1e-3f ? series : 1.0f - fast_exp(-x);
}

inline void require(bool ok, const std::string& what) {
    if (!ok) throw Error("burn parameter " + what);
}
inline bool finite(float x) { return std::isfinite(x); }

struct Bounds {
    glm::vec3 lo{std::numeric_limits<float>::max()}, hi{-std::numeric_limits<float>::max()};
};
inline Bounds bounds_of(const MeshView& mesh) {
    Bounds b;
    for (std::size_t v = 0; v < mesh.vertex_count; ++v) {
        glm::vec3 p = mesh.position(v);
        b.lo = glm::min(b.lo, p);
        b.hi = glm::max(b.hi, p);
    }
    return b;
}

}  // namespace simffd::burn::detail
