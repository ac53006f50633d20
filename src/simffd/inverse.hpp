// Coupling back to the simulation (docs/design.md §8): the map between rest space and the world
// both ways, for arbitrary query points (a simulator's particles, grid cells, probes).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/export.hpp>
#include <simffd/lattice.hpp>

namespace simffd {

// Forward: rest points → world, by the tetrahedral interpolation of the deformed lattice
// and then object_to_world (points outside the lattice are extrapolated affinely, §2).
// Reentrant: concurrent calls on distinct outputs are safe.
SIMFFD_API void map_rest_to_world(const Lattice& lattice, std::span<const glm::vec3> deformed,
                                  const glm::mat4& object_to_world, std::span<const glm::vec3> rest_points,
                                  std::span<glm::vec3> world_points, int threads = 0);

// The tables an InverseMap searches, as read-only views into it (valid while it lives and
// unchanged by it): built on the CPU once per deformed lattice, evaluated anywhere — the
// Vulkan backend uploads them unchanged and runs the same search in a kernel.
//
// Tets are numbered cell-major: t = kTetsPerCell · lattice.cell_index(i, j, k) + tet, tet
// 0..4 as in tet_vertices(). The grid is uniform over the deformed tets' bounding boxes, in
// object (lattice) space: cell g = (gx, gy, gz) spans grid_origin + g·grid_cell_size ..
// + (g+1)·grid_cell_size and has linear index gx + res.x·(gy + res.y·gz); its tets are
// cell_tets[cell_offsets[c] .. cell_offsets[c+1]) in increasing index (CSR), every tet whose
// box overlaps the cell. Flat tets (det D' = 0) contain nothing and are in no cell.
//
// Thread safety: read-only views; safe to read from any number of threads while the
// InverseMap lives.
struct InverseMapTables {
    glm::mat4 world_to_object{1.0f};           // inverse of the map's object_to_world
    std::span<const glm::vec3> x0;             // per tet: deformed corner 0
    std::span<const glm::mat3> inverse_edges;  // per tet: (D')⁻¹ (zero for a flat tet)
    std::span<const glm::uvec4> tet_vertices;  // per tet: lattice vertex indices
    std::span<const glm::vec3> rest_vertices;  // the rest lattice, lattice.vertex_count()
    glm::vec3 grid_origin{0.0f};
    glm::vec3 grid_cell_size{1.0f};
    glm::ivec3 grid_resolution{1};             // each 1..256
    std::span<const std::uint32_t> cell_offsets;  // res.x·res.y·res.z + 1
    std::span<const std::uint32_t> cell_tets;
};

// Inverse: world points → rest, through the deformed tetrahedron that contains the point and
// its barycentrics applied to the rest tetrahedron. Built once per deformed lattice (per
// step): a uniform grid over the deformed tets' bounding boxes (InverseMapTables).
//
// The search, for object-space point p = world_to_object · world point: its grid cell
// g = simffd_cell_of((p − grid_origin) / grid_cell_size, res) (clamped to the grid), then
// rings r = 0, 1, … of the cells at Chebyshev distance r from g, stopping after the first
// ring whose cells list any tet. Of those candidates the best has the largest smallest
// barycentric coordinate, ties to the lowest tet index (simffd_better_candidate, so the visit
// order does not matter); the point is inside when that is >= SIMFFD_INSIDE_TOLERANCE
// (−1e-5). The rest point is Σ λ_a · rest[vertex_a] of the best tet.
//
// Points outside every deformed tet are reported as outside (inside[i] = 0) and still get a
// rest position: the affine extrapolation of the best candidate of the ring found first.
// For points near the lattice that is the nearest tet; far away it is a plausible,
// continuous-ish guess. A non-finite world point is outside and maps to NaN.
//
// Far points: with the grid box's centre c = grid_origin + h, h = grid_cell_size·res / 2,
// a point p farther than reach = kFarReach · max(h) from c in the max norm (or a finite
// world point whose object-space image overflows float) is first pulled back along the ray
// from c to that distance, p ← c + (p − c)·reach/|p − c|∞, and mapped there. Every finite
// world point therefore gets a finite rest point; far points are always outside. (Without
// this the extrapolation of a point at 1e38 overflowed to NaN.)
//
// Scale: flat tets and singular transforms are judged relative to their size (|det| below
// 1e-10 of the product of the column lengths), the inverses are taken in double, and the
// inside tolerance is on barycentric coordinates: results do not depend on the lattice's
// scale (a lattice spanning 1e14 or 1e-12 maps like one spanning 1).
//
// Thread safety: an InverseMap is immutable after construction; map(), map_batch() and
// tables() may be called from any number of threads at once.
class SIMFFD_API InverseMap {
public:
    // Far points are pulled back to this many half-extents of the grid box (see above).
    static constexpr float kFarReach = 1e4f;

    // `deformed`: lattice.vertex_count() positions in lattice (object) space. Throws
    // simffd::Error when `deformed` has the wrong size, or object_to_world is not finite or
    // singular (relative to its scale; also when its inverse does not fit a float).
    InverseMap(const Lattice& lattice, std::span<const glm::vec3> deformed,
               const glm::mat4& object_to_world = glm::mat4(1.0f));

    // Returns true when `world_point` lies in a deformed tet (within a relative tolerance of
    // 1e-5 in barycentric coordinates); writes the rest point either way.
    bool map(glm::vec3 world_point, glm::vec3& rest_point) const;

    // Batch form; `inside` may be empty. Thread count does not change results.
    void map_batch(std::span<const glm::vec3> world_points, std::span<glm::vec3> rest_points,
                   std::span<std::uint8_t> inside, int threads = 0) const;

    std::size_t tet_count() const { return x0_.size(); }
    glm::ivec3 grid_resolution() const { return grid_res_; }
    // Read-only views of every table the search uses (see InverseMapTables).
    InverseMapTables tables() const;

private:
    struct Hit {
        std::uint32_t tet;
        glm::vec4 weights;
    };
    Hit locate(glm::vec3 p, bool& inside) const;

    glm::mat4 world_to_object_;
    std::vector<glm::vec3> x0_;            // per tet: deformed corner 0
    std::vector<glm::mat3> inverse_edges_; // per tet: (D')⁻¹
    std::vector<glm::uvec4> vertices_;     // per tet: lattice vertex indices
    std::vector<glm::vec3> rest_;          // rest lattice
    glm::vec3 grid_lo_{0.0f}, grid_cell_{1.0f};
    glm::ivec3 grid_res_{1};
    std::vector<std::uint32_t> grid_offsets_, grid_tets_;  // CSR: grid cell → tets
};

}  // namespace simffd
