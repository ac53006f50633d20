// Coupling back to the simulation (DESIGN §8): the map between rest space and the world
// both ways, for arbitrary query points (a simulator's particles, grid cells, probes).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/lattice.hpp>

namespace simffd {

// Forward: rest points → world, by the tetrahedral interpolation of the deformed lattice
// and then object_to_world (points outside the lattice are extrapolated affinely, §2).
void map_rest_to_world(const Lattice& lattice, std::span<const glm::vec3> deformed,
                       const glm::mat4& object_to_world, std::span<const glm::vec3> rest_points,
                       std::span<glm::vec3> world_points, int threads = 0);

// Inverse: world points → rest, through the deformed tetrahedron that contains the point and
// its barycentrics applied to the rest tetrahedron. Built once per deformed lattice (per
// step): a uniform grid over the deformed tets' bounding boxes.
//
// Points outside every deformed tet are reported as outside (inside[i] = 0) and still get a
// rest position: the affine extrapolation of the candidate tet whose smallest barycentric
// coordinate is largest, among the tets of the grid cell nearest the point. For points near
// the lattice that is the nearest tet; far away it is a plausible, continuous-ish guess.
class InverseMap {
public:
    // `deformed`: lattice.vertex_count() positions in lattice (object) space.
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
