#include <simffd/inverse.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include <simffd/detail/parallel.hpp>
#include <simffd/detail/shared_math.hpp>
#include <simffd/error.hpp>
#include <simffd/tets.hpp>

namespace simffd {

void map_rest_to_world(const Lattice& lattice, std::span<const glm::vec3> deformed,
                       const glm::mat4& object_to_world, std::span<const glm::vec3> rest_points,
                       std::span<glm::vec3> world_points, int threads) {
    if (rest_points.size() != world_points.size())
        throw Error("map_rest_to_world: input and output sizes differ");
    if (rest_points.empty()) return;
    MeshView points;
    points.positions = &rest_points[0].x;
    points.vertex_count = rest_points.size();
    points.position_stride = sizeof(glm::vec3);
    VertexOutput out;
    out.positions = &world_points[0].x;
    out.position_stride = sizeof(glm::vec3);
    apply_deformation(lattice, deformed, points, out, object_to_world, threads);
}

namespace {

// A tet or transform is singular when |det| is below this fraction of the product of its
// column lengths (1 for orthogonal columns): a tolerance relative to the scale, so a
// lattice at 1e14 or 1e-14 is as usable as one at 1.
constexpr double kSingular = 1e-10;

bool singular(const glm::dmat3& m) {
    const double scale = glm::length(m[0]) * glm::length(m[1]) * glm::length(m[2]);
    const double det = glm::determinant(m);
    return !(std::isfinite(det) && std::isfinite(scale) && scale > 0.0 && std::abs(det) > kSingular * scale);
}

bool finite_matrix(const glm::mat3& m) {
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r)
            if (!std::isfinite(m[c][r])) return false;
    return true;
}

// world_to_object, computed in double; object_to_world must be finite and invertible.
glm::mat4 checked_inverse(const glm::mat4& m) {
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r)
            if (!std::isfinite(m[c][r]))
                throw Error("InverseMap: object_to_world must be finite (element [" + std::to_string(c) + "][" +
                            std::to_string(r) + "] is " + std::to_string(m[c][r]) + ")");
    const glm::dmat4 d(m);
    if (singular(glm::dmat3(d)))
        throw Error("InverseMap: object_to_world is singular (its 3×3 part has a zero or relatively tiny "
                    "determinant): there is no world → rest map");
    const glm::dmat4 inverse = glm::inverse(d);
    const glm::dmat4 round_trip = d * inverse;
    glm::mat4 result(1.0f);
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) {
            const double expect = c == r ? 1.0 : 0.0;
            result[c][r] = float(inverse[c][r]);
            if (!std::isfinite(result[c][r]) || !(std::abs(round_trip[c][r] - expect) <= 1e-6))
                throw Error("InverseMap: object_to_world is singular or too ill-conditioned to invert in float");
        }
    return result;
}

}  // namespace

InverseMap::InverseMap(const Lattice& l, std::span<const glm::vec3> deformed,
                       const glm::mat4& object_to_world)
    : world_to_object_(checked_inverse(object_to_world)), rest_(l.rest_vertices()) {
    if (deformed.size() != l.vertex_count())
        throw Error("InverseMap: deformed lattice size does not match the lattice");
    const std::size_t tets = l.cell_count() * kTetsPerCell;
    x0_.reserve(tets);
    inverse_edges_.reserve(tets);
    vertices_.reserve(tets);
    std::vector<glm::vec3> lo_box, hi_box;
    std::vector<std::uint8_t> usable;  // not flat, finite: may contain points
    lo_box.reserve(tets);
    hi_box.reserve(tets);
    usable.reserve(tets);
    glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
    bool any_usable = false;
    for (int k = 0; k < l.cells.z; ++k)
        for (int j = 0; j < l.cells.y; ++j)
            for (int i = 0; i < l.cells.x; ++i)
                for (int t = 0; t < kTetsPerCell; ++t) {
                    const glm::uvec4 v = tet_vertices(l, {i, j, k}, t);
                    const glm::vec3 a = deformed[v[0]], b = deformed[v[1]], c = deformed[v[2]],
                                    d = deformed[v[3]];
                    const glm::mat3 edges(b - a, c - a, d - a);
                    // A flat tet contains nothing: a zero inverse, and it is in no grid cell.
                    // Flat relative to its own size (kSingular), with the inverse taken in
                    // double: a float determinant overflows at 1e13 and underflows at 1e-13.
                    const glm::dmat3 edges_d(edges);
                    glm::mat3 inverse(0.0f);
                    bool ok = !singular(edges_d);
                    if (ok) {
                        inverse = glm::mat3(glm::inverse(edges_d));
                        ok = finite_matrix(inverse);
                    }
                    x0_.push_back(a);
                    inverse_edges_.push_back(ok ? inverse : glm::mat3(0.0f));
                    vertices_.push_back(v);
                    lo_box.push_back(glm::min(glm::min(a, b), glm::min(c, d)));
                    hi_box.push_back(glm::max(glm::max(a, b), glm::max(c, d)));
                    usable.push_back(ok ? 1 : 0);
                    if (ok) {
                        lo = glm::min(lo, lo_box.back());
                        hi = glm::max(hi, hi_box.back());
                        any_usable = true;
                    }
                }
    if (!any_usable) lo = hi = glm::vec3(0.0f);
    // About two tets per grid cell, proportioned like the deformed lattice's box; every
    // extent at least 1e-6 of the largest (1 when the box is a point). In double: the
    // volume of a box of 1e14 overflows a float, one of 1e-14 underflows.
    const glm::dvec3 extent = glm::dvec3(hi) - glm::dvec3(lo);
    const double largest = std::max({extent.x, extent.y, extent.z});
    const glm::dvec3 size = glm::max(extent, glm::dvec3(largest > 0.0 ? 1e-6 * largest : 1.0));
    const double volume = size.x * size.y * size.z;
    const double cell = std::cbrt(volume / std::max(1.0, double(tets) / 2.0));
    const glm::dvec3 res = glm::clamp(glm::ceil(size / cell), glm::dvec3(1.0), glm::dvec3(256.0));
    grid_res_ = glm::ivec3(res);
    grid_lo_ = lo;
    grid_cell_ = glm::vec3(size / res);
    auto grid_index = [&](glm::ivec3 g) { return std::size_t(g.x + grid_res_.x * (g.y + grid_res_.y * g.z)); };
    auto grid_of = [&](glm::vec3 p) { return shared::simffd_cell_of((p - grid_lo_) / grid_cell_, grid_res_); };
    const std::size_t cells = std::size_t(grid_res_.x) * grid_res_.y * grid_res_.z;
    grid_offsets_.assign(cells + 1, 0);
    for (int pass = 0; pass < 2; ++pass) {
        std::vector<std::uint32_t> fill;
        if (pass == 1) {
            for (std::size_t c = 0; c < cells; ++c) grid_offsets_[c + 1] += grid_offsets_[c];
            grid_tets_.resize(grid_offsets_[cells]);
            fill.assign(grid_offsets_.begin(), grid_offsets_.end() - 1);
        }
        for (std::uint32_t t = 0; t < tets; ++t) {
            if (!usable[t]) continue;
            const glm::ivec3 g0 = grid_of(lo_box[t]), g1 = grid_of(hi_box[t]);
            for (int z = g0.z; z <= g1.z; ++z)
                for (int y = g0.y; y <= g1.y; ++y)
                    for (int x = g0.x; x <= g1.x; ++x) {
                        const std::size_t c = grid_index({x, y, z});
                        if (pass == 0) ++grid_offsets_[c + 1];
                        else grid_tets_[fill[c]++] = t;
                    }
        }
    }
}

InverseMapTables InverseMap::tables() const {
    InverseMapTables t;
    t.world_to_object = world_to_object_;
    t.x0 = x0_;
    t.inverse_edges = inverse_edges_;
    t.tet_vertices = vertices_;
    t.rest_vertices = rest_;
    t.grid_origin = grid_lo_;
    t.grid_cell_size = grid_cell_;
    t.grid_resolution = grid_res_;
    t.cell_offsets = grid_offsets_;
    t.cell_tets = grid_tets_;
    return t;
}

InverseMap::Hit InverseMap::locate(glm::vec3 p, bool& inside) const {
    const glm::ivec3 g = shared::simffd_cell_of((p - grid_lo_) / grid_cell_, grid_res_);
    // Search the point's grid cell, then rings around it until some tet is a candidate.
    // (The Vulkan query kernel, shaders/map_inverse.comp, runs this same search.)
    Hit best{0, glm::vec4(0.0f)};
    float best_min = -std::numeric_limits<float>::max();
    bool found_any = false;
    auto visit = [&](int x, int y, int z) {
        const std::size_t c = std::size_t(x + grid_res_.x * (y + grid_res_.y * z));
        for (std::uint32_t e = grid_offsets_[c]; e < grid_offsets_[c + 1]; ++e) {
            const std::uint32_t t = grid_tets_[e];
            const glm::vec4 w = shared::simffd_barycentric(inverse_edges_[t], x0_[t], p);
            const float m = shared::simffd_min_component(w);
            found_any = true;
            if (shared::simffd_better_candidate(m, t, best_min, best.tet)) {
                best_min = m;
                best = {t, w};
            }
        }
    };
    const int max_ring = std::max({grid_res_.x, grid_res_.y, grid_res_.z});
    for (int ring = 0; ring <= max_ring && !found_any; ++ring) {
        // The cells at Chebyshev distance `ring` from g, clipped to the grid.
        const glm::ivec3 lo = glm::max(g - ring, glm::ivec3(0));
        const glm::ivec3 hi = glm::min(g + ring, grid_res_ - 1);
        for (int z = lo.z; z <= hi.z; ++z)
            for (int y = lo.y; y <= hi.y; ++y) {
                if (std::abs(z - g.z) == ring || std::abs(y - g.y) == ring) {
                    for (int x = lo.x; x <= hi.x; ++x) visit(x, y, z);
                } else {  // only the two ends of the row are on the shell
                    if (g.x - ring >= 0) visit(g.x - ring, y, z);
                    if (g.x + ring < grid_res_.x) visit(g.x + ring, y, z);
                }
            }
    }
    inside = best_min >= shared::SIMFFD_INSIDE_TOLERANCE;
    return best;
}

namespace {
bool finite3(glm::vec3 v) {
    return shared::simffd_is_finite(v.x) && shared::simffd_is_finite(v.y) && shared::simffd_is_finite(v.z);
}
}  // namespace

bool InverseMap::map(glm::vec3 world_point, glm::vec3& rest_point) const {
    if (!finite3(world_point)) {
        rest_point = glm::vec3(std::numeric_limits<float>::quiet_NaN());
        return false;
    }
    glm::vec3 p = glm::vec3(world_to_object_ * glm::vec4(world_point, 1.0f));
    // Far points (kFarReach; shaders/map_inverse.comp does the same, in the same order):
    // pulled back towards the grid box's centre c to Chebyshev distance `reach`, outside.
    const glm::vec3 half = 0.5f * (grid_cell_ * glm::vec3(grid_res_));
    const glm::vec3 c = grid_lo_ + half;
    const float reach = kFarReach * std::max(std::max(half.x, half.y), half.z);
    glm::vec3 d = p - c;
    if (!finite3(p)) {
        // A finite world point whose object-space image overflows: its direction from c,
        // computed at 2^-100 scale (exact powers of two).
        const float s = 0x1p-100f;
        d = glm::vec3(world_to_object_ * glm::vec4(world_point * s, s)) - c * s;
    }
    const float m = std::max(std::max(std::abs(d.x), std::abs(d.y)), std::abs(d.z));
    const bool far = !finite3(p) || m > reach;
    if (far) p = m > 0.0f ? c + d * (reach / m) : c;
    bool inside = false;
    const Hit h = locate(p, inside);
    if (far) inside = false;
    const glm::uvec4 v = vertices_[h.tet];
    rest_point = rest_[v[0]] * h.weights[0] + rest_[v[1]] * h.weights[1] +
                 rest_[v[2]] * h.weights[2] + rest_[v[3]] * h.weights[3];
    return inside;
}

void InverseMap::map_batch(std::span<const glm::vec3> world_points, std::span<glm::vec3> rest_points,
                           std::span<std::uint8_t> inside, int threads) const {
    if (rest_points.size() != world_points.size() || (!inside.empty() && inside.size() != world_points.size()))
        throw Error("InverseMap::map_batch: array sizes differ");
    detail::parallel_for(world_points.size(), threads, [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) {
            const bool in = map(world_points[i], rest_points[i]);
            if (!inside.empty()) inside[i] = in ? 1 : 0;
        }
    });
}

}  // namespace simffd
