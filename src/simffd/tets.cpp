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
    glm::ivec3 cell = glm::clamp(glm::ivec3(glm::floor(grid)), glm::ivec3(0), l.cells - 1);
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

void apply_deformation(const Lattice& l, std::span<const glm::vec3> deformed,
                       const MeshView& mesh, const VertexOutput& out,
                       const glm::mat4& object_to_world, int threads) {
    check_deformed(l, deformed);
    check_output(out);
    const bool normals = out.normals != nullptr && mesh.normals != nullptr;
    const glm::mat3 linear(object_to_world);
    const glm::vec3 translation(object_to_world[3]);
    const glm::mat3 normal_matrix = glm::transpose(glm::inverse(linear));
    detail::parallel_for(mesh.vertex_count, threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t v = begin; v < end; ++v) {
            PointLocation loc = locate_point(l, mesh.position(v));
            glm::vec3 p = interpolate(deformed, loc.vertices, loc.weights);
            store(out.positions, out.position_stride, v, linear * p + translation);
            if (normals) {
                glm::vec3 n = shared::simffd_deform_normal(rest_edges_of(l, loc.vertices),
                                                           edges_of(deformed, loc.vertices),
                                                           mesh.normal(v));
                glm::vec3 nw = normal_matrix * n;
                float len = glm::length(nw);
                store(out.normals, out.normal_stride, v, len > 0.0f ? nw / len : nw);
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
