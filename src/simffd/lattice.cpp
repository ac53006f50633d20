#include <simffd/lattice.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <simffd/detail/shared_math.hpp>
#include <simffd/error.hpp>

namespace simffd {

glm::vec3 Lattice::rest_vertex(int i, int j, int k) const {
    glm::vec3 h = cell_size();
    return frame.origin + (float(i) * h.x) * frame.x + (float(j) * h.y) * frame.y +
           (float(k) * h.z) * frame.z;
}

glm::vec3 Lattice::cell_center(int i, int j, int k) const {
    glm::vec3 h = cell_size();
    return frame.origin + ((float(i) + 0.5f) * h.x) * frame.x +
           ((float(j) + 0.5f) * h.y) * frame.y + ((float(k) + 0.5f) * h.z) * frame.z;
}

std::vector<glm::vec3> Lattice::rest_vertices() const {
    std::vector<glm::vec3> out(vertex_count());
    for (int k = 0; k <= cells.z; ++k)
        for (int j = 0; j <= cells.y; ++j)
            for (int i = 0; i <= cells.x; ++i) out[vertex_index(i, j, k)] = rest_vertex(i, j, k);
    return out;
}

glm::vec3 Lattice::to_grid(glm::vec3 p) const {
    return shared::simffd_to_grid(p, frame.origin, grid_axis(0), grid_axis(1), grid_axis(2));
}

glm::vec4 Lattice::grid_axis(int a) const {
    const glm::vec3 axis = a == 0 ? frame.x : (a == 1 ? frame.y : frame.z);
    return glm::vec4(axis, 1.0f / cell_size()[a]);
}

void validate_frame(const Frame& f) {
    const float eps = 1e-4f;
    if (!(std::isfinite(f.origin.x) && std::isfinite(f.origin.y) && std::isfinite(f.origin.z)))
        throw Error("lattice frame origin must be finite");
    for (const glm::vec3& a : {f.x, f.y, f.z})
        if (!(std::abs(glm::length(a) - 1.0f) < eps))
            throw Error("lattice frame axes must be unit length");
    if (!(std::abs(glm::dot(f.x, f.y)) <= eps && std::abs(glm::dot(f.y, f.z)) <= eps &&
          std::abs(glm::dot(f.x, f.z)) <= eps))
        throw Error("lattice frame axes must be orthogonal");
    if (!(glm::dot(glm::cross(f.x, f.y), f.z) > 0.0f))
        throw Error("lattice frame must be right-handed");
}

void validate_lattice(const Lattice& l) {
    validate_frame(l.frame);
    for (int a = 0; a < 3; ++a) {
        if (!(std::isfinite(l.extent[a]) && l.extent[a] > 0.0f))
            throw Error("lattice extent along axis " + std::to_string(a) +
                        " must be positive and finite");
        if (l.cells[a] < 1 || l.cells[a] > kMaxCellsPerAxis)
            throw Error("lattice resolution along axis " + std::to_string(a) + " is " +
                        std::to_string(l.cells[a]) + "; it must be within 1.." +
                        std::to_string(kMaxCellsPerAxis));
    }
    if (l.cell_count() > kMaxCells)
        throw Error("lattice has " + std::to_string(l.cell_count()) + " cells; at most " +
                    std::to_string(kMaxCells) + " are supported");
}

Lattice fit_lattice(const MeshView& mesh, const Frame& frame, glm::ivec3 cells, float padding) {
    if (!(padding >= 0.0f && padding <= 10.0f))
        throw Error("lattice padding must be within 0..10 (fraction of the largest extent)");
    glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
    for (std::size_t v = 0; v < mesh.vertex_count; ++v) {
        glm::vec3 d = mesh.position(v) - frame.origin;
        glm::vec3 q(glm::dot(d, frame.x), glm::dot(d, frame.y), glm::dot(d, frame.z));
        lo = glm::min(lo, q);
        hi = glm::max(hi, q);
    }
    glm::vec3 size = hi - lo;
    float largest = std::max({size.x, size.y, size.z});
    if (!(largest > 0.0f)) throw Error("mesh has no extent: every vertex is at one point");
    // Padding on every side, so every vertex is strictly inside and a flat mesh still gets
    // a thickness.
    float pad = std::max(padding * largest, largest * 1e-4f);
    lo -= glm::vec3(pad);
    hi += glm::vec3(pad);
    Lattice l;
    l.frame = frame;
    l.frame.origin = frame.origin + lo.x * frame.x + lo.y * frame.y + lo.z * frame.z;
    l.extent = hi - lo;
    l.cells = cells;
    validate_lattice(l);
    return l;
}

namespace {

// Axis-aligned extents of the mesh.
glm::vec3 mesh_extent(const MeshView& mesh) {
    glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
    for (std::size_t v = 0; v < mesh.vertex_count; ++v) {
        lo = glm::min(lo, mesh.position(v));
        hi = glm::max(hi, mesh.position(v));
    }
    return hi - lo;
}

// A frame whose e_z is world axis `a` and e_x, e_y the next two in cyclic order.
Frame cyclic_frame(int a) {
    glm::vec3 unit[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    Frame f;
    f.z = unit[a];
    f.x = unit[(a + 1) % 3];
    f.y = unit[(a + 2) % 3];
    return f;
}

}  // namespace

Lattice fit_match_lattice(const MeshView& mesh, int cells, float padding) {
    glm::vec3 e = mesh_extent(mesh);
    int a = (e.x >= e.y && e.x >= e.z) ? 0 : (e.y >= e.z ? 1 : 2);
    return fit_lattice(mesh, cyclic_frame(a), glm::ivec3(1, 1, cells), padding);
}

Lattice fit_sheet_lattice(const MeshView& mesh, int cells_x, int cells_y, float padding) {
    glm::vec3 e = mesh_extent(mesh);
    int a = (e.z <= e.x && e.z <= e.y) ? 2 : (e.y <= e.x ? 1 : 0);
    return fit_lattice(mesh, cyclic_frame(a), glm::ivec3(cells_x, cells_y, 1), padding);
}

}  // namespace simffd
