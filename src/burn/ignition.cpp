// Where the built-in burn is lit: igniters on the mesh's surface (burn.hpp).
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

void validate_ignition(const Ignition& ig) {
    require(finite(ig.point.x) && finite(ig.point.y) && finite(ig.point.z),
            "ignition.point must be finite");
    require(finite(ig.radius) && ig.radius > 0.0f, "ignition.radius must be > 0");
    require(finite(ig.temperature) && ig.temperature > 0.0f,
            "ignition.temperature must be > 0");
    require(finite(ig.duration) && ig.duration >= 0.0f, "ignition.duration must be >= 0");
    require(finite(ig.heat_transfer) && ig.heat_transfer >= 0.0f,
            "ignition.heat_transfer must be >= 0");
    require(finite(ig.path_end.x) && finite(ig.path_end.y) && finite(ig.path_end.z),
            "ignition.path_end must be finite");
    require(finite(ig.travel_time) && ig.travel_time >= 0.0f, "ignition.travel_time must be >= 0");
}

glm::vec3 nearest_surface_point(const MeshView& mesh, glm::vec3 p) {
    validate_mesh(mesh);
    // Closest point on a triangle by Voronoi regions (Ericson, Real-Time Collision
    // Detection §5.1.5).
    auto closest = [](glm::vec3 p, glm::vec3 a, glm::vec3 b, glm::vec3 c) {
        glm::vec3 ab = b - a, ac = c - a, ap = p - a;
        float d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
        if (d1 <= 0.0f && d2 <= 0.0f) return a;
        glm::vec3 bp = p - b;
        float d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
        if (d3 >= 0.0f && d4 <= d3) return b;
        float vc = d1 * d4 - d3 * d2;
        if (vc <= 0.0f && d1 >= 0.0f && d3 <= 0.0f) return a + ab * (d1 / (d1 - d3));
        glm::vec3 cp = p - c;
        float d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
        if (d6 >= 0.0f && d5 <= d6) return c;
        float vb = d5 * d2 - d1 * d6;
        if (vb <= 0.0f && d2 >= 0.0f && d6 <= 0.0f) return a + ac * (d2 / (d2 - d6));
        float va = d3 * d6 - d5 * d4;
        if (va <= 0.0f && d4 - d3 >= 0.0f && d5 - d6 >= 0.0f)
            return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
        float denom = va + vb + vc;
        if (!(denom > 0.0f)) return a;  // degenerate triangle: a vertex is on it
        return a + ab * (vb / denom) + ac * (vc / denom);
    };
    glm::vec3 best = mesh.position(mesh.indices[0]);
    float best_d2 = std::numeric_limits<float>::infinity();
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
        glm::vec3 q = closest(p, mesh.position(mesh.indices[3 * t]), mesh.position(mesh.indices[3 * t + 1]),
                              mesh.position(mesh.indices[3 * t + 2]));
        glm::vec3 d = q - p;
        float d2 = glm::dot(d, d);
        if (d2 < best_d2) best_d2 = d2, best = q;
    }
    return best;
}

namespace {

int longest_axis(const Bounds& b) {
    glm::vec3 size = b.hi - b.lo;
    return size.x >= size.y && size.x >= size.z ? 0 : (size.y >= size.z ? 1 : 2);
}

std::uint32_t nearest_vertex(const MeshView& mesh, glm::vec3 p) {
    std::uint32_t best = 0;
    float best_d2 = std::numeric_limits<float>::infinity();
    for (std::size_t v = 0; v < mesh.vertex_count; ++v) {
        glm::vec3 d = mesh.position(v) - p;
        float d2 = glm::dot(d, d);
        if (d2 < best_d2) best_d2 = d2, best = std::uint32_t(v);
    }
    return best;
}

glm::vec3 sheet_corner(const Bounds& b) { return {b.lo.x, b.lo.y, 0.5f * (b.lo.z + b.hi.z)}; }

}  // namespace

glm::vec3 match_ignition_point(const MeshView& mesh) {
    validate_mesh(mesh);
    Bounds b = bounds_of(mesh);
    glm::vec3 c = 0.5f * (b.lo + b.hi);
    int axis = longest_axis(b);
    c[axis] = b.hi[axis];
    return nearest_surface_point(mesh, c);
}

glm::vec3 sheet_ignition_point(const MeshView& mesh) {
    validate_mesh(mesh);
    return mesh.position(nearest_vertex(mesh, sheet_corner(bounds_of(mesh))));
}

std::vector<std::uint32_t> match_igniter_vertices(const MeshView& mesh, float end_fraction) {
    validate_mesh(mesh);
    require(finite(end_fraction) && end_fraction >= 0.0f && end_fraction <= 1.0f,
            "end_fraction must be in [0, 1]");
    Bounds b = bounds_of(mesh);
    int axis = longest_axis(b);
    // The vertex at the very end always qualifies, so the set is never empty.
    float from = b.hi[axis] - end_fraction * (b.hi[axis] - b.lo[axis]);
    std::vector<std::uint32_t> out;
    for (std::size_t v = 0; v < mesh.vertex_count; ++v)
        if (mesh.position(v)[axis] >= from) out.push_back(std::uint32_t(v));
    return out;
}

std::vector<std::uint32_t> sheet_igniter_vertices(const MeshView& mesh, float radius) {
    validate_mesh(mesh);
    require(finite(radius) && radius >= 0.0f, "radius must be >= 0");
    const glm::vec3 corner = mesh.position(nearest_vertex(mesh, sheet_corner(bounds_of(mesh))));
    std::vector<std::uint32_t> out;
    for (std::size_t v = 0; v < mesh.vertex_count; ++v)
        if (glm::length(mesh.position(v) - corner) <= radius) out.push_back(std::uint32_t(v));
    return out;
}

Ignition auto_ignition(const MeshView& mesh, bool match, Ignition base) {
    base.vertices = match ? match_igniter_vertices(mesh) : sheet_igniter_vertices(mesh, base.radius);
    return base;
}


}  // namespace simffd::burn
