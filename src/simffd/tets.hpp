// The tetrahedral FFD (docs/design.md §2): each cell split into 5 tetrahedra in two mirrored
// configurations alternating with the parity of i+j+k; points located by closed forms and
// moved by barycentric interpolation of the deformed lattice; normals through cof(F).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/export.hpp>
#include <simffd/lattice.hpp>
#include <simffd/mesh.hpp>

namespace simffd {

inline constexpr int kTetsPerCell = 5;

// Where a rest point sits: its (clamped) cell, the tetrahedron of that cell, the lattice
// vertex indices of the tet's 4 corners and the barycentric weights (which may be negative
// or exceed 1 outside the lattice: affine extrapolation).
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct PointLocation {
    glm::ivec3 cell{0};
    int tet = 0;
    glm::uvec4 vertices{0};
    glm::vec4 weights{0.0f};
};

SIMFFD_API PointLocation locate_point(const Lattice& lattice, glm::vec3 rest_point);

// Lattice vertex indices of tetrahedron `tet` (0..4) of cell (i,j,k).
SIMFFD_API glm::uvec4 tet_vertices(const Lattice& lattice, glm::ivec3 cell, int tet);

// Σ λ_a · deformed[corner_a]. `deformed` holds lattice.vertex_count() positions.
SIMFFD_API glm::vec3 deform_point(const Lattice& lattice, std::span<const glm::vec3> deformed,
                                  glm::vec3 rest_point);

// Deformed unit normal at a rest point: normalize(cof(F)·n) of its tetrahedron.
SIMFFD_API glm::vec3 deform_normal(const Lattice& lattice, std::span<const glm::vec3> deformed,
                                   glm::vec3 rest_point, glm::vec3 rest_normal);

// Where the "apply" stage writes: strided floats (bytes; >= 12, multiple of 4), the
// caller's memory. `normals` may be null (then rest normals are not read either).
//
// Thread safety: a non-owning view of the caller's output arrays; concurrent calls must
// write to disjoint outputs.
struct VertexOutput {
    float* positions = nullptr;
    std::size_t position_stride = 3 * sizeof(float);
    float* normals = nullptr;
    std::size_t normal_stride = 3 * sizeof(float);
};

// The per-vertex tetrahedral interpolation stage: every rest vertex of `mesh` moved by the
// deformed lattice, then by `object_to_world` (normals by its inverse transpose). Runs on
// `threads` threads (0: hardware concurrency); the result does not depend on the count.
SIMFFD_API void apply_deformation(const Lattice& lattice, std::span<const glm::vec3> deformed,
                                  const MeshView& mesh, const VertexOutput& out,
                                  const glm::mat4& object_to_world = glm::mat4(1.0f), int threads = 0);

// The apply kernel in use: "avx2" (8 vertices at a time, chosen at run time where the CPU
// has AVX2) or "scalar". Both produce the same bits for every input. The environment
// variable SIMFFD_APPLY_SIMD=0 forces the scalar kernel; so does set_apply_simd(false)
// (for tests and benchmarks), which returns the previous setting.
SIMFFD_API const char* apply_kernel_name();
SIMFFD_API bool set_apply_simd(bool enabled);

// The alternative measured in bench/: per-vertex locations precomputed once ("binding").
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct VertexBinding {
    std::vector<glm::uvec4> vertices;
    std::vector<glm::vec4> weights;
    std::vector<std::uint8_t> tets;      // tet number in its cell, for normals
    std::vector<std::uint32_t> cells;    // linear cell index
};
SIMFFD_API VertexBinding bind_vertices(const Lattice& lattice, const MeshView& mesh);
SIMFFD_API void apply_deformation_bound(const Lattice& lattice, const VertexBinding& binding,
                                        std::span<const glm::vec3> deformed, const MeshView& mesh,
                                        const VertexOutput& out, int threads = 0);

// Signed volume of each tetrahedron of the lattice (5 per cell, cell-major).
SIMFFD_API std::vector<float> tet_volumes(const Lattice& lattice, std::span<const glm::vec3> positions);

// Number of tetrahedra with det F <= 0 (inverted or flat) in the deformed lattice.
SIMFFD_API std::size_t count_inverted_tets(const Lattice& lattice, std::span<const glm::vec3> deformed);

}  // namespace simffd
