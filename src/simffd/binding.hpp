// What is built once per mesh (the OpenSubdiv "Far" part): the triangle → proxy-face bins
// of docs/design.md §3 as a CSR table, and the lattice's springs with a per-vertex adjacency (§6).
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

// match and sheet are driven by the fields (docs/design.md §4, §5); lattice is the plain FFD of
// every DCC tool: the caller sets the deformed lattice (Deformer::set_lattice), no fields;
// highlight grows the cells where a caller's scalar field is high (simffd/highlight.hpp).
// metal is heated metal sagging under gravity (§12, the match's lattice and faces).
// Each model is defined once (simffd/models.hpp).
enum class Model { match, sheet, lattice, highlight, metal };

// Proxy-face numbering. Match: face = 4·k + side, side 0:+x 1:−x 2:+y 3:−y.
// Sheet: face = 2·(i + n_x·j) + side, side 0: top (+z) 1: bottom (−z).
enum MatchSide : int { kPlusX = 0, kMinusX = 1, kPlusY = 2, kMinusY = 3 };
enum SheetSide : int { kTop = 0, kBottom = 1 };
SIMFFD_API std::size_t proxy_face_count(const Lattice& lattice, Model model);

// The fixed reduction order of the per-face averaging (docs/design.md §3), the same on both
// backends: the face-sorted entry table is cut into blocks at every face boundary and at
// every multiple of kAverageBlock entries, so a block holds at most kAverageBlock entries
// of one face. A block is summed by kAverageLanes lanes (lane i takes entries
// begin + i, begin + i + kAverageLanes, ... in that order, at most
// kAverageBlock / kAverageLanes of them) and then by a fixed pairwise tree over the lanes
// (lane i += lane i + s for s = kAverageLanes/2, ..., 1). A face's block sums are reduced
// the same way: lane i sums blocks i, i + kAverageLanes, ... in order, then the tree.
//
// Per-vertex fields are summed in the per-vertex form: a block's Σ_t A_t·(x_a+x_b+x_c)/3
// is Σ_v w_v·x_v with w_v = Σ A_t/3 over the block's triangles t ∋ v (precomputed here,
// in block entry order), which reads each vertex value once instead of once per triangle
// and divides nothing. Lane i takes the block's vertices i, i + kAverageLanes, ... (at
// most 3·kAverageBlock / kAverageLanes), then the same tree. The NaN = no-data rule stays
// exact: a non-finite value makes the block's T or dP/dt sum non-finite (the weights are
// finite and > 0), and such a block is summed again per triangle as above, leaving out
// exactly the triangles with a non-finite vertex value.
//
// Every value is summed relative to its face's reference value x_r (the face's first
// triangle's first vertex, or its first triangle for per-triangle fields; 0 where that is
// no data): a face stores x_r + Σ w·(x − x_r) / Σ A, so a uniform field averages to
// exactly itself (no drive between faces of equal temperature), and the sums are of
// small, centred terms.
inline constexpr std::uint32_t kAverageLanes = 64;
inline constexpr std::uint32_t kAverageBlock = 256;
static_assert(kAverageBlock % kAverageLanes == 0 && kAverageBlock <= 1024);

// CSR: the triangles of face f are triangles[offsets[f] .. offsets[f+1]), in ascending
// order, with their rest-space areas in areas[] and their vertex indices in corners[] at
// the same positions. Blocks (above): block b covers entries [block_starts[b],
// block_starts[b+1]); face f owns blocks block_offsets[f] .. block_offsets[f+1] (none
// when it is empty).
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct SIMFFD_API FaceBins {
    std::vector<std::uint32_t> offsets;
    std::vector<std::uint32_t> triangles;
    std::vector<float> areas;
    std::vector<glm::uvec3> corners;
    std::vector<std::uint32_t> block_starts;   // block_count() + 1
    std::vector<std::uint32_t> block_offsets;  // face_count() + 1
    // The per-vertex form: block b's distinct vertices (ascending) are
    // block_vertices[block_vertex_offsets[b] .. block_vertex_offsets[b+1]) with weights
    // w_v in block_vertex_weights; block_areas[b] is Σ A_t over the block (the
    // per-triangle lane split and tree of its areas).
    std::vector<std::uint32_t> block_vertex_offsets;  // block_count() + 1
    std::vector<std::uint32_t> block_vertices;
    std::vector<float> block_vertex_weights;
    std::vector<float> block_areas;
    std::vector<std::uint32_t> block_faces;  // the face of each block
    std::vector<glm::uvec2> face_refs;       // per face: (reference vertex, reference triangle)
    std::size_t face_count() const { return offsets.empty() ? 0 : offsets.size() - 1; }
    std::size_t block_count() const { return block_starts.empty() ? 0 : block_starts.size() - 1; }
    // The most blocks any one face has (what one lane of the second level loops over is
    // ceil(this / kAverageLanes)), and the most distinct vertices any block has.
    std::uint32_t max_face_blocks() const;
    std::uint32_t max_block_vertices() const;
};

// Cuts the entries of `bins` into blocks and builds their per-vertex tables (from offsets,
// corners and areas); bin_triangles calls it.
SIMFFD_API void build_average_blocks(FaceBins& bins);

// Assign every triangle once to a proxy face (cylindrical map for the match, orthogonal for
// the sheet; end caps and rims left out), docs/design.md §3. The mesh must be valid.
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
