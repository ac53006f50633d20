// Helpers shared by the simffd::core tests: seeded random numbers, random frames and
// lattices, small hand-built meshes, and comparison helpers.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <span>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <simffd/simffd.hpp>

namespace simffd_test {

// Fixed-seed generator: every test is reproducible.
struct Rng {
    std::mt19937 gen;
    explicit Rng(std::uint32_t seed = 12345u) : gen(seed) {}
    float uni(float a = 0.0f, float b = 1.0f) {
        return std::uniform_real_distribution<float>(a, b)(gen);
    }
    int uint_in(int a, int b) { return std::uniform_int_distribution<int>(a, b)(gen); }
    glm::vec3 vec(float a = -1.0f, float b = 1.0f) { return {uni(a, b), uni(a, b), uni(a, b)}; }
    glm::vec3 unit() {
        for (;;) {
            glm::vec3 v = vec();
            float l = glm::length(v);
            if (l > 0.1f && l <= 1.0f) return v / l;
        }
    }
};

// A random orthonormal right-handed frame (Gram-Schmidt, z = x × y).
inline simffd::Frame random_frame(Rng& rng, float origin_range = 3.0f) {
    simffd::Frame f;
    glm::dvec3 x = glm::dvec3(rng.unit());
    glm::dvec3 t = glm::dvec3(rng.unit());
    glm::dvec3 y = t - glm::dot(t, x) * x;
    while (glm::length(y) < 0.2) {
        t = glm::dvec3(rng.unit());
        y = t - glm::dot(t, x) * x;
    }
    y = glm::normalize(y);
    glm::dvec3 z = glm::cross(x, y);
    f.origin = rng.vec(-origin_range, origin_range);
    f.x = glm::vec3(x);
    f.y = glm::vec3(y);
    f.z = glm::vec3(z);
    return f;
}

inline simffd::Lattice make_lattice(const simffd::Frame& frame, glm::vec3 extent, glm::ivec3 cells) {
    simffd::Lattice l;
    l.frame = frame;
    l.extent = extent;
    l.cells = cells;
    return l;
}

inline simffd::Lattice random_lattice(Rng& rng, int max_cells = 4) {
    return make_lattice(random_frame(rng), glm::vec3(rng.uni(0.5f, 4.0f), rng.uni(0.5f, 4.0f),
                                                     rng.uni(0.5f, 4.0f)),
                        glm::ivec3(rng.uint_in(1, max_cells), rng.uint_in(1, max_cells),
                                   rng.uint_in(1, max_cells)));
}

// A random point in grid coordinates g (cell (i,j,k) spans [i,i+1]×...) mapped to rest space.
inline glm::vec3 grid_to_rest(const simffd::Lattice& l, glm::vec3 g) {
    glm::vec3 h = l.extent / glm::vec3(l.cells);
    return l.frame.origin + g.x * h.x * l.frame.x + g.y * h.y * l.frame.y + g.z * h.z * l.frame.z;
}

inline float lattice_size(const simffd::Lattice& l) { return glm::length(l.extent); }

// Random affine map with det(A) > 0, condition number kept moderate.
struct Affine {
    glm::mat3 A{1.0f};
    glm::vec3 t{0.0f};
    glm::vec3 operator()(glm::vec3 p) const { return A * p + t; }
};
inline Affine random_affine(Rng& rng) {
    for (;;) {
        Affine a;
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r) a.A[c][r] = (r == c ? 1.0f : 0.0f) + rng.uni(-0.6f, 0.6f);
        float d = glm::determinant(a.A);
        if (d < 0.3f) continue;
        a.t = rng.vec(-2.0f, 2.0f);
        return a;
    }
}

inline std::vector<glm::vec3> map_points(std::span<const glm::vec3> in, const Affine& a) {
    std::vector<glm::vec3> out(in.size());
    for (std::size_t i = 0; i < in.size(); ++i) out[i] = a(in[i]);
    return out;
}

inline bool bit_equal(glm::vec3 a, glm::vec3 b) { return std::memcmp(&a, &b, sizeof a) == 0; }

template <class T>
inline bool bit_equal_vec(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() &&
           (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

inline bool all_finite(glm::vec3 v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}
inline bool all_finite(glm::vec2 v) { return std::isfinite(v.x) && std::isfinite(v.y); }
inline bool all_finite(glm::vec4 v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z) && std::isfinite(v.w);
}

// Largest |a-b| over two point sets.
inline float max_dist(std::span<const glm::vec3> a, std::span<const glm::vec3> b) {
    float m = 0.0f;
    for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
        m = std::max(m, glm::length(a[i] - b[i]));
    return m;
}

// Bounding-box diagonal of a point set (the "object size" tolerances are relative to).
inline float bbox_diag(std::span<const glm::vec3> p) {
    glm::vec3 lo(INFINITY), hi(-INFINITY);
    for (auto v : p) {
        lo = glm::min(lo, v);
        hi = glm::max(hi, v);
    }
    return glm::length(hi - lo);
}

// Hand-built mesh from positions and triangles (normals left empty).
inline simffd::Mesh make_mesh(std::vector<glm::vec3> pos, std::vector<std::uint32_t> idx) {
    simffd::Mesh m;
    m.positions = std::move(pos);
    m.indices = std::move(idx);
    return m;
}

// An axis-aligned closed box mesh [lo,hi] (12 triangles, outward CCW winding).
inline simffd::Mesh make_box(glm::vec3 lo, glm::vec3 hi) {
    std::vector<glm::vec3> p;
    for (int c = 0; c < 8; ++c)
        p.push_back({(c & 1) ? hi.x : lo.x, (c & 2) ? hi.y : lo.y, (c & 4) ? hi.z : lo.z});
    std::vector<std::uint32_t> t = {
        0, 2, 1, 1, 2, 3,  // z = lo
        4, 5, 6, 5, 7, 6,  // z = hi
        0, 1, 4, 1, 5, 4,  // y = lo
        2, 6, 3, 3, 6, 7,  // y = hi
        0, 4, 2, 2, 4, 6,  // x = lo
        1, 3, 5, 3, 7, 5,  // x = hi
    };
    return make_mesh(std::move(p), std::move(t));
}

inline glm::vec3 tri_normal_raw(const simffd::MeshView& m, std::size_t t) {
    glm::vec3 a = m.position(m.indices[3 * t]), b = m.position(m.indices[3 * t + 1]),
              c = m.position(m.indices[3 * t + 2]);
    return glm::cross(b - a, c - a);
}
inline float tri_area(const simffd::MeshView& m, std::size_t t) {
    return 0.5f * glm::length(tri_normal_raw(m, t));
}
inline glm::vec3 tri_centroid(const simffd::MeshView& m, std::size_t t) {
    return (m.position(m.indices[3 * t]) + m.position(m.indices[3 * t + 1]) +
            m.position(m.indices[3 * t + 2])) / 3.0f;
}

// Runs `fn` and returns the simffd::Error message; fails the test when nothing (or
// something else) is thrown.
template <class Fn>
std::string error_message(Fn&& fn) {
    try {
        fn();
    } catch (const simffd::Error& e) {
        return e.what();
    } catch (const std::exception& e) {
        ADD_FAILURE() << "threw a non-simffd::Error: " << e.what();
        return "<wrong exception>";
    }
    ADD_FAILURE() << "did not throw simffd::Error";
    return "<no throw>";
}

inline bool contains_number(const std::string& msg, long long n) {
    // n as a standalone decimal token (not a digit run that merely contains it)
    std::string s = std::to_string(n);
    for (std::size_t pos = msg.find(s); pos != std::string::npos; pos = msg.find(s, pos + 1)) {
        bool left_ok = pos == 0 || !std::isdigit(static_cast<unsigned char>(msg[pos - 1]));
        std::size_t end = pos + s.size();
        bool right_ok = end >= msg.size() || !std::isdigit(static_cast<unsigned char>(msg[end]));
        if (left_ok && right_ok) return true;
    }
    return false;
}

}  // namespace simffd_test
