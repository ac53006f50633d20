#include <simffd/sheet.hpp>

#include <cmath>
#include <string>

#include <simffd/binding.hpp>
#include <simffd/detail/parallel.hpp>
#include <simffd/detail/shared_math.hpp>
#include <simffd/error.hpp>

namespace simffd {

void validate_sheet_params(const SheetParams& p) {
    if (p.cells_x < 1 || p.cells_x > kMaxCellsPerAxis || p.cells_y < 1 || p.cells_y > kMaxCellsPerAxis)
        throw Error("sheet: cells_x and cells_y must be within 1.." + std::to_string(kMaxCellsPerAxis));
    for (float v : {p.alpha, p.beta, p.temperature_threshold, p.pyrolysis_threshold, p.max_fold,
                    p.lift, p.pull, p.falloff})
        if (!std::isfinite(v)) throw Error("sheet: parameters must be finite");
    for (float v : {p.alpha, p.beta, p.lift, p.pull})
        if (std::abs(v) > kMaxGain) throw Error("sheet: alpha, beta, lift, pull must be within ±1e6");
    if (p.max_fold < 0.0f) throw Error("sheet: max_fold must be >= 0 (0 = no clamp)");
    if (!(p.falloff > 0.0f && p.falloff <= 1000.0f)) throw Error("sheet: falloff must be within (0, 1000] cells");
    if (int(p.window) < 0 || int(p.window) > 1) throw Error("sheet: unknown window");
    if (int(p.axis_policy) < 0 || int(p.axis_policy) > 3) throw Error("sheet: unknown fold-axis policy");
}

void sheet_drive(const Lattice& l, std::span<const glm::vec4> face_values,
                 const SheetParams& p, std::vector<glm::vec2>& drive) {
    if (face_values.size() != proxy_face_count(l, Model::sheet))
        throw Error("sheet: face value count does not match the lattice");
    drive.assign(l.cell_count(), glm::vec2(0.0f));
    for (std::size_t c = 0; c < l.cell_count(); ++c)
        drive[c].x = shared::simffd_drive(face_values[2 * c + kTop], face_values[2 * c + kBottom],
                                          p.alpha, p.beta, p.temperature_threshold,
                                          p.pyrolysis_threshold);
}

void sheet_lattice(const Lattice& l, std::span<const glm::vec2> fold, const SheetParams& p,
                   std::vector<glm::vec3>& deformed, int threads) {
    if (fold.size() != l.cell_count()) throw Error("sheet: one fold value per cell is needed");
    const std::vector<glm::vec3> rest = l.rest_vertices();
    deformed.resize(rest.size());
    const glm::vec3 h = l.cell_size();
    // Every vertex gathers over all cells in ascending cell order (the GPU does the same).
    detail::parallel_for(rest.size(), threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t v = begin; v < end; ++v) {
            glm::vec3 sum(0.0f);
            for (int j = 0; j < l.cells.y; ++j)
                for (int i = 0; i < l.cells.x; ++i) {
                    const float A = fold[l.cell_index(i, j, 0)].x;
                    if (A == 0.0f) continue;
                    const bool along_y = shared::simffd_fold_axis(i, j, int(p.axis_policy), p.seed) == 1;
                    const glm::vec3 u = along_y ? l.frame.y : l.frame.x;
                    const glm::vec3 w = along_y ? l.frame.x : l.frame.y;
                    sum += shared::simffd_fold_displacement(
                        rest[v] - l.cell_center(i, j, 0), u, w, l.frame.z, along_y ? h.x : h.y,
                        A, p.lift, p.pull, p.falloff, int(p.window));
                }
            deformed[v] = rest[v] + sum;
        }
    });
}

}  // namespace simffd
