// What is built once per mesh (the OpenSubdiv "Far" part): the triangle → proxy-face bins
// of DESIGN §3 as a CSR table, and the lattice's springs with a per-vertex adjacency (§6).
// Both backends consume these tables unchanged.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/export.hpp>
#include <simffd/lattice.hpp>
#include <simffd/mesh.hpp>

namespace simffd {

enum class Model { match, sheet };

// Proxy-face numbering. Match: face = 4·k + side, side 0:+x 1:−x 2:+y 3:−y.
// Sheet: face = 2·(i + n_x·j) + side, side 0: top (+z) 1: bottom (−z).
enum MatchSide : int { kPlusX = 0, kMinusX = 1, kPlusY = 2, kMinusY = 3 };
enum SheetSide : int { kTop = 0, kBottom = 1 };
SIMFFD_API std::size_t proxy_face_count(const Lattice& lattice, Model model);

// CSR: the triangles of face f are triangles[offsets[f] .. offsets[f+1]), in ascending
// order, with their rest-space areas in areas[] at the same positions.
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct FaceBins {
    std::vector<std::uint32_t> offsets;
    std::vector<std::uint32_t> triangles;
    std::vector<float> areas;
    std::size_t face_count() const { return offsets.empty() ? 0 : offsets.size() - 1; }
};

// Assign every triangle once to a proxy face (cylindrical map for the match, orthogonal for
// the sheet; end caps and rims left out), DESIGN §3. The mesh must be valid.
SIMFFD_API FaceBins bin_triangles(const MeshView& mesh, const Lattice& lattice, Model model);

// The unique edges of the lattice's tetrahedra, with rest lengths, and for every lattice
// vertex the springs touching it: neighbours[offsets[v] .. offsets[v+1]) are the other
// ends, rest_lengths the matching L0, in ascending neighbour order.
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct Springs {
    std::vector<glm::uvec2> edges;
    std::vector<float> edge_rest_lengths;
    std::vector<std::uint32_t> offsets;
    std::vector<std::uint32_t> neighbours;
    std::vector<float> rest_lengths;
};
SIMFFD_API Springs build_springs(const Lattice& lattice);

}  // namespace simffd
