#include <simffd/sheet.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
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

namespace {

// simffd_window is a pure function of b̃ (f and the shape fixed per call): a small
// direct-mapped memo returns the very value it would, without another cos().
class WindowMemo {
public:
    WindowMemo(float falloff, int shape) : falloff_(falloff), shape_(shape) {}
    float operator()(float b) {
        const std::uint32_t bits = glm::floatBitsToUint(b);
        Entry& e = entries_[(bits * 2654435761u) >> (32 - kBits)];
        if (!e.valid || e.bits != bits) e = {bits, shared::simffd_window(b, falloff_, shape_), true};
        return e.w;
    }

private:
    static constexpr int kBits = 7;
    struct Entry {
        std::uint32_t bits = 0;
        float w = 0.0f;
        bool valid = false;
    };
    float falloff_;
    int shape_;
    Entry entries_[1 << kBits];
};

}  // namespace

void sheet_lattice(const Lattice& l, std::span<const glm::vec2> fold, const SheetParams& p,
                   std::vector<glm::vec3>& deformed, int threads) {
    if (fold.size() != l.cell_count()) throw Error("sheet: one fold value per cell is needed");
    const std::vector<glm::vec3> rest = l.rest_vertices();
    deformed.resize(rest.size());
    const glm::vec3 h = l.cell_size();
    const int nx = l.cells.x, ny = l.cells.y;

    // Every vertex gathers over all cells in ascending cell order (the GPU does the same),
    // r'_j = r_j + Σ_i term_i. A cell whose window is 0 at a vertex adds exactly +0 (and the
    // sum, starting at +0, is never −0), so leaving such cells out changes no bit. Which
    // cells can have w ≠ 0 follows from b̃ = (r − c)·v / h_v: cells folding about e_x
    // (v = e_y) only in a few rows near the vertex, those about e_y in a few columns.
    struct Cell {
        glm::vec3 center;
        float fold;
        bool along_y;
        double beta;  // c·v / h_v, exactly (double) from the float inputs
    };
    std::vector<Cell> cells(l.cell_count());
    double max_norm = 0.0;  // max ‖·‖₁ of the rest vertices and centres, for the error bound
    for (const glm::vec3& r : rest)
        max_norm = std::max(max_norm, double(std::abs(r.x)) + std::abs(r.y) + std::abs(r.z));
    const auto dot_d = [](glm::vec3 a, glm::vec3 b) {
        return double(a.x) * b.x + double(a.y) * b.y + double(a.z) * b.z;
    };
    constexpr double kInf = std::numeric_limits<double>::infinity();
    // Per row (e_x folds) and per column (e_y folds): the range of β over its active cells.
    std::vector<glm::dvec2> row_beta(std::size_t(ny), glm::dvec2(kInf, -kInf));
    std::vector<glm::dvec2> col_beta(std::size_t(nx), glm::dvec2(kInf, -kInf));
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            Cell& c = cells[l.cell_index(i, j, 0)];
            c.center = l.cell_center(i, j, 0);
            c.fold = fold[l.cell_index(i, j, 0)].x;
            c.along_y = shared::simffd_fold_axis(i, j, int(p.axis_policy), p.seed) == 1;
            c.beta = c.along_y ? dot_d(c.center, l.frame.x) / h.x : dot_d(c.center, l.frame.y) / h.y;
            max_norm = std::max(max_norm, double(std::abs(c.center.x)) + std::abs(c.center.y) + std::abs(c.center.z));
            if (c.fold == 0.0f) continue;
            glm::dvec2& range = c.along_y ? col_beta[std::size_t(i)] : row_beta[std::size_t(j)];
            range = glm::dvec2(std::min(range.x, c.beta), std::max(range.y, c.beta));
        }
    // w ≠ 0 needs |b̃| < f (cosine) or |b̃/f| < 2 (Gaussian), in float. The float b̃ is within
    // δ of the exact value: the subtraction, the 3-term dot and the division each round by at
    // most 2^-24 relative to terms bounded by ‖r‖₁ + ‖c‖₁ (axes are unit to 1e-4), over h_v.
    const double u = std::ldexp(1.0, -24);
    const double reach = double(p.falloff) * (p.window == FoldWindow::gaussian ? 2.0 : 1.0);
    const double delta = 8.0 * u * (2.0 * max_norm) * 1.001 / std::min(double(h.x), double(h.y)) +
                         4.0 * u * (reach + 1.0) + 1e-9;
    const double R = reach + delta;
    const auto near = [&](glm::dvec2 range, double rho) {
        const double slop = 1e-12 * (std::abs(rho) + std::max(std::abs(range.x), std::abs(range.y)));
        return range.x <= range.y && rho > range.x - R - slop && rho < range.y + R + slop;
    };

    detail::parallel_for(rest.size(), threads, [&](std::size_t begin, std::size_t end) {
        WindowMemo window(p.falloff, int(p.window));
        std::vector<int> columns;  // candidate columns of the current vertex, ascending
        std::vector<std::uint8_t> column_near(static_cast<std::size_t>(nx), 0);
        for (std::size_t v = begin; v < end; ++v) {
            const glm::vec3 r = rest[v];
            const double rho_y = dot_d(r, l.frame.y) / h.y, rho_x = dot_d(r, l.frame.x) / h.x;
            columns.clear();
            for (int i = 0; i < nx; ++i) {
                column_near[std::size_t(i)] = near(col_beta[std::size_t(i)], rho_x);
                if (column_near[std::size_t(i)]) columns.push_back(i);
            }
            glm::vec3 sum(0.0f);
            const auto add = [&](const Cell& c) {
                const glm::vec3 ua = c.along_y ? l.frame.y : l.frame.x;
                const glm::vec3 va = c.along_y ? l.frame.x : l.frame.y;
                const glm::vec3 d = r - c.center;
                const float b = shared::simffd_fold_across(d, va, c.along_y ? h.x : h.y);
                sum += shared::simffd_fold_term(d, ua, va, l.frame.z, b, window(b), c.fold, p.lift, p.pull);
            };
            for (int j = 0; j < ny; ++j) {
                const Cell* row = &cells[l.cell_index(0, j, 0)];
                if (near(row_beta[std::size_t(j)], rho_y)) {
                    for (int i = 0; i < nx; ++i) {
                        const Cell& c = row[i];
                        if (c.fold == 0.0f || (c.along_y && !column_near[std::size_t(i)])) continue;
                        add(c);
                    }
                } else {
                    for (int i : columns) {
                        const Cell& c = row[i];
                        if (c.fold == 0.0f || !c.along_y) continue;
                        add(c);
                    }
                }
            }
            deformed[v] = rest[v] + sum;
        }
    });
}

}  // namespace simffd
