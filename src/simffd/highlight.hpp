// Deformation-based visualisation (paper §7.3, issue 14.4; docs/design.md §11): a per-vertex
// scalar passed in the temperature channel is averaged onto the cells of an axis-aligned 3D
// lattice; cells where it is high grow, the rest shrink, eased in over time, optionally
// inside the rest lattice's bounds. The pyrolysis channel is not used, but the averaging
// still drops a triangle with a non-finite value there: pass finite values (zeros, or the
// field again).
#pragma once

#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/export.hpp>
#include <simffd/lattice.hpp>

namespace simffd {

// The relaxation (RelaxParams) runs after this model as after every other: its τ must allow
// the growth (an edge grows up to e^{g/2}; the built-in scene uses τ = 1.8), or it pulls the
// grown cells back. With keep_bounds the boundary vertices are pinned, so any τ keeps them
// on their planes.
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct HighlightParams {
    glm::ivec3 cells{8, 8, 8};   // lattice resolution, 1..128 per axis (kMaxHighlightCellsPerAxis),
                                 //   at most 2^20 cells
    float low = 0.0f;            // field values mapped to v̂ = 0 and 1 (clamped outside);
    float high = 1.0f;           //   the field's range over the mesh, high > low
    float gain = 1.0f;           // log-scale range: a cell's scale is e^{g·(v̂ − ½)}, |g| <= 8
    int radius = 1;              // the cell's mean is over (2r+1)³ cells, r in 0..3
    float ramp_time = 1.0f;      // seconds to ease the growth in, (0, 1e4] (the state's clock cap)
    bool keep_bounds = false;    // the lattice's boundary vertices stay on its rest planes,
                                 //   fitted with no padding (DeformerSettings::padding unused,
                                 //   with explicit_frame too)
};

// The lattice step costs about 4·(n_x + n_y + n_z) reads per lattice vertex (each vertex
// sums its three lattice lines, docs/design.md §11): ~1.4·10⁹ at 128×128×64, the most this
// cap allows within 2^20 cells; the default 8³ is ~7·10⁴.
inline constexpr int kMaxHighlightCellsPerAxis = 128;

// Throws simffd::Error for a parameter out of range.
SIMFFD_API void validate_highlight_params(const HighlightParams& params);

// Per cell (g, 1): the target log-scale (simffd_highlight_target over the cell's
// (2r+1)³ neighbourhood of faces = cells, summed k, j, i ascending) and the clock's rate;
// `face_values` holds one entry per cell. The state follows simffd_highlight_accumulate
// (shaders/highlight_shared.glsl): per cell (running time-mean of g, clock).
SIMFFD_API void highlight_drive(const Lattice& lattice, std::span<const glm::vec4> face_values,
                                const HighlightParams& params, std::vector<glm::vec2>& drive);

// The deformed lattice from the state (per cell (mean g, clock)): every lattice line is
// re-spaced by the scales of its edges (simffd_highlight_coordinate), in the lattice frame.
// The vertices are split between `threads` (0: hardware concurrency); each depends only on
// the state, so the result does not depend on the thread count.
SIMFFD_API void highlight_lattice(const Lattice& lattice, std::span<const glm::vec2> state,
                                  const HighlightParams& params, std::vector<glm::vec3>& deformed,
                                  int threads = 0);

}  // namespace simffd
