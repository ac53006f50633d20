// Smooth vertex normals of the deformed surface (docs/design.md §2, the rendering default): each
// vertex's normal is the normalized sum of its corners' edge cross products — area-weighted
// triangle normals — gathered in a fixed order from a vertex → corner table built once from
// the rest mesh. A gather, no atomics: the CPU and the Vulkan backend sum the same terms in
// the same order (shaders/normals.comp is the GPU half).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/export.hpp>
#include <simffd/mesh.hpp>

namespace simffd {

// How the deformed normals are made.
enum class NormalMode {
    smooth,  // from the deformed triangles (area-weighted per vertex): follow the surface
    tet,     // cof(F)·n of the vertex's tetrahedron: exact for the lattice map, but
             // discontinuous across tetrahedron faces (stripes on flat regions)
};

// CSR table: the corners of vertex v are corners[offsets[v] .. offsets[v+1]), in triangle
// order; a corner is the (next, prev) pair of the triangle's other two vertices, so that
// (p_next − p_v) × (p_prev − p_v) follows the triangle's winding.
//
// Thread safety: plain data with no hidden state; concurrent reads are safe.
struct VertexCorners {
    std::vector<std::uint32_t> offsets;  // vertex_count + 1
    std::vector<glm::uvec2> corners;     // 3 per triangle
    std::size_t vertex_count() const { return offsets.empty() ? 0 : offsets.size() - 1; }
};

// Built once from a validated rest mesh. The mesh's rest normals decide each vertex's side:
// where one points against the rest winding's normal, that vertex's corners are stored as
// (prev, next), so a mesh wound against its normals still gets normals on their side.
SIMFFD_API VertexCorners build_vertex_corners(const MeshView& rest);

// out[v] = normalize(Σ corner terms at the world positions) (negated when object_to_world
// mirrors); where that sum vanishes, the rest normal mapped by object_to_world's inverse
// transpose. `world_positions` and `out` have one entry per vertex of `rest`. Results do not
// depend on the thread count (0 = hardware concurrency).
SIMFFD_API void smooth_normals(const VertexCorners& corners, std::span<const glm::vec3> world_positions,
                               const MeshView& rest, const glm::mat4& object_to_world,
                               std::span<glm::vec3> out, int threads = 0);

// ±1: the sign of det(object_to_world's upper 3×3) — cross products of mirrored edges point
// inward, so smooth normals are flipped back.
SIMFFD_API float normal_orientation(const glm::mat4& object_to_world);

}  // namespace simffd
