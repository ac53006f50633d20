// The built-in burning simulation: a user of simffd, not part of it (docs/design.md §8).
//
// A deliberately small, deterministic surface model, enough to drive the paper's two
// examples (Melek & Keyser, §4–§6):
//   - per-vertex temperature T (K) and fuel (fraction 0..1) on the surface mesh;
//   - heat diffusion over the surface: a graph Laplacian L over the mesh edges (weights
//     1/L², rest-space lengths), backward Euler over the whole step, (I + D·dt·L)·T' = T,
//     solved by a fixed number of Jacobi sweeps. Every sweep writes each T' as a convex
//     combination of T and neighbours, so the result stays within the range of T for any
//     dt (no stability limit), and the work per step does not depend on the mesh size;
//   - pyrolysis, Arrhenius style: dP/dt = A·exp(−Ea/(R·T))·fuel above an ignition
//     temperature, integrated exactly (fuel·exp(−k·h)) over each reaction substep; the heat
//     released raises T but never past the flame temperature; a vertex whose fuel runs
//     out is charred for good;
//   - a flame in WORLD space: every burning vertex feeds a plume that heats the vertices
//     above it (+z) far more than those below, so the upper side of a horizontal match
//     runs hotter and a match that curls over its own flame heats differently. The
//     positions are the deformed world positions of the latest step (paper §6 coupling).
//     The plume is summed on a bounded world grid (sources clustered to a bounded count,
//     sums at grid points, trilinear per vertex), so its cost is O(V) plus a constant;
//   - flame, igniter and Newton cooling together are a linear relaxation of T, integrated
//     exactly over each reaction substep: stable for any substep length;
//   - char oxidation: a charred vertex keeps glowing while hot and its char burns away,
//     burnt_away() rising from 0 to 1 (see BurnParams::char_oxidation_speed).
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
    // Char oxidation: hot char burns away from both faces at this speed (units/s at the
    // flame temperature, scaled by (T − ignition)/(flame − ignition), 0 below ignition), so
    // burnt_away rises at rate 2·speed/thickness·(1 − burnt_away), thickness being the
    // smallest extent of the rest bounding box. The default eats through a 0.02 cm sheet in
    // a few seconds of glowing, while a 0.22 cm match loses little before its char cools.
    float char_oxidation_speed = 0.006f;  // units/s
    // The flame plume. A burning vertex of (rest) area a and rate r is a source of strength
    // plume_strength·a·r/plume_reference_rate; sources are clustered in world cells. At
    // offset (dx, dy, dz) from a source a vertex receives strength·K, with
    //   dz >= 0: K = exp(−dz/plume_rise)·(w0/w)²·exp(−(dx²+dy²)/(2w²)),  w = w0 + plume_spread·dz
    //   dz <  0: K = exp(dz/plume_drop)·exp(−(dx²+dy²)/(2w0²))
    // (w0 = plume_radius): the flame rises, so what is above a burning region is bathed in
    // it and what is below barely feels it. The exposure E = 1 − exp(−ΣK) heats at
    //   dT/dt = flame_heat_transfer·E·(flame_temperature − T).
    // ΣK is evaluated at the points of a world grid of spacing emitter_cell horizontally and
    // min(emitter_cell, plume_drop) vertically (coarsened until at most 2^18 cells span the
    // world bounding box and at most 2048 hold vertices) and interpolated trilinearly;
    // sources are clustered per grid cell, in coarser blocks when there are more than 1024.
    float flame_temperature = 1150.0f;    // K
    float flame_heat_transfer = 1.0f;     // 1/s at full exposure
    float plume_strength = 10.0f;         // 1/units²
    float plume_reference_rate = 0.1f;    // 1/s
    float plume_radius = 0.35f;           // units: horizontal width at the source
    float plume_spread = 0.25f;           // widening per unit of height
    float plume_rise = 1.5f;              // units: decay length above the source
    float plume_drop = 0.12f;             // units: decay length below the source
    float emitter_cell = 0.0f;            // units: grid spacing; 0 = plume_radius / 2
    // Time stepping. Pyrolysis, flame, igniter, cooling and char oxidation advance in
    // substeps of at most reaction_step seconds, but at most max_substeps per step (beyond
    // that the substeps get longer: still stable, less accurate). Diffusion is one backward
    // Euler step per step(), diffusion_iterations Jacobi sweeps.
    float reaction_step = 0.05f;          // s
    float stability = 0.45f;              // unused since diffusion is implicit; accepted for old scenes
    int max_substeps = 4096;
    int diffusion_iterations = 4;         // 1..64
    int threads = 0;                      // 0 = hardware concurrency; results do not depend on it
    // Heating only (the metal model, docs/design.md §12): no fuel, so no pyrolysis, char,
    // combustion heat or flame plume; the Ignition is a torch whose weight falls off as a
    // Gaussian, exp(−d²/(2·radius²)) out to 3·radius (none beyond: no nearest-vertex
    // fallback); diffusion and cooling as above.
    bool heating_only = false;
};

// An external flame that lights the object for `duration` seconds, heating toward
// `temperature` at heat_transfer·weight (1/s):
//   - `vertices` non-empty: those rest-mesh vertices, weight 1, wherever they move
//     (match_igniter_vertices / sheet_igniter_vertices / auto_ignition);
//   - otherwise a flame held at the world point `point`: every vertex within `radius`
//     (world space) at weight 1 − (d/radius)²; when no vertex is that close, the nearest
//     vertex at weight 1, so a point next to the surface still lights it.
// Scenes serialise point..heat_transfer; `vertices` is for callers that pick vertices.
struct Ignition {
    glm::vec3 point{0.0f};
    float radius = 0.35f;                 // units
    float temperature = 1100.0f;          // K
    float duration = 1.5f;                // s
    float heat_transfer = 4.0f;           // 1/s
    std::vector<std::uint32_t> vertices;  // rest-mesh vertex indices; empty = use point
    // A moving flame (a torch): with travel_time > 0 the point goes from `point` to
    // `path_end` at constant speed over travel_time seconds, then stays there.
    glm::vec3 path_end{0.0f};
    float travel_time = 0.0f;             // s; 0 = a fixed point
};

// Throws simffd::Error for a parameter out of range (non-finite, negative where a rate or
// length, ignition below ambient, ...). The message names the parameter.
void validate_burn_params(const BurnParams& params);
// Checks point..heat_transfer; BurnSim checks `vertices` against its mesh.
void validate_ignition(const Ignition& ignition);

// The point of the mesh's triangles nearest to `point` (same space as the mesh positions;
// ties: the lowest triangle index). O(triangles). Use it to snap a user's --ignite point
// onto the surface; requires a valid mesh (validate_mesh).
glm::vec3 nearest_surface_point(const MeshView& mesh, glm::vec3 point);

// Where to light the built-in models, ON the rest mesh: nearest_surface_point of the
// centre of the +end face of the bounding box along the longest axis (the match head), or
// the vertex nearest to the (min x, min y, mid z) corner (the sheet).
glm::vec3 match_ignition_point(const MeshView& mesh);
glm::vec3 sheet_ignition_point(const MeshView& mesh);

// The igniter vertices of the built-in models, for Ignition::vertices (rest space, sorted,
// never empty):
//   - match: the whole +end of the longest axis, every vertex within end_fraction of the
//     length of the end, as a match head is lit;
//   - sheet: the vertex nearest to the (min x, min y, mid z) corner and every vertex within
//     `radius` of it (a single vertex of a fine sheet is too small a flame to spread).
std::vector<std::uint32_t> match_igniter_vertices(const MeshView& mesh, float end_fraction = 0.03f);
std::vector<std::uint32_t> sheet_igniter_vertices(const MeshView& mesh, float radius = 0.35f);

// `base` (its temperature, duration, ...) with `vertices` set for the model: the match end
// when `match`, else the sheet corner with base.radius. Works for any mesh (third-party
// files included); validate base first (validate_ignition).
Ignition auto_ignition(const MeshView& mesh, bool match, Ignition base = {});

// Wiring, for a caller such as the CLI:
//   - automatic igniter: BurnSim(rest, params, auto_ignition(rest, model == match, scene_ig));
//   - --ignite X,Y,Z (world): ig.point = nearest_surface_point(world_rest_view, {X, Y, Z})
//     with ig.vertices empty; warn when the snap moved it by more than ig.radius;
//   - at the end: !sim.ever_ignited() → warn "nothing ignited" and report "ignited": false
//     (heating_only: some vertex reached ignition_temperature, i.e. the torch took hold).

struct BurnStats {
    float max_temperature = 0.0f;     // K
    float burning_fraction = 0.0f;    // vertices with dP/dt > 0
    float charred_fraction = 0.0f;
    float burnt_away_fraction = 0.0f; // mean burnt_away
    float fuel_left = 0.0f;           // mean fuel
    bool ever_ignited = false;        // some vertex has reached ignition_temperature
    int substeps = 0;                 // reaction substeps of the latest step
    int diffusion_iterations = 0;     // Jacobi sweeps of the latest step
    int plume_sources = 0;            // clustered flame sources of the latest step (<= 1024)
    int plume_points = 0;             // grid points the plume was summed at (<= 8·2048)
};

class BurnSim {
public:
    // Copies the rest mesh. Vertices at the same rest position (split seams) are welded for
    // the simulation, so heat crosses seams; outputs are per original vertex. Throws
    // simffd::Error for a bad mesh, parameter or igniter vertex index.
    BurnSim(const MeshView& rest_mesh, const BurnParams& params, const Ignition& ignition,
            std::uint32_t seed = 0);

    // Advances by dt seconds (any dt > 0: every update is stable). `world_positions` are the
    // deformed world positions of every vertex (vertex_count() entries, the deformer's
    // latest output; the rest mesh at first). Throws simffd::Error for a non-finite
    // position, and if the state ever becomes non-finite ("burn: temperature became
    // non-finite at vertex 17"); the state is then unspecified until reset().
    void step(std::span<const glm::vec3> world_positions, float dt);
    void reset();
    // Replaces the temperature (per original vertex; welded vertices take the value of the
    // first one), e.g. for a preheated start. Throws simffd::Error naming the vertex for a
    // value that is not finite and > 0.
    void set_temperature(std::span<const float> temperature);

    std::size_t vertex_count() const { return node_of_vertex_.size(); }
    std::size_t node_count() const { return node_count_; }
    // Per original vertex, valid until the next step().
    std::span<const float> temperature() const { return temperature_out_; }
    std::span<const float> pyrolysis_rate() const { return rate_out_; }
    std::span<const float> fuel() const { return fuel_out_; }
    std::span<const std::uint8_t> charred() const { return charred_out_; }
    // 0 = intact … 1 = material gone; rises smoothly only once a vertex is charred, never
    // falls (e.g. cut holes where a triangle's vertices are all >= 0.5).
    std::span<const float> burnt_away() const { return burnt_out_; }
    // T and dP/dt as simffd fields (per vertex).
    FieldsView fields() const;
    BurnStats stats() const { return stats_; }
    // Whether any vertex has reached ignition_temperature since the start (or reset()).
    bool ever_ignited() const { return stats_.ever_ignited; }
    double time() const { return time_; }
    const BurnParams& params() const { return params_; }

private:
    void compute_exposure(std::span<const glm::vec3> world_positions);
    void diffuse(float dt);
    void react(float dt);
    void finish_step();
    void write_outputs();

    BurnParams params_;
    Ignition ignition_;
    std::uint32_t seed_;
    // Welded nodes: node_of_vertex_[v] for every original vertex, and the first original
    // vertex of every node.
    std::vector<std::uint32_t> node_of_vertex_;
    std::vector<std::uint32_t> vertex_of_node_;
    std::size_t node_count_ = 0;
    // Graph Laplacian, CSR over nodes: neighbours, weights 1/L² (clamped) and their sums.
    std::vector<std::uint32_t> adj_offsets_, adj_nodes_;
    std::vector<float> adj_weights_, weight_sum_;
    // Jacobi coefficients of the backward Euler diffusion for the step length diffusion_dt_.
    std::vector<float> self_coef_, sweep_weights_;
    float diffusion_dt_ = 0.0f;
    float oxidation_rate_ = 0.0f;  // 2·char_oxidation_speed/thickness, 1/s
    std::vector<std::uint8_t> igniter_nodes_;  // 1 for the nodes of Ignition::vertices
    // State per node.
    std::vector<float> area_, T_, fuel_, fuel0_, burnt_, exposure_, igniter_, rate_;
    std::vector<std::uint8_t> charred_;
    std::vector<glm::vec3> node_world_;
    // Scratch: Jacobi iterates, and the plume grid (per cell: source weight and weighted
    // position, used flags; per point: used flags and sums), cleared after use.
    std::vector<float> iter_a_, iter_b_;
    std::vector<float> cell_weight_, point_sum_;
    std::vector<glm::vec3> cell_position_;
    std::vector<std::uint8_t> cell_used_, point_used_;
    // Outputs per original vertex.
    std::vector<float> temperature_out_, rate_out_, fuel_out_, burnt_out_;
    std::vector<std::uint8_t> charred_out_;
    BurnStats stats_;
    double time_ = 0.0;
};

}  // namespace simffd::burn
