// Sheet crumpling (paper §5, eq. 4–6; docs/design.md §5; issue 13): per-cell drive from top and
// bottom faces, an accumulated fold per cell, and the lattice deformed from it by one of
//  - method fold, fold_mode literal: eq. 4–6 as docs/design.md §5 reads them (a lift that grows
//    with the distance along the axis: the paper's form, kept reproducible bit for bit);
//  - method fold, fold_mode hinge: a local rotation about each cell's fold axis that fades
//    along the axis as well as across it (issue 13.1), axes at any angle;
//  - method springs: the paper's §3 alternative, the fold state as fibre contraction of the
//    hotter face's springs, simulated toward equilibrium (issue 13.2).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/binding.hpp>
#include <simffd/export.hpp>
#include <simffd/lattice.hpp>

namespace simffd {

// random: e_x or e_y by a hash; angle: any direction in the plane by a hash (issue 13.1).
enum class FoldAxisPolicy { alternate = 0, x = 1, y = 2, random = 3, angle = 4 };  // = SIMFFD_AXIS_*
enum class FoldWindow { cosine = 0, gaussian = 1 };                       // = SIMFFD_WINDOW_*
enum class FoldMode { literal = 0, hinge = 1 };                           // = SIMFFD_FOLD_*
enum class SheetMethod { fold = 0, springs = 1 };                         // = SIMFFD_SHEET_*

// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct SheetParams {
    int cells_x = 16;
    int cells_y = 16;
    float alpha = 4e-4f;                  // 1/s per kelvin of T_top − T_bottom
    float beta = 0.5f;                    // 1/s per (1/s) of dP/dt difference
    float temperature_threshold = 500.0f; // K
    float pyrolysis_threshold = 1e-3f;    // 1/s
    float max_fold = 0.0f;                // |A| clamp per cell; 0 = no clamp
    bool instantaneous = false;
    float lift = 0.6f;                    // λ: curl toward the hotter side (paper's α, eq. 5)
    float pull = 0.3f;                    // μ: pull toward the axis (paper's β, eq. 6)
    float falloff = 1.5707963f;           // f, window half-width in cells (π/2)
    FoldWindow window = FoldWindow::cosine;
    FoldAxisPolicy axis_policy = FoldAxisPolicy::alternate;
    std::uint32_t seed = 0;               // for FoldAxisPolicy::random and ::angle
    // Issue 13. The library defaults keep eq. 4–6 as printed (literal folds).
    SheetMethod method = SheetMethod::fold;
    FoldMode fold_mode = FoldMode::literal;
    float reach = 2.0f;                   // f_u: hinge window half-width along the axis, cells
    float sink = 0.53f;                   // hinge: the fold's window sinks by sink·h_v·λ·A·w·w
                                          // (0.53: zero mean lift for the cosine window, f = π/2)
    // Spring model: a vertex's in-plane rest lengths shrink by s = clamp(κ·mean(±A), 0, s_max)
    // over its incident cells (+A on the top layer, −A on the bottom: the hotter face), and
    // `spring_iterations` Jacobi sweeps per step move the lattice toward those lengths,
    // starting from the previous step's result (so the sheet settles over the frames).
    float contraction = 1.0f;             // κ, per unit of accumulated fold
    float max_contraction = 0.5f;         // s_max, in [0, 0.9]
    int spring_iterations = 32;           // per step, even, 2..4096
};

SIMFFD_API void validate_sheet_params(const SheetParams& params);

// Per cell i: (D_i, 0) from its top and bottom faces.
SIMFFD_API void sheet_drive(const Lattice& lattice, std::span<const glm::vec4> face_values,
                            const SheetParams& params, std::vector<glm::vec2>& drive);

// Method fold: r'_j = r_j + Σ_i term_i(r_j) over the cells i within reach, from the rest
// lattice (never incremental). `fold` holds A_i in .x per cell. Literal mode with an
// axis-aligned policy: term = A_i·|a|·w(b̃)·(λ·n − μ·b̃·v_i) (docs/design.md §5); hinge mode or the
// angle policy: simffd_sheet_fold_term (shaders/simffd_shared.glsl).
SIMFFD_API void sheet_lattice(const Lattice& lattice, std::span<const glm::vec2> fold,
                   const SheetParams& params, std::vector<glm::vec3>& deformed, int threads = 0);

// Per lattice vertex: the in-plane fibre contraction s of the spring model from the folds.
SIMFFD_API void sheet_contraction(const Lattice& lattice, std::span<const glm::vec2> fold,
                       const SheetParams& params, std::vector<float>& contraction);

// Method springs: `positions` (the previous step's lattice; the rest lattice after reset)
// takes params.spring_iterations Jacobi sweeps toward the contracted rest lengths over the
// springs' adjacency (two buffers, gathered per vertex, deterministic).
SIMFFD_API void sheet_springs(const Lattice& lattice, const Springs& springs, std::span<const glm::vec2> fold,
                   const SheetParams& params, std::vector<glm::vec3>& positions, int threads = 0);

}  // namespace simffd
