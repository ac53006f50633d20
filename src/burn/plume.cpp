// The flame plume of the built-in burn: sources clustered on a bounded world grid, summed
// at grid points and interpolated per vertex (burn.hpp).
#include <burn/burn.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>
#include <unordered_map>
#include <vector>

#include "burn_detail.hpp"

namespace simffd::burn {

using namespace detail;

void BurnSim::compute_exposure(std::span<const glm::vec3> world) {
    const BurnParams& p = params_;
    Bounds box;
    for (std::size_t n = 0; n < node_count_; ++n) {
        glm::vec3 x = world[vertex_of_node_[n]];
        if (!(finite(x.x) && finite(x.y) && finite(x.z)))
            throw Error("burn step: world position of vertex " + std::to_string(vertex_of_node_[n]) +
                        " is not finite");
        node_world_[n] = x;
        box.lo = glm::min(box.lo, x);
        box.hi = glm::max(box.hi, x);
    }

    // The igniter: the given vertices, or a flame at a world point (the nearest node when
    // none is within reach). Zero weight once it is out.
    const bool lit = time_ < double(ignition_.duration);
    if (!lit) {
        std::fill(igniter_.begin(), igniter_.end(), 0.0f);
    } else if (!ignition_.vertices.empty()) {
        for (std::size_t n = 0; n < node_count_; ++n) igniter_[n] = igniter_nodes_[n];
    } else {
        std::size_t nearest = 0;
        float nearest_d = std::numeric_limits<float>::infinity();
        bool any = false;
        // A torch moves along its path; heating only: a Gaussian spot out to 3 radii.
        const float along = ignition_.travel_time > 0.0f
                                ? float(std::min(time_ / double(ignition_.travel_time), 1.0))
                                : 0.0f;
        const glm::vec3 point = ignition_.point + along * (ignition_.path_end - ignition_.point);
        const float reach = p.heating_only ? 3.0f : 1.0f;
        for (std::size_t n = 0; n < node_count_; ++n) {
            float d = glm::length(node_world_[n] - point) / ignition_.radius;
            igniter_[n] = d >= reach ? 0.0f : p.heating_only ? std::exp(-0.5f * d * d) : 1.0f - d * d;
            any |= d < reach;
            if (d < nearest_d) nearest_d = d, nearest = n;
        }
        // A flame next to the surface still lights it; a torch out of reach heats nothing.
        if (!any && node_count_ > 0 && !p.heating_only) igniter_[nearest] = 1.0f;
    }
    if (p.heating_only) {  // nothing burns: no plume to sum
        std::fill(exposure_.begin(), exposure_.end(), 0.0f);
        stats_.plume_sources = 0;
        stats_.plume_points = 0;
        return;
    }

    // The plume grid: cells over the world box, spacing emitter_cell (z: at most
    // plume_drop, which the underside needs resolved), coarsened ×1.5 until at most
    // kMaxCells fill the box and at most kMaxOccupied hold nodes: the plume's cost is
    // bounded (points <= 8·kMaxOccupied, sources <= kMaxSources) whatever the mesh.
    constexpr double kMaxCells = 1 << 18;
    constexpr std::size_t kMaxOccupied = 2048, kMaxSources = 1024;
    const float cell = p.emitter_cell > 0.0f ? p.emitter_cell : 0.5f * p.plume_radius;
    glm::vec3 h(cell, cell, std::min(cell, p.plume_drop));
    const glm::vec3 extent = box.hi - box.lo;
    auto cells_along = [&](int a) { return std::floor(double(extent[a]) / double(h[a])) + 1.0; };
    std::uint32_t nx = 1, ny = 1, nz = 1;
    glm::vec3 inv_h(1.0f);
    auto cell_coords = [&](glm::vec3 x) {
        glm::vec3 f = (x - box.lo) * inv_h;
        return glm::uvec3(std::min(std::uint32_t(std::max(f.x, 0.0f)), nx - 1),
                          std::min(std::uint32_t(std::max(f.y, 0.0f)), ny - 1),
                          std::min(std::uint32_t(std::max(f.z, 0.0f)), nz - 1));
    };

    // Sources: burning nodes summed per cell (rate·area-weighted centroid), in node order.
    struct Source {
        glm::vec3 position;
        float weight;
        glm::uvec3 cell;
    };
    std::vector<std::uint32_t> touched, occupied;
    for (;; h *= 1.5f) {
        while (cells_along(0) * cells_along(1) * cells_along(2) > kMaxCells) h *= 1.25f;
        nx = std::uint32_t(cells_along(0)), ny = std::uint32_t(cells_along(1)), nz = std::uint32_t(cells_along(2));
        inv_h = 1.0f / h;
        const std::size_t cells = std::size_t(nx) * ny * nz;
        if (cell_weight_.size() < cells) {
            cell_weight_.resize(cells, 0.0f);
            cell_position_.resize(cells, glm::vec3(0.0f));
            cell_used_.resize(cells, 0);
        }
        // One pass: the cells holding nodes (flag 1: their corners get sums) and the
        // sources (flag 2), in node order.
        touched.clear(), occupied.clear();
        for (std::size_t n = 0; n < node_count_; ++n) {
            glm::uvec3 c = cell_coords(node_world_[n]);
            std::size_t i = (std::size_t(c.z) * ny + c.y) * nx + c.x;
            if (!(cell_used_[i] & 1)) cell_used_[i] |= 1, occupied.push_back(std::uint32_t(i));
            if (!(rate_[n] > 0.0f)) continue;
            if (!(cell_used_[i] & 2)) cell_used_[i] |= 2, touched.push_back(std::uint32_t(i));
            float w = rate_[n] * area_[n];
            cell_weight_[i] += w;
            cell_position_[i] += w * node_world_[n];
        }
        if (occupied.size() <= kMaxOccupied) break;
        for (std::uint32_t i : touched) cell_weight_[i] = 0.0f, cell_position_[i] = glm::vec3(0.0f);
        for (std::uint32_t i : occupied) cell_used_[i] = 0;
    }
    const std::size_t px = nx + 1, py = ny + 1;
    const std::size_t points = px * py * (nz + 1);
    std::sort(touched.begin(), touched.end());
    std::vector<Source> sources;
    for (std::uint32_t i : touched) {
        if (cell_weight_[i] > 0.0f)
            sources.push_back({cell_position_[i] / cell_weight_[i], cell_weight_[i],
                               glm::uvec3(i % nx, (i / nx) % ny, i / (std::size_t(nx) * ny))});
        cell_weight_[i] = 0.0f, cell_position_[i] = glm::vec3(0.0f);
    }
    for (std::uint32_t i : occupied) cell_used_[i] = 0;
    // Too many: merge into blocks of 2³, 4³, ... cells (sorted by block, so deterministic).
    for (std::uint32_t block = 2; sources.size() > kMaxSources; block *= 2) {
        auto key = [&](const Source& s) {
            return std::tuple(s.cell.z / block, s.cell.y / block, s.cell.x / block);
        };
        std::stable_sort(sources.begin(), sources.end(),
                         [&](const Source& a, const Source& b) { return key(a) < key(b); });
        std::vector<Source> merged;
        for (std::size_t i = 0; i < sources.size();) {
            Source m{glm::vec3(0.0f), 0.0f, sources[i].cell};
            std::size_t j = i;
            for (; j < sources.size() && key(sources[j]) == key(sources[i]); ++j) {
                m.position += sources[j].weight * sources[j].position;
                m.weight += sources[j].weight;
            }
            m.position /= m.weight;
            merged.push_back(m);
            i = j;
        }
        sources = std::move(merged);
    }
    stats_.plume_sources = int(sources.size());
    stats_.plume_points = 0;
    if (sources.empty()) {
        std::fill(exposure_.begin(), exposure_.end(), 0.0f);
        return;
    }
    // Strength clamped: exposure saturates long before, and the sums must stay finite.
    std::vector<float> strength(sources.size());
    for (std::size_t s = 0; s < sources.size(); ++s)
        strength[s] = std::min(p.plume_strength * sources[s].weight / p.plume_reference_rate, 1e6f);

    // Grid points: the corners of every cell that holds a node.
    if (point_sum_.size() < points) {
        point_sum_.resize(points, 0.0f);
        point_used_.resize(points, 0);
    }
    std::vector<std::uint32_t> point_list;
    for (std::uint32_t i : occupied) {
        std::size_t x = i % nx, y = (i / nx) % ny, z = i / (std::size_t(nx) * ny);
        for (int corner = 0; corner < 8; ++corner) {
            std::size_t q = ((z + (corner >> 2)) * py + y + ((corner >> 1) & 1)) * px + x + (corner & 1);
            if (!point_used_[q]) point_used_[q] = 1, point_list.push_back(std::uint32_t(q));
        }
    }
    stats_.plume_points = int(point_list.size());

    // ΣK per point, sources in a fixed order: deterministic whatever the thread count.
    const float w0 = p.plume_radius;
    const float max_rise = 6.0f * p.plume_rise, max_drop = 6.0f * p.plume_drop;
    parallel_for(point_list.size(), p.threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t k = begin; k < end; ++k) {
            std::size_t q = point_list[k];
            glm::vec3 x = box.lo + h * glm::vec3(float(q % px), float((q / px) % py), float(q / (px * py)));
            float sum = 0.0f;
            for (std::size_t s = 0; s < sources.size(); ++s) {
                glm::vec3 d = x - sources[s].position;
                float rh2 = d.x * d.x + d.y * d.y;
                if (d.z >= 0.0f) {
                    if (d.z > max_rise) continue;
                    float w = w0 + p.plume_spread * d.z;
                    if (rh2 > 9.0f * w * w) continue;
                    float ratio = w0 / w;
                    sum += strength[s] * std::exp(-d.z / p.plume_rise - rh2 / (2.0f * w * w)) * ratio * ratio;
                } else {
                    if (-d.z > max_drop || rh2 > 9.0f * w0 * w0) continue;
                    sum += strength[s] * std::exp(d.z / p.plume_drop - rh2 / (2.0f * w0 * w0));
                }
            }
            point_sum_[q] = sum;
        }
    });

    // Per node: trilinear in its cell.
    parallel_for(node_count_, p.threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t n = begin; n < end; ++n) {
            glm::uvec3 c = cell_coords(node_world_[n]);
            glm::vec3 t = glm::clamp((node_world_[n] - box.lo) * inv_h - glm::vec3(c), 0.0f, 1.0f);
            std::size_t q = (std::size_t(c.z) * py + c.y) * px + c.x;
            auto at = [&](std::size_t dx, std::size_t dy, std::size_t dz) {
                return point_sum_[q + (dz * py + dy) * px + dx];
            };
            float x00 = at(0, 0, 0) + t.x * (at(1, 0, 0) - at(0, 0, 0));
            float x10 = at(0, 1, 0) + t.x * (at(1, 1, 0) - at(0, 1, 0));
            float x01 = at(0, 0, 1) + t.x * (at(1, 0, 1) - at(0, 0, 1));
            float x11 = at(0, 1, 1) + t.x * (at(1, 1, 1) - at(0, 1, 1));
            float y0 = x00 + t.y * (x10 - x00), y1 = x01 + t.y * (x11 - x01);
            exposure_[n] = one_minus_exp_neg(std::max(y0 + t.z * (y1 - y0), 0.0f));
        }
    });
    for (std::uint32_t q : point_list) point_used_[q] = 0;
}


}  // namespace simffd::burn
