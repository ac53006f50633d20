// Sheet crumpling (paper §5, eq. 4–6; DESIGN §5): per-cell drive from top and bottom faces,
// an accumulated fold per cell, and every lattice vertex moved by the sum over all cells.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/export.hpp>
#include <simffd/lattice.hpp>

namespace simffd {

enum class FoldAxisPolicy { alternate = 0, x = 1, y = 2, random = 3 };  // = SIMFFD_AXIS_*
enum class FoldWindow { cosine = 0, gaussian = 1 };                       // = SIMFFD_WINDOW_*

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
    std::uint32_t seed = 0;               // for FoldAxisPolicy::random
};

SIMFFD_API void validate_sheet_params(const SheetParams& params);

// Per cell i: (D_i, 0) from its top and bottom faces.
SIMFFD_API void sheet_drive(const Lattice& lattice, std::span<const glm::vec4> face_values,
                            const SheetParams& params, std::vector<glm::vec2>& drive);

// r'_j = r_j + Σ_i A_i·|a|·w(b̃)·(λ·n − μ·b̃·v_i) over all cells i, from the rest lattice
// (never incremental). `fold` holds A_i in .x per cell.
SIMFFD_API void sheet_lattice(const Lattice& lattice, std::span<const glm::vec2> fold,
                              const SheetParams& params, std::vector<glm::vec3>& deformed, int threads = 0);

}  // namespace simffd
