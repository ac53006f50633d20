// Heated metal that sags (issue 14.3; docs/design.md §12): a bar held at one end, each cell's
// gravity bending moment from the weight it carries, a yield strength falling with
// temperature, and a plastic bend (never springing back) where the moment exceeds the cell's
// yield moment. The 1×1×N lattice, its faces, pins and kinematic chain are the match's.
#pragma once

#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/export.hpp>
#include <simffd/lattice.hpp>
#include <simffd/match.hpp>

namespace simffd {

struct Binding;

// Units: SI (kg, m, s, K, Pa); the mesh's lengths are converted by meters_per_unit.
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct MetalParams {
    int cells = 20;                          // N of the 1×1×N lattice along the bar
    float density = 7850.0f;                 // kg/m³ (steel)
    glm::vec3 gravity{0.0f, 0.0f, -9.81f};   // m/s², OBJECT space (the app's world up is +z)
    float tip_load = 0.0f;                   // kg hung from the free end (0: its own weight only)
    float yield_strength = 250.0e6f;         // σ_0, Pa at reference_temperature (mild steel)
    float reference_temperature = 293.15f;   // K: full strength at and below
    float softening_temperature = 1300.0f;   // K: σ_y reaches min_yield_fraction·σ_0
    float min_yield_fraction = 0.02f;        // σ_y(T >= T_soft)/σ_0, in (0, 1]
    float plastic_rate = 0.02f;              // rad/s of bend per unit of (risk − 1)
    float max_angle = 0.3f;                  // rad of plastic bend per cell; 0 = no cap
    float meters_per_unit = 0.01f;           // mesh units → m (the built-in meshes are in cm)
    Anchor anchor = Anchor::start;           // the held end (the pin with both_ends): start or end
    // Both ends held: a pin at the anchor end, a roller at the other (simply supported);
    // tip_load then hangs at mid-span.
    bool both_ends = false;
};

// Throws simffd::Error for a parameter out of range; the message names it.
SIMFFD_API void validate_metal_params(const MetalParams& params);

// Per cell (M, W, b̂x, b̂y) from the rest mesh and lattice (metal_shared.glsl), b̂ the way the
// part beyond the cell turns: ĝ held at one end (a hogging moment), −ĝ with both ends held
// (sagging: the far part turns up, the roller's turn brings it down onto its support). The mesh's
// volume V (divergence theorem) spread uniformly over its extent along e_z (λ = ρ·V/L kg/m),
// plus tip_load at the free end of that extent; M at cell k's pivot = |g⊥|·Σ m·(lever arm)
// over everything between the pivot and the free end (both_ends: the moment of a beam on
// supports at both ends of the extent, from the reactions, tip_load at mid-span); W = b_x·b_y·(|ĝx|·b_x + |ĝy|·b_y)/6
// with b the mesh's cross-section extents (b_x·b_y²/6 for a load along e_y). Throws
// simffd::Error for a mesh that is not a closed solid (its volume depends on the origin or
// the axis, or is below 1e-6 of its box's), has no cross-section, or gives a cell whose M, W
// or yield moment σ_y·W is out of float's range (the message names the cell).
SIMFFD_API std::vector<glm::vec4> metal_cell_data(const MeshView& mesh, const Lattice& lattice,
                                                  const MetalParams& params);

// Per cell: the cell temperature (K) from its four side faces (ambient reference_temperature
// where none has data), and the fracture risk r = |M|/M_y(T).
SIMFFD_API void metal_cell_temperatures(const Lattice& lattice, std::span<const glm::vec4> face_values,
                                        const MetalParams& params, std::vector<float>& temperature);
SIMFFD_API void metal_risk(const Binding& binding, std::span<const glm::vec4> face_values,
                           const MetalParams& params, std::vector<float>& risk);

// The deformed lattice: the match's chain of per-cell bends from the anchor slice
// (match_lattice); with both_ends, then turned rigidly about the anchor slice's centre so the
// far end's centre is back on its support line (simffd_metal_roller_turn). `down` is ±the
// unit load direction in (e_x, e_y), cell_data's (b̂x, b̂y) (the turn's sign does not depend on it).
SIMFFD_API void metal_lattice(const Lattice& lattice, std::span<const glm::vec2> bend, Anchor anchor,
                              bool both_ends, glm::vec2 down, std::vector<glm::vec3>& deformed);

// Per cell plastic bend rate (dθx/dt, dθy/dt) = plastic_rate·max(0, r − 1)·ĝ (StageData::drive).
SIMFFD_API void metal_drive(const Binding& binding, std::span<const glm::vec4> face_values,
                            const MetalParams& params, std::vector<glm::vec2>& drive);

}  // namespace simffd
