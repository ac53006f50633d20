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

InverseMap::InverseMap(const Lattice& l, std::span<const glm::vec3> deformed,
                       const glm::mat4& object_to_world)
    : world_to_object_(glm::inverse(object_to_world)), rest_(l.rest_vertices()) {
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
                    const float det = glm::determinant(edges);
                    const bool ok = det != 0.0f && shared::simffd_is_finite(det);
                    x0_.push_back(a);
                    inverse_edges_.push_back(ok ? glm::inverse(edges) : glm::mat3(0.0f));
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
    // About two tets per grid cell, proportioned like the deformed lattice's box.
    const glm::vec3 size = glm::max(hi - lo, glm::vec3(1e-6f * std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z, 1e-6f})));
    const float volume = size.x * size.y * size.z;
    const float cell = std::cbrt(volume / std::max<float>(1.0f, float(tets) / 2.0f));
    grid_res_ = glm::clamp(glm::ivec3(glm::ceil(size / cell)), glm::ivec3(1), glm::ivec3(256));
    grid_lo_ = lo;
    grid_cell_ = size / glm::vec3(grid_res_);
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

bool InverseMap::map(glm::vec3 world_point, glm::vec3& rest_point) const {
    const glm::vec3 p = glm::vec3(world_to_object_ * glm::vec4(world_point, 1.0f));
    if (!(shared::simffd_is_finite(p.x) && shared::simffd_is_finite(p.y) &&
          shared::simffd_is_finite(p.z))) {
        rest_point = glm::vec3(std::numeric_limits<float>::quiet_NaN());
        return false;
    }
    bool inside = false;
    const Hit h = locate(p, inside);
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
