#include "frame_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <simffd/error.hpp>

namespace simffd::app {

namespace {
struct Box {
    glm::vec3 lo{std::numeric_limits<float>::max()}, hi{-std::numeric_limits<float>::max()};
    void add(glm::vec3 p) { lo = glm::min(lo, p), hi = glm::max(hi, p); }
    float diagonal() const { return lo.x <= hi.x ? glm::length(hi - lo) : 0.0f; }
};
}  // namespace

bool bends_as_chain(Model model) {
    switch (model) {
        case Model::match:
        case Model::metal: return true;
        case Model::sheet:
        case Model::lattice:
        case Model::highlight: return false;
    }
    throw Error("frame metrics: unknown model " + std::to_string(int(model)));
}

FrameMetrics::FrameMetrics(Model model, const Lattice& lattice, std::span<const glm::vec3> rest_lattice,
                           const glm::mat4& to_world, std::span<const glm::vec3> rest, bool free_end_is_start)
    : model_(model), lattice_(lattice), rest_lattice_(rest_lattice.begin(), rest_lattice.end()),
      to_world_(to_world), rest_(rest) {
    Box b;
    for (glm::vec3 p : rest) b.add(p);
    diagonal_ = std::max(b.diagonal(), 1e-12f);
    Box lb;
    for (std::size_t i = 0; i < rest_lattice_.size(); ++i) lb.add(lat(rest_lattice_, i));
    lattice_diagonal_ = std::max(lb.diagonal(), 1e-12f);

    const int n = lattice.cells.z;
    tip_ = free_end_is_start ? 0 : n;
    prev_ = free_end_is_start ? 1 : n - 1;
    glm::vec3 axis(1.0f, 0.0f, 0.0f);
    if (!rest_lattice_.empty()) {
        if (bends_as_chain(model))
            axis = slice(rest_lattice_, n) - slice(rest_lattice_, 0);
        else
            axis = lat(rest_lattice_, lattice.vertex_index(lattice.cells.x, 0, 0)) -
                   lat(rest_lattice_, lattice.vertex_index(0, 0, 0));
    }
    const float horizontal = std::hypot(axis.x, axis.y), len = glm::length(axis);
    if (len > 0.0f && horizontal > 0.3f * len) heading_deg_ = glm::degrees(std::atan2(axis.y, axis.x));
}

glm::vec3 FrameMetrics::lat(std::span<const glm::vec3> l, std::size_t i) const {
    return glm::vec3(to_world_ * glm::vec4(l[i], 1.0f));
}

glm::vec3 FrameMetrics::slice(std::span<const glm::vec3> l, int k) const {
    glm::vec3 c(0.0f);
    for (int j = 0; j <= lattice_.cells.y; ++j)
        for (int i = 0; i <= lattice_.cells.x; ++i) c += lat(l, lattice_.vertex_index(i, j, k));
    return c / float((lattice_.cells.x + 1) * (lattice_.cells.y + 1));
}

void FrameMetrics::measure(std::span<const glm::vec3> world, std::span<const glm::vec3> relaxed, FrameRecord& rec) {
    float max_lift = -std::numeric_limits<float>::max(), max_d = 0;
    double sum_d = 0, sum_lift = 0;
    for (std::size_t v = 0; v < world.size() && v < rest_.size(); ++v) {
        max_lift = std::max(max_lift, world[v].z - rest_[v].z);
        sum_lift += world[v].z - rest_[v].z;
        const float d = glm::length(world[v] - rest_[v]);
        max_d = std::max(max_d, d);
        sum_d += d;
    }
    rec.max_lift = world.empty() ? 0.0f : max_lift;
    rec.max_displacement = max_d / diagonal_;
    rec.mean_displacement = world.empty() ? 0.0f : float(sum_d / double(world.size()) / diagonal_);
    rec.mean_lift = world.empty() ? 0.0f : float(sum_lift / double(world.size()));

    if (relaxed.size() != rest_lattice_.size() || relaxed.empty()) return;
    std::vector<glm::vec3> now(relaxed.size());
    for (std::size_t i = 0; i < relaxed.size(); ++i) now[i] = lat(relaxed, i);
    float change = 0;
    if (previous_lattice_.size() == now.size())
        for (std::size_t i = 0; i < now.size(); ++i) change = std::max(change, glm::length(now[i] - previous_lattice_[i]));
    else
        for (std::size_t i = 0; i < now.size(); ++i) change = std::max(change, glm::length(now[i] - lat(rest_lattice_, i)));
    rec.lattice_change = change / lattice_diagonal_;
    previous_lattice_ = std::move(now);

    if (bends_as_chain(model_)) {
        // The angle between the free end's axis now and at rest; positive when it turned
        // toward +z (for an axis along z: any bend counts as positive).
        const glm::vec3 d = slice(relaxed, tip_) - slice(relaxed, prev_);
        const glm::vec3 r = slice(rest_lattice_, tip_) - slice(rest_lattice_, prev_);
        const float ld = glm::length(d), lr = glm::length(r);
        if (ld > 0.0f && lr > 0.0f) {
            const glm::vec3 dn = d / ld, rn = r / lr;
            float angle = glm::degrees(std::atan2(glm::length(glm::cross(rn, dn)), glm::dot(rn, dn)));
            const glm::vec3 up(0.0f, 0.0f, 1.0f);
            const glm::vec3 up_perp = up - glm::dot(up, rn) * rn;
            if (glm::length(up_perp) > 1e-3f && glm::dot(dn, up_perp) < 0.0f) angle = -angle;
            rec.tip_angle_deg = angle;
        }
        rec.tip_lift = slice(relaxed, tip_).z - slice(rest_lattice_, tip_).z;
    } else {
        float lift = -std::numeric_limits<float>::max();
        for (int k : {0, lattice_.cells.z})
            for (int j : {0, lattice_.cells.y})
                for (int i : {0, lattice_.cells.x}) {
                    const std::size_t idx = lattice_.vertex_index(i, j, k);
                    lift = std::max(lift, lat(relaxed, idx).z - lat(rest_lattice_, idx).z);
                }
        rec.tip_lift = lift;
        rec.tip_angle_deg = 0.0f;
    }
}

}  // namespace simffd::app
