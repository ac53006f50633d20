// The proxy lattice (docs/design.md §1): a frame, extents and a resolution in cells, and fitting one
// to a mesh in rest space.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/export.hpp>
#include <simffd/mesh.hpp>

namespace simffd {

// Largest lattice simffd accepts: per axis, and in total cells.
inline constexpr int kMaxCellsPerAxis = 1024;
inline constexpr std::size_t kMaxCells = std::size_t(1) << 20;
// Largest |gain| (alpha, beta, lift, pull) the models accept.
inline constexpr float kMaxGain = 1e6f;

// An orthonormal, right-handed frame.
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct Frame {
    glm::vec3 origin{0.0f};
    glm::vec3 x{1.0f, 0.0f, 0.0f};
    glm::vec3 y{0.0f, 1.0f, 0.0f};
    glm::vec3 z{0.0f, 0.0f, 1.0f};
};

// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
// Its const members are pure functions of it.
struct SIMFFD_API Lattice {
    Frame frame;
    glm::vec3 extent{1.0f};   // s_x, s_y, s_z (> 0)
    glm::ivec3 cells{1};      // n_x, n_y, n_z (>= 1)

    std::size_t vertex_count() const {
        return std::size_t(cells.x + 1) * std::size_t(cells.y + 1) * std::size_t(cells.z + 1);
    }
    std::size_t cell_count() const {
        return std::size_t(cells.x) * std::size_t(cells.y) * std::size_t(cells.z);
    }
    glm::vec3 cell_size() const { return extent / glm::vec3(cells); }
    // i + (n_x+1)·(j + (n_y+1)·k)
    std::uint32_t vertex_index(int i, int j, int k) const {
        return std::uint32_t(i + (cells.x + 1) * (j + (cells.y + 1) * k));
    }
    std::uint32_t cell_index(int i, int j, int k) const {
        return std::uint32_t(i + cells.x * (j + cells.y * k));
    }
    // Rest position of vertex (i,j,k), and the centre of cell (i,j,k).
    glm::vec3 rest_vertex(int i, int j, int k) const;
    glm::vec3 cell_center(int i, int j, int k) const;
    // All rest vertices in index order.
    std::vector<glm::vec3> rest_vertices() const;
    // A rest-space point in grid coordinates: ((p−o)·e_a)·(1/h_a), so cell (i,j,k) spans
    // [i,i+1]×[j,j+1]×[k,k+1]. Computed by the shared simffd_to_grid, exactly as every
    // apply kernel and shader computes it (a point on a lattice plane lands in the same cell
    // everywhere).
    glm::vec3 to_grid(glm::vec3 p) const;
    // Axis a of the grid map: e_a in xyz, 1/h_a in w (what simffd_to_grid takes).
    glm::vec4 grid_axis(int a) const;
};

// Throws simffd::Error unless the frame's origin is finite and its axes orthonormal and
// right-handed (to 1e-4).
SIMFFD_API void validate_frame(const Frame& frame);

// Throws simffd::Error unless the frame is valid (validate_frame), extents are
// positive and finite, and the resolution is within 1..kMaxCellsPerAxis and kMaxCells.
SIMFFD_API void validate_lattice(const Lattice& lattice);

// The mesh's bounding box in `frame`, grown on every side by padding × its largest extent.
Lattice fit_lattice(const MeshView& mesh, const Frame& frame, glm::ivec3 cells,
                    float padding = 0.01f);

// Match model: e_z along the longest axis-aligned extent, e_x/e_y the other two in cyclic
// order (a match along world x gets e_y = world z, "up"); resolution (1,1,cells).
SIMFFD_API Lattice fit_match_lattice(const MeshView& mesh, int cells, float padding = 0.01f);

// Sheet model: e_z along the shortest extent; resolution (cells_x, cells_y, 1).
SIMFFD_API Lattice fit_sheet_lattice(const MeshView& mesh, int cells_x, int cells_y,
                                     float padding = 0.01f);

}  // namespace simffd
