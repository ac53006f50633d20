// Match bending (paper §4, eq. 1–3; docs/design.md §4): per-cell drive from opposing faces, an
// accumulated bend per cell, and the kinematic chain that builds the bent 1×1×N lattice.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/export.hpp>
#include <simffd/lattice.hpp>

namespace simffd {

// Which cross-section slice stays put: the held end (`start`, slice 0), the other end, or
// the middle slice N/2 (rotation applied to both sides: a hot top lifts both ends).
enum class Anchor { start, end, middle };

// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct MatchParams {
    int cells = 20;                       // N of the 1×1×N lattice (paper default)
    float alpha = 4e-4f;                  // rad/s per kelvin of T_i − T_j
    float beta = 0.5f;                    // rad/s per (1/s) of dP/dt_i − dP/dt_j
    float temperature_threshold = 550.0f; // K: both faces at least this hot
    float pyrolysis_threshold = 1e-3f;    // 1/s: both faces at least this active
    float max_angle = 0.0f;               // rad per cell and axis; 0 = no clamp
    // The largest bend strain e = (|θx|·s_x + |θy|·s_y)/(2·h_z) of one cell, the fibre strain
    // its bend would cause about the cross-section's centre (simffd_limit_bend). The cell
    // turns about a pivot moved toward its cooler side (simffd_bend_pivot_offset), so its
    // cooler fibres lengthen by at most τ and its hotter ones shorten by up to 2e − τ: the
    // default 0.3 lets the burning side shrink to half its length (τ = 0.1), well short of
    // inverting a tetrahedron; thick objects bend less per cell. 0 = no limit.
    float max_bend_strain = 0.3f;
    bool instantaneous = false;           // θ = D instead of θ += D·dt (tests, art)
    Anchor anchor = Anchor::start;
};

// Throws simffd::Error for a parameter out of range (cells outside 1..kMaxCellsPerAxis,
// non-finite values, negative thresholds are allowed, negative max_angle is not).
SIMFFD_API void validate_match_params(const MatchParams& params);

// Per cell k: (D of the (+x,−x) pair, D of the (+y,−y) pair) from the proxy-face values.
SIMFFD_API void match_drive(const Lattice& lattice, std::span<const glm::vec4> face_values,
                            const MatchParams& params, std::vector<glm::vec2>& drive);

// Rotation vector of cell k in world axes from its accumulated bend θ = (θx, θy):
// ω = −θy·e_x + θx·e_y, so the part beyond the cell turns toward the hotter face.
SIMFFD_API glm::vec3 match_rotation_vector(const Lattice& lattice, glm::vec2 bend);

// The rest pivot of cell k's rotation: the centre of its cross-section, on the lattice axis.
SIMFFD_API glm::vec3 match_pivot(const Lattice& lattice, int k);

// Where cell k turns for the bend θ: its rest pivot, moved toward the cooler side when the
// bend would stretch the cooler fibres by more than `max_stretch` (simffd_bend_pivot_offset).
SIMFFD_API glm::vec3 match_bent_pivot(const Lattice& lattice, int k, glm::vec2 bend,
                                      float max_stretch);

// The bent lattice: slices built outward from the anchor slice by the chain of per-cell
// rotations about match_bent_pivot (docs/design.md §4). Each slice moves rigidly.
// `max_stretch` is the most a bend may lengthen a fibre: the relaxation's τ in the deformer
// (RelaxParams::tau); a large value (e.g. 1e30) keeps every pivot on the axis.
SIMFFD_API void match_lattice(const Lattice& lattice, std::span<const glm::vec2> bend, Anchor anchor,
                              float max_stretch, std::vector<glm::vec3>& deformed);

// (s_x, s_y) / (2·h_z·max_bend_strain), the simffd_limit_bend argument; zero when off.
SIMFFD_API glm::vec2 match_bend_limits(const Lattice& lattice, const MatchParams& params);

// The anchor slice index, and a per-lattice-vertex pin mask (1 on the anchor slice).
SIMFFD_API int anchor_slice(const Lattice& lattice, Anchor anchor);
SIMFFD_API std::vector<std::uint8_t> match_pinned(const Lattice& lattice, Anchor anchor);

}  // namespace simffd
