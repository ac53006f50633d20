// The built-in burning simulation: a user of simffd, not part of it (DESIGN §8).
//
// A deliberately small, deterministic surface model, enough to drive the paper's two
// examples (Melek & Keyser, §4–§6):
//   - per-vertex temperature T (K) and fuel (fraction 0..1) on the surface mesh;
//   - heat diffusion over the surface: a graph Laplacian over the mesh edges (rest-space
//     lengths), explicit, substepped for stability;
//   - pyrolysis, Arrhenius style: dP/dt = A·exp(−Ea/(R·T))·fuel above an ignition
//     temperature; fuel −= dP/dt·dt; a vertex whose fuel runs out is charred for good;
//   - a flame in WORLD space: every burning vertex feeds a plume that heats the vertices
//     above it (+z) far more than those below, so the upper side of a horizontal match
//     runs hotter and a match that curls over its own flame heats differently. The
//     positions are the deformed world positions of the latest step (paper §6 coupling);
//   - Newton cooling to ambient, and an igniter (an external flame) for the first seconds.
// Units: kelvin, seconds, mesh length units (the built-in meshes are in cm).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/fields.hpp>
#include <simffd/mesh.hpp>

namespace simffd::burn {

struct BurnParams {
    // Material and ambient.
    float ambient_temperature = 293.15f;  // K
    float initial_fuel = 1.0f;            // fraction of burnable material, 0..1
    float fuel_noise = 0.05f;             // relative per-vertex fuel variation (seeded hash)
    float diffusivity = 0.004f;           // units²/s, surface heat diffusion
    float cooling_rate = 0.12f;           // 1/s, Newton cooling toward ambient
    // Pyrolysis: dP/dt = A·exp(−Ea/(R·T))·fuel when T >= ignition_temperature.
    float ignition_temperature = 520.0f;  // K
    float pre_exponential = 6.0e4f;       // A, 1/s
    float activation_energy = 1.0e5f;     // Ea, J/mol
    float gas_constant = 8.314f;          // R, J/(mol·K)
    float char_fuel = 0.02f;              // fuel at or below which a vertex is charred
    float combustion_heat = 150.0f;       // K per unit of fuel burnt, released in place
    // The flame plume. A burning vertex of (rest) area a and rate r is a source of strength
    // plume_strength·a·r/plume_reference_rate; sources are clustered in world cells. At
    // offset (dx, dy, dz) from a source a vertex receives strength·K, with
    //   dz >= 0: K = exp(−dz/plume_rise)·(w0/w)²·exp(−(dx²+dy²)/(2w²)),  w = w0 + plume_spread·dz
    //   dz <  0: K = exp(dz/plume_drop)·exp(−(dx²+dy²)/(2w0²))
    // (w0 = plume_radius): the flame rises, so what is above a burning region is bathed in
    // it and what is below barely feels it. The exposure E = 1 − exp(−ΣK) heats at
    //   dT/dt = flame_heat_transfer·E·(flame_temperature − T).
    float flame_temperature = 1150.0f;    // K
    float flame_heat_transfer = 1.0f;     // 1/s at full exposure
    float plume_strength = 10.0f;         // 1/units²
    float plume_reference_rate = 0.1f;    // 1/s
    float plume_radius = 0.35f;           // units: horizontal width at the source
    float plume_spread = 0.25f;           // widening per unit of height
    float plume_rise = 1.5f;              // units: decay length above the source
    float plume_drop = 0.12f;             // units: decay length below the source
    float emitter_cell = 0.0f;            // units: source clustering; 0 = plume_radius / 2
    // Time stepping: pyrolysis, flame, igniter and cooling every reaction_step seconds at
    // most; explicit diffusion substeps inside each so that
    // dt_sub·diffusivity·max_i Σ_j w_ij <= stability (w_ij = 1/L², L the rest edge length).
    float reaction_step = 0.05f;          // s
    float stability = 0.45f;
    int max_substeps = 4096;
    int threads = 0;                      // 0 = hardware concurrency; results do not depend on it
};

// An external flame that lights the object: for `duration` seconds it heats every vertex
// within `radius` (world space) of `point` toward `temperature`.
struct Ignition {
    glm::vec3 point{0.0f};
    float radius = 0.35f;                 // units
    float temperature = 1100.0f;          // K
    float duration = 1.5f;                // s
    float heat_transfer = 4.0f;           // 1/s
};

// Throws simffd::Error for a parameter out of range (non-finite, negative where a rate or
// length, ignition below ambient, ...). The message names the parameter.
void validate_burn_params(const BurnParams& params);
void validate_ignition(const Ignition& ignition);

// Where to light the built-in models, from the rest mesh: the match head (the +x end of
// the longest axis) or the sheet's (min x, min y) corner, at mid height.
glm::vec3 match_ignition_point(const MeshView& mesh);
glm::vec3 sheet_ignition_point(const MeshView& mesh);

struct BurnStats {
    float max_temperature = 0.0f;     // K
    float burning_fraction = 0.0f;    // vertices with dP/dt > 0
    float charred_fraction = 0.0f;
    float fuel_left = 0.0f;           // mean fuel
    int substeps = 0;                 // diffusion substeps of the latest step (all)
};

class BurnSim {
public:
    // Copies the rest mesh. Vertices at the same rest position (split seams) are welded for
    // the simulation, so heat crosses seams; outputs are per original vertex.
    BurnSim(const MeshView& rest_mesh, const BurnParams& params, const Ignition& ignition,
            std::uint32_t seed = 0);

    // Advances by dt seconds. `world_positions` are the deformed world positions of every
    // vertex (vertex_count() entries, the deformer's latest output; the rest mesh at first).
    void step(std::span<const glm::vec3> world_positions, float dt);
    void reset();

    std::size_t vertex_count() const { return node_of_vertex_.size(); }
    std::size_t node_count() const { return node_count_; }
    // Per original vertex, valid until the next step().
    std::span<const float> temperature() const { return temperature_out_; }
    std::span<const float> pyrolysis_rate() const { return rate_out_; }
    std::span<const float> fuel() const { return fuel_out_; }
    std::span<const std::uint8_t> charred() const { return charred_out_; }
    // T and dP/dt as simffd fields (per vertex).
    FieldsView fields() const;
    BurnStats stats() const { return stats_; }
    double time() const { return time_; }
    const BurnParams& params() const { return params_; }

private:
    void compute_exposure(std::span<const glm::vec3> world_positions);
    void write_outputs(std::span<const float> step_rate);

    BurnParams params_;
    Ignition ignition_;
    std::uint32_t seed_;
    // Welded nodes: node_of_vertex_[v] for every original vertex, and the first original
    // vertex of every node.
    std::vector<std::uint32_t> node_of_vertex_;
    std::vector<std::uint32_t> vertex_of_node_;
    std::size_t node_count_ = 0;
    // Graph Laplacian, CSR over nodes: neighbours and weights 1/L² (clamped).
    std::vector<std::uint32_t> adj_offsets_, adj_nodes_;
    std::vector<float> adj_weights_;
    float max_weight_sum_ = 0.0f;
    // State per node.
    std::vector<float> area_, T_, fuel_, fuel0_, T_scratch_, exposure_, igniter_, rate_;
    std::vector<std::uint8_t> charred_;
    std::vector<glm::vec3> node_world_;
    // Outputs per original vertex.
    std::vector<float> temperature_out_, rate_out_, fuel_out_;
    std::vector<std::uint8_t> charred_out_;
    BurnStats stats_;
    double time_ = 0.0;
};

}  // namespace simffd::burn
