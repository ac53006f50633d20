#include <simffd/tets.hpp>

#include <algorithm>
#include <cmath>

#include <simffd/detail/parallel.hpp>
#include <simffd/detail/shared_math.hpp>
#include <simffd/error.hpp>

namespace simffd {

namespace {

using shared::TetPick;

// Clamped cell of grid coordinates, and the cell-local coordinates (unclamped).
struct CellCoords {
    glm::ivec3 cell;
    glm::vec3 local;
};

CellCoords cell_of(const Lattice& l, glm::vec3 grid) {
    const glm::ivec3 cell = shared::simffd_cell_of(grid, l.cells);
    return {cell, grid - glm::vec3(cell)};
}

int parity_of(glm::ivec3 cell) { return (cell.x + cell.y + cell.z) & 1; }

glm::uvec4 corner_vertices(const Lattice& l, glm::ivec3 cell, glm::ivec4 corners) {
    glm::uvec4 out;
    for (int a = 0; a < 4; ++a) {
        glm::ivec3 c = cell + shared::simffd_corner_offset(corners[a]);
        out[a] = l.vertex_index(c.x, c.y, c.z);
    }
    return out;
}

glm::vec3 rest_of(const Lattice& l, std::uint32_t index) {
    int nx = l.cells.x + 1, ny = l.cells.y + 1;
    int i = int(index % std::uint32_t(nx));
    int j = int((index / std::uint32_t(nx)) % std::uint32_t(ny));
    int k = int(index / std::uint32_t(nx * ny));
    return l.rest_vertex(i, j, k);
}

glm::mat3 edges_of(std::span<const glm::vec3> x, glm::uvec4 v) {
    return shared::simffd_edge_matrix(x[v[0]], x[v[1]], x[v[2]], x[v[3]]);
}

glm::mat3 rest_edges_of(const Lattice& l, glm::uvec4 v) {
    return shared::simffd_edge_matrix(rest_of(l, v[0]), rest_of(l, v[1]), rest_of(l, v[2]),
                                      rest_of(l, v[3]));
}

glm::vec3 interpolate(std::span<const glm::vec3> x, glm::uvec4 v, glm::vec4 w) {
    return x[v[0]] * w[0] + x[v[1]] * w[1] + x[v[2]] * w[2] + x[v[3]] * w[3];
}

void check_deformed(const Lattice& l, std::span<const glm::vec3> deformed) {
    if (deformed.size() != l.vertex_count())
        throw Error("deformed lattice has " + std::to_string(deformed.size()) +
                    " vertices; the lattice has " + std::to_string(l.vertex_count()));
}

void check_output(const VertexOutput& out) {
    if (!out.positions) throw Error("apply: output positions pointer is null");
    if (out.position_stride < 12 || out.position_stride % 4 || (out.normals && (out.normal_stride < 12 || out.normal_stride % 4)))
        throw Error("apply: output stride must be >= 12 bytes and a multiple of 4");
}

float* at(float* base, std::size_t stride, std::size_t v) {
    return reinterpret_cast<float*>(reinterpret_cast<unsigned char*>(base) + v * stride);
}

void store(float* base, std::size_t stride, std::size_t v, glm::vec3 x) {
    float* p = at(base, stride, v);
    p[0] = x.x;
    p[1] = x.y;
    p[2] = x.z;
}

}  // namespace

PointLocation locate_point(const Lattice& l, glm::vec3 rest_point) {
    CellCoords cc = cell_of(l, l.to_grid(rest_point));
    TetPick pick = shared::simffd_pick_tet(cc.local, parity_of(cc.cell));
    PointLocation loc;
    loc.cell = cc.cell;
    loc.tet = pick.tet;
    loc.vertices = corner_vertices(l, cc.cell, pick.corners);
    loc.weights = pick.weights;
    return loc;
}

glm::uvec4 tet_vertices(const Lattice& l, glm::ivec3 cell, int tet) {
    return corner_vertices(l, cell, shared::simffd_tet_corners(tet, parity_of(cell)));
}

glm::vec3 deform_point(const Lattice& l, std::span<const glm::vec3> deformed,
                       glm::vec3 rest_point) {
    check_deformed(l, deformed);
    PointLocation loc = locate_point(l, rest_point);
    return interpolate(deformed, loc.vertices, loc.weights);
}

glm::vec3 deform_normal(const Lattice& l, std::span<const glm::vec3> deformed,
                        glm::vec3 rest_point, glm::vec3 rest_normal) {
    check_deformed(l, deformed);
    PointLocation loc = locate_point(l, rest_point);
    return shared::simffd_deform_normal(rest_edges_of(l, loc.vertices),
                                        edges_of(deformed, loc.vertices), rest_normal);
}

namespace {

// What the apply loop needs, prepared once per call from the (small) lattice: the deformed
// lattice already in world space (barycentric weights sum to 1, so the affine
// object-to-world map commutes with interpolation), and per tetrahedron the world normal
// matrix N·cof(F), so the per-vertex work is a table look-up and two small products.
struct PreparedLattice {
    glm::vec3 origin;
    glm::mat3 world_to_grid;  // rows e_a / h_a
    glm::ivec3 cells;
    std::uint32_t corner_step[8];
    std::vector<glm::vec3> world;
    std::vector<glm::mat3> normal_matrices;  // per tet, cell-major
};

PreparedLattice prepare(const Lattice& l, std::span<const glm::vec3> deformed,
                        const glm::mat4& object_to_world, bool normals) {
    PreparedLattice p;
    p.origin = l.frame.origin;
    const glm::vec3 h = l.cell_size();
    p.world_to_grid = glm::transpose(glm::mat3(l.frame.x / h.x, l.frame.y / h.y, l.frame.z / h.z));
    p.cells = l.cells;
    for (int c = 0; c < 8; ++c) {
        glm::ivec3 o = shared::simffd_corner_offset(c);
        p.corner_step[c] = l.vertex_index(o.x, o.y, o.z);
    }
    const glm::mat3 linear(object_to_world);
    const glm::vec3 translation(object_to_world[3]);
    p.world.resize(deformed.size());
    for (std::size_t v = 0; v < deformed.size(); ++v) p.world[v] = linear * deformed[v] + translation;
    if (!normals) return p;
    const glm::mat3 normal_world = glm::transpose(glm::inverse(linear));
    p.normal_matrices.resize(l.cell_count() * kTetsPerCell);
    std::size_t t = 0;
    for (int k = 0; k < l.cells.z; ++k)
        for (int j = 0; j < l.cells.y; ++j)
            for (int i = 0; i < l.cells.x; ++i)
                for (int tet = 0; tet < kTetsPerCell; ++tet, ++t) {
                    glm::uvec4 v = tet_vertices(l, {i, j, k}, tet);
                    const glm::mat3 rest = rest_edges_of(l, v), def = edges_of(deformed, v);
                    // cof(F) = cof(D')·Dᵀ/det(D); only its direction matters for normals.
                    glm::mat3 cof_def(glm::cross(def[1], def[2]), glm::cross(def[2], def[0]),
                                      glm::cross(def[0], def[1]));
                    glm::mat3 m = cof_def * glm::transpose(rest);
                    if (glm::determinant(rest) < 0.0f) m = -m;
                    p.normal_matrices[t] = normal_world * m;
                }
    return p;
}

}  // namespace

void apply_deformation(const Lattice& l, std::span<const glm::vec3> deformed,
                       const MeshView& mesh, const VertexOutput& out,
                       const glm::mat4& object_to_world, int threads) {
    check_deformed(l, deformed);
    check_output(out);
    const bool normals = out.normals != nullptr && mesh.normals != nullptr;
    const PreparedLattice p = prepare(l, deformed, object_to_world, normals);
    detail::parallel_for(mesh.vertex_count, threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t v = begin; v < end; ++v) {
            const glm::vec3 grid = p.world_to_grid * (mesh.position(v) - p.origin);
            const CellCoords cc = cell_of(l, grid);
            const int parity = (cc.cell.x + cc.cell.y + cc.cell.z) & 1;
            const TetPick pick = shared::simffd_pick_tet(cc.local, parity);
            const std::uint32_t base = l.vertex_index(cc.cell.x, cc.cell.y, cc.cell.z);
            glm::vec3 x(0.0f);
            for (int a = 0; a < 4; ++a) x += p.world[base + p.corner_step[pick.corners[a]]] * pick.weights[a];
            store(out.positions, out.position_stride, v, x);
            if (normals) {
                const std::size_t tet =
                    std::size_t(l.cell_index(cc.cell.x, cc.cell.y, cc.cell.z)) * kTetsPerCell + std::size_t(pick.tet);
                glm::vec3 n = p.normal_matrices[tet] * mesh.normal(v);
                const float len2 = glm::dot(n, n);
                store(out.normals, out.normal_stride, v, len2 > 0.0f ? n * (1.0f / std::sqrt(len2)) : glm::vec3(0.0f));
            }
        }
    });
}

VertexBinding bind_vertices(const Lattice& l, const MeshView& mesh) {
    VertexBinding b;
    b.vertices.resize(mesh.vertex_count);
    b.weights.resize(mesh.vertex_count);
    b.tets.resize(mesh.vertex_count);
    b.cells.resize(mesh.vertex_count);
    for (std::size_t v = 0; v < mesh.vertex_count; ++v) {
        PointLocation loc = locate_point(l, mesh.position(v));
        b.vertices[v] = loc.vertices;
        b.weights[v] = loc.weights;
        b.tets[v] = std::uint8_t(loc.tet);
        b.cells[v] = l.cell_index(loc.cell.x, loc.cell.y, loc.cell.z);
    }
    return b;
}

void apply_deformation_bound(const Lattice& l, const VertexBinding& b,
                             std::span<const glm::vec3> deformed, const MeshView& mesh,
                             const VertexOutput& out, int threads) {
    check_deformed(l, deformed);
    check_output(out);
    if (b.vertices.size() != mesh.vertex_count) throw Error("binding does not match the mesh");
    const bool normals = out.normals != nullptr && mesh.normals != nullptr;
    detail::parallel_for(mesh.vertex_count, threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t v = begin; v < end; ++v) {
            store(out.positions, out.position_stride, v,
                  interpolate(deformed, b.vertices[v], b.weights[v]));
            if (normals)
                store(out.normals, out.normal_stride, v,
                      shared::simffd_deform_normal(rest_edges_of(l, b.vertices[v]),
                                                   edges_of(deformed, b.vertices[v]),
                                                   mesh.normal(v)));
        }
    });
}

std::vector<float> tet_volumes(const Lattice& l, std::span<const glm::vec3> positions) {
    check_deformed(l, positions);
    std::vector<float> out;
    out.reserve(l.cell_count() * kTetsPerCell);
    for (int k = 0; k < l.cells.z; ++k)
        for (int j = 0; j < l.cells.y; ++j)
            for (int i = 0; i < l.cells.x; ++i)
                for (int t = 0; t < kTetsPerCell; ++t) {
                    glm::uvec4 v = tet_vertices(l, {i, j, k}, t);
                    float rest_sign = glm::determinant(rest_edges_of(l, v)) < 0.0f ? -1.0f : 1.0f;
                    out.push_back(rest_sign * glm::determinant(edges_of(positions, v)) / 6.0f);
                }
    return out;
}

std::size_t count_inverted_tets(const Lattice& l, std::span<const glm::vec3> deformed) {
    std::vector<float> volumes = tet_volumes(l, deformed);
    return std::size_t(std::count_if(volumes.begin(), volumes.end(), [](float v) { return !(v > 0.0f); }));
}

}  // namespace simffd
