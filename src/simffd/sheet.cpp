#include <simffd/sheet.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif
#include <string>

#include <simffd/binding.hpp>
#include <simffd/detail/parallel.hpp>
#include <simffd/detail/shared_math.hpp>
#include <simffd/error.hpp>
#include <simffd/models.hpp>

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
    if (int(p.axis_policy) < 0 || int(p.axis_policy) > 4) throw Error("sheet: unknown fold-axis policy");
    if (int(p.fold_mode) < 0 || int(p.fold_mode) > 1) throw Error("sheet: unknown fold mode");
    if (int(p.method) < 0 || int(p.method) > 1) throw Error("sheet: unknown method");
    if (!(p.reach > 0.0f && p.reach <= 1000.0f)) throw Error("sheet: reach must be within (0, 1000] cells");
    if (!(p.sink >= -1000.0f && p.sink <= 1000.0f)) throw Error("sheet: sink must be within ±1000 cells");
    if (!(std::isfinite(p.contraction) && std::abs(p.contraction) <= kMaxGain))
        throw Error("sheet: contraction must be finite and within ±1e6");
    if (!(p.max_contraction >= 0.0f && p.max_contraction <= 0.9f))
        throw Error("sheet: max_contraction must be within [0, 0.9]");
    if (p.spring_iterations < 2 || p.spring_iterations > 4096 || p.spring_iterations % 2 != 0)
        throw Error("sheet: spring_iterations must be even and within 2..4096, got " +
                    std::to_string(p.spring_iterations));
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


// What every vertex of one sheet_lattice call reads (see sheet_lattice).
struct FoldCell {
    glm::vec3 center;
    float fold;
    bool along_y;
    double beta;  // c·v / h_v, exactly (double) from the float inputs
};

struct FoldContext {
    const Lattice* l;
    const SheetParams* p;
    const FoldCell* cells;
    const glm::dvec2* row_beta;
    const glm::dvec2* col_beta;
    glm::vec3 h;
    double R;  // window reach plus the float error bound, in cells
    // Some ρ in [lo, hi] within R of a β in `range` (empty ranges: never).
    bool near(glm::dvec2 range, double lo, double hi) const {
        const double slop = 1e-12 * (std::max(std::abs(lo), std::abs(hi)) + std::max(std::abs(range.x), std::abs(range.y)));
        return range.x <= range.y && hi > range.x - R - slop && lo < range.y + R + slop;
    }
};

double dot_d(glm::vec3 a, glm::vec3 b) { return double(a.x) * b.x + double(a.y) * b.y + double(a.z) * b.z; }

bool simd_allowed() {
    static const bool allowed = [] {
        const char* e = std::getenv("SIMFFD_APPLY_SIMD");
        return !(e && (std::strcmp(e, "0") == 0 || std::strcmp(e, "scalar") == 0));
    }();
    return allowed;
}

// The SIMD kernels use GCC's per-function target pragmas; other compilers (clang builds the
// fuzzers) take the scalar path, which gives the same bits.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define SIMFFD_SHEET_AVX2 1
#pragma GCC push_options
#pragma GCC target("avx2")
namespace avx2 {

// The scalar loop of sheet_lattice for 8 consecutive vertices of one lattice row at once:
// the same cells in the same order, simffd_fold_across and simffd_fold_term operation by
// operation in 8 lanes (no FMA), so every lane's bits equal the scalar result. The window
// (a cos) is looked up per distinct b̃: per row for e_x folds, per column for e_y folds.
void fold_block8(const FoldContext& x, const glm::vec3* rest, glm::vec3* out, WindowMemo& window,
                 std::vector<int>& columns, std::vector<std::uint8_t>& column_near) {
    const Lattice& l = *x.l;
    const SheetParams& p = *x.p;
    const int nx = l.cells.x, ny = l.cells.y;
    alignas(32) float r[3][8];
    double rx_lo = std::numeric_limits<double>::infinity(), rx_hi = -rx_lo, ry_lo = rx_lo, ry_hi = -rx_lo;
    for (int i = 0; i < 8; ++i) {
        for (int e = 0; e < 3; ++e) r[e][i] = rest[i][e];
        const double rho_x = dot_d(rest[i], l.frame.x) / x.h.x, rho_y = dot_d(rest[i], l.frame.y) / x.h.y;
        rx_lo = std::min(rx_lo, rho_x), rx_hi = std::max(rx_hi, rho_x);
        ry_lo = std::min(ry_lo, rho_y), ry_hi = std::max(ry_hi, rho_y);
    }
    columns.clear();
    for (int i = 0; i < nx; ++i) {
        column_near[std::size_t(i)] = x.near(x.col_beta[i], rx_lo, rx_hi);
        if (column_near[std::size_t(i)]) columns.push_back(i);
    }
    const __m256 rx = _mm256_load_ps(r[0]), ry = _mm256_load_ps(r[1]), rz = _mm256_load_ps(r[2]);
    const __m256 zero = _mm256_setzero_ps(), sign = _mm256_set1_ps(-0.0f);
    const glm::vec3 lift_n = p.lift * l.frame.z;  // lift * n, as in simffd_fold_term
    const __m256 lnx = _mm256_set1_ps(lift_n.x), lny = _mm256_set1_ps(lift_n.y), lnz = _mm256_set1_ps(lift_n.z);
    const __m256 pull = _mm256_set1_ps(p.pull);
    __m256 sx = zero, sy = zero, sz = zero;
    struct Cached {  // plain floats: a std::vector of __m256 is not reliably 32-byte aligned
        float b[8], w[8];
        bool valid = false;
    };
    Cached row_cache;
    std::vector<Cached> col_cache(static_cast<std::size_t>(nx));
    const auto eval = [&](const FoldCell& c, Cached& cache) {
        const glm::vec3 ua = c.along_y ? l.frame.y : l.frame.x;
        const glm::vec3 va = c.along_y ? l.frame.x : l.frame.y;
        const __m256 dx = _mm256_sub_ps(rx, _mm256_set1_ps(c.center.x));
        const __m256 dy = _mm256_sub_ps(ry, _mm256_set1_ps(c.center.y));
        const __m256 dz = _mm256_sub_ps(rz, _mm256_set1_ps(c.center.z));
        const __m256 vx = _mm256_set1_ps(va.x), vy = _mm256_set1_ps(va.y), vz = _mm256_set1_ps(va.z);
        // simffd_fold_across: dot(d, v) / h_v
        const __m256 b = _mm256_div_ps(
            _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, vx), _mm256_mul_ps(dy, vy)), _mm256_mul_ps(dz, vz)),
            _mm256_set1_ps(c.along_y ? x.h.x : x.h.y));
        if (!cache.valid || _mm256_movemask_ps(_mm256_cmp_ps(b, _mm256_loadu_ps(cache.b), _CMP_EQ_OQ)) != 0xFF) {
            _mm256_storeu_ps(cache.b, b);
            for (int i = 0; i < 8; ++i) cache.w[i] = window(cache.b[i]);
            cache.valid = true;
        }
        const __m256 w = _mm256_loadu_ps(cache.w);
        // simffd_fold_term: (fold * |a| * w) * (lift * n − (pull * b) * v), 0 where w == 0
        const __m256 a = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(dx, _mm256_set1_ps(ua.x)), _mm256_mul_ps(dy, _mm256_set1_ps(ua.y))),
            _mm256_mul_ps(dz, _mm256_set1_ps(ua.z)));
        const __m256 scale = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(c.fold), _mm256_andnot_ps(sign, a)), w);
        const __m256 pb = _mm256_mul_ps(pull, b);
        const __m256 keep = _mm256_cmp_ps(w, zero, _CMP_NEQ_UQ);  // !(w == 0)
        const __m256 tx = _mm256_mul_ps(scale, _mm256_sub_ps(lnx, _mm256_mul_ps(pb, vx)));
        const __m256 ty = _mm256_mul_ps(scale, _mm256_sub_ps(lny, _mm256_mul_ps(pb, vy)));
        const __m256 tz = _mm256_mul_ps(scale, _mm256_sub_ps(lnz, _mm256_mul_ps(pb, vz)));
        sx = _mm256_add_ps(sx, _mm256_and_ps(keep, tx));
        sy = _mm256_add_ps(sy, _mm256_and_ps(keep, ty));
        sz = _mm256_add_ps(sz, _mm256_and_ps(keep, tz));
    };
    for (int j = 0; j < ny; ++j) {
        const FoldCell* row = x.cells + std::size_t(j) * std::size_t(nx);
        if (x.near(x.row_beta[j], ry_lo, ry_hi)) {
            for (int i = 0; i < nx; ++i) {
                const FoldCell& c = row[i];
                if (c.fold == 0.0f || (c.along_y && !column_near[std::size_t(i)])) continue;
                eval(c, c.along_y ? col_cache[std::size_t(i)] : row_cache);
            }
        } else {
            for (int i : columns) {
                const FoldCell& c = row[i];
                if (c.fold == 0.0f || !c.along_y) continue;
                eval(c, col_cache[std::size_t(i)]);
            }
        }
        row_cache.valid = false;  // b̃ of e_x folds changes with the row
    }
    alignas(32) float o[3][8];
    _mm256_store_ps(o[0], _mm256_add_ps(rx, sx));
    _mm256_store_ps(o[1], _mm256_add_ps(ry, sy));
    _mm256_store_ps(o[2], _mm256_add_ps(rz, sz));
    for (int i = 0; i < 8; ++i) out[i] = glm::vec3(o[0][i], o[1][i], o[2][i]);
}

}  // namespace avx2
#pragma GCC pop_options
#endif

}  // namespace

namespace {

// Hinge folds and folds about any axis (issue 13.1): every vertex gathers, in ascending cell
// order (j outer, i inner; the shader does the same), the cells whose window can reach it
// (simffd_cell_range; the window itself decides), summing in lattice coordinates.
void sheet_lattice_general(const Lattice& l, std::span<const glm::vec2> fold, const SheetParams& p,
                           std::vector<glm::vec3>& deformed, int threads) {
    const std::vector<glm::vec3> rest = l.rest_vertices();
    deformed.resize(rest.size());
    const glm::vec3 h = l.cell_size();
    const glm::vec2 inv_h(1.0f / h.x, 1.0f / h.y);
    const int nx = l.cells.x, ny = l.cells.y;
    const float reach = shared::simffd_sheet_reach(p.falloff, p.reach, int(p.window), int(p.fold_mode),
                                                   h.x, h.y);
    detail::parallel_for(rest.size(), threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t v = begin; v < end; ++v) {
            const glm::vec3 r = rest[v];
            const glm::vec3 g = r - l.frame.origin;
            const glm::ivec2 ri = shared::simffd_cell_range(glm::dot(g, l.frame.x) / h.x, reach / h.x, nx);
            const glm::ivec2 rj = shared::simffd_cell_range(glm::dot(g, l.frame.y) / h.y, reach / h.y, ny);
            glm::vec3 sum(0.0f);
            for (int j = rj.x; j <= rj.y; ++j)
                for (int i = ri.x; i <= ri.y; ++i) {
                    const std::size_t c = l.cell_index(i, j, 0);
                    const float A = fold[c].x;
                    if (A == 0.0f) continue;
                    const glm::vec3 d = r - l.cell_center(i, j, 0);
                    const glm::vec3 q(glm::dot(d, l.frame.x), glm::dot(d, l.frame.y), glm::dot(d, l.frame.z));
                    sum += shared::simffd_sheet_fold_term(
                        q, shared::simffd_fold_direction(i, j, int(p.axis_policy), p.seed), inv_h, A,
                        p.lift, p.pull, p.falloff, p.reach, p.sink, int(p.window), int(p.fold_mode));
                }
            deformed[v] = r + (sum.x * l.frame.x + sum.y * l.frame.y + sum.z * l.frame.z);
        }
    });
}

}  // namespace

void sheet_lattice(const Lattice& l, std::span<const glm::vec2> fold, const SheetParams& p,
                   std::vector<glm::vec3>& deformed, int threads) {
    if (fold.size() != l.cell_count()) throw Error("sheet: one fold value per cell is needed");
    if (p.fold_mode != FoldMode::literal || p.axis_policy == FoldAxisPolicy::angle) {
        sheet_lattice_general(l, fold, p, deformed, threads);
        return;
    }
    const std::vector<glm::vec3> rest = l.rest_vertices();
    deformed.resize(rest.size());
    const glm::vec3 h = l.cell_size();
    const int nx = l.cells.x, ny = l.cells.y;

    // Every vertex gathers over all cells in ascending cell order (the GPU does the same),
    // r'_j = r_j + Σ_i term_i. A cell whose window is 0 at a vertex adds exactly +0 (and the
    // sum, starting at +0, is never −0), so leaving such cells out changes no bit. Which
    // cells can have w ≠ 0 follows from b̃ = (r − c)·v / h_v: cells folding about e_x
    // (v = e_y) only in a few rows near the vertex, those about e_y in a few columns.
    std::vector<FoldCell> cells(l.cell_count());
    double max_norm = 0.0;  // max ‖·‖₁ of the rest vertices and centres, for the error bound
    for (const glm::vec3& r : rest)
        max_norm = std::max(max_norm, double(std::abs(r.x)) + std::abs(r.y) + std::abs(r.z));
    constexpr double kInf = std::numeric_limits<double>::infinity();
    // Per row (e_x folds) and per column (e_y folds): the range of β over its active cells.
    std::vector<glm::dvec2> row_beta(std::size_t(ny), glm::dvec2(kInf, -kInf));
    std::vector<glm::dvec2> col_beta(std::size_t(nx), glm::dvec2(kInf, -kInf));
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            FoldCell& c = cells[l.cell_index(i, j, 0)];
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
    const FoldContext ctx{&l, &p, cells.data(), row_beta.data(), col_beta.data(), h, reach + delta};
    const auto near = [&](glm::dvec2 range, double rho) { return ctx.near(range, rho, rho); };
#ifdef SIMFFD_SHEET_AVX2
    const bool simd = simd_allowed() && __builtin_cpu_supports("avx2");
#endif

    detail::parallel_for(rest.size(), threads, [&](std::size_t begin, std::size_t end) {
        WindowMemo window(p.falloff, int(p.window));
        std::vector<int> columns;  // candidate columns of the current vertex, ascending
        std::vector<std::uint8_t> column_near(static_cast<std::size_t>(nx), 0);
        for (std::size_t v = begin; v < end; ++v) {
#ifdef SIMFFD_SHEET_AVX2
            // 8 vertices at a time where they lie in one lattice row (same j, k).
            if (simd && v % std::size_t(nx + 1) + 8 <= std::size_t(nx + 1) && v + 8 <= end) {
                avx2::fold_block8(ctx, &rest[v], &deformed[v], window, columns, column_near);
                v += 7;
                continue;
            }
#endif
            const glm::vec3 r = rest[v];
            const double rho_y = dot_d(r, l.frame.y) / h.y, rho_x = dot_d(r, l.frame.x) / h.x;
            columns.clear();
            for (int i = 0; i < nx; ++i) {
                column_near[std::size_t(i)] = near(col_beta[std::size_t(i)], rho_x);
                if (column_near[std::size_t(i)]) columns.push_back(i);
            }
            glm::vec3 sum(0.0f);
            const auto add = [&](const FoldCell& c) {
                const glm::vec3 ua = c.along_y ? l.frame.y : l.frame.x;
                const glm::vec3 va = c.along_y ? l.frame.x : l.frame.y;
                const glm::vec3 d = r - c.center;
                const float b = shared::simffd_fold_across(d, va, c.along_y ? h.x : h.y);
                sum += shared::simffd_fold_term(d, ua, va, l.frame.z, b, window(b), c.fold, p.lift, p.pull);
            };
            for (int j = 0; j < ny; ++j) {
                const FoldCell* row = &cells[l.cell_index(0, j, 0)];
                if (near(row_beta[std::size_t(j)], rho_y)) {
                    for (int i = 0; i < nx; ++i) {
                        const FoldCell& c = row[i];
                        if (c.fold == 0.0f || (c.along_y && !column_near[std::size_t(i)])) continue;
                        add(c);
                    }
                } else {
                    for (int i : columns) {
                        const FoldCell& c = row[i];
                        if (c.fold == 0.0f || !c.along_y) continue;
                        add(c);
                    }
                }
            }
            deformed[v] = rest[v] + sum;
        }
    });
}

void sheet_contraction(const Lattice& l, std::span<const glm::vec2> fold, const SheetParams& p,
                       std::vector<float>& out) {
    if (fold.size() != l.cell_count()) throw Error("sheet: one fold value per cell is needed");
    out.assign(l.vertex_count(), 0.0f);
    for (int k = 0; k <= l.cells.z; ++k)
        for (int j = 0; j <= l.cells.y; ++j)
            for (int i = 0; i <= l.cells.x; ++i) {
                // Incident cells in ascending order (as spring_model.comp).
                const float sign = k > 0 ? 1.0f : -1.0f;
                float sum = 0.0f, count = 0.0f;
                for (int cj = std::max(j - 1, 0); cj <= std::min(j, l.cells.y - 1); ++cj)
                    for (int ci = std::max(i - 1, 0); ci <= std::min(i, l.cells.x - 1); ++ci) {
                        sum += std::max(sign * fold[l.cell_index(ci, cj, 0)].x, 0.0f);
                        count += 1.0f;
                    }
                out[l.vertex_index(i, j, k)] =
                    shared::simffd_vertex_contraction(sum, count, p.contraction, p.max_contraction);
            }
}

void sheet_springs(const Lattice& l, const Springs& s, std::span<const glm::vec2> fold,
                   const SheetParams& p, std::vector<glm::vec3>& x, int threads) {
    const std::size_t n = l.vertex_count();
    if (x.size() != n || s.offsets.size() != n + 1)
        throw Error("sheet: spring positions do not match the lattice");
    std::vector<float> contraction;
    sheet_contraction(l, fold, p, contraction);
    const std::vector<glm::vec3> rest = l.rest_vertices();
    // Contracted rest length of every adjacency entry (v → u), from the rest offset.
    std::vector<float> target(s.neighbours.size());
    for (std::size_t v = 0; v < n; ++v)
        for (std::uint32_t e = s.offsets[v]; e < s.offsets[v + 1]; ++e) {
            const std::uint32_t u = s.neighbours[e];
            target[e] = shared::simffd_spring_target(rest[v], rest[u], l.frame.z,
                                                     0.5f * (contraction[v] + contraction[u]));
        }
    std::vector<glm::vec3> other(n);
    for (int it = 0; it < p.spring_iterations; ++it) {
        detail::parallel_for(n, threads, [&](std::size_t begin, std::size_t end) {
            for (std::size_t v = begin; v < end; ++v) {
                glm::vec4 sum(0.0f);
                for (std::uint32_t e = s.offsets[v]; e < s.offsets[v + 1]; ++e)
                    sum += shared::simffd_spring_target_correction(x[v], x[s.neighbours[e]], target[e]);
                other[v] = shared::simffd_relaxed_position(x[v], sum, 1.0f);
            }
        });
        x.swap(other);
    }
}

// --- The sheet as a model (models.hpp) ---

namespace {

constexpr float kRimCos = 0.5f;  // sheet rims: |n·e_z| < 0.5 are not mapped

// Orthogonal map (docs/design.md §3): the cell under the centroid, top or bottom by the normal.
long sheet_face_of_triangle(const Lattice& l, glm::vec3 centroid, glm::vec3 unit_normal) {
    glm::vec3 grid = l.to_grid(centroid);
    float nz = glm::dot(unit_normal, l.frame.z);
    if (std::abs(nz) < kRimCos) return -1;
    int i = std::clamp(int(std::floor(grid.x)), 0, l.cells.x - 1);
    int j = std::clamp(int(std::floor(grid.y)), 0, l.cells.y - 1);
    return 2L * (i + long(l.cells.x) * j) + (nz > 0.0f ? kTop : kBottom);
}

}  // namespace

const ModelDefinition& sheet_model_definition() {
    static const ModelDefinition definition{
        .model = Model::sheet,
        .name = "sheet",
        .simulated = true,
        .cells = [](const DeformerSettings& s) {
            return glm::ivec3(s.sheet.cells_x, s.sheet.cells_y, 1);
        },
        .fit = [](const MeshView& mesh, const DeformerSettings& s) {
            return fit_sheet_lattice(mesh, s.sheet.cells_x, s.sheet.cells_y, s.padding);
        },
        .face_count = [](const Lattice& l) { return 2 * std::size_t(l.cells.x) * l.cells.y; },
        .face_of_triangle = sheet_face_of_triangle,
        .pinned = [](const Lattice& l, const DeformerSettings&) {
            return std::vector<std::uint8_t>(l.vertex_count(), 0);  // nothing is held
        },
        .pivots = [](const Lattice& l) {  // the cell centres (sheet_lattice's fold origins)
            std::vector<glm::vec3> pivots;
            for (int j = 0; j < l.cells.y; ++j)
                for (int i = 0; i < l.cells.x; ++i) pivots.push_back(l.cell_center(i, j, 0));
            return pivots;
        },
        .cell_data = nullptr,
        .drive = [](const Binding& b, std::span<const glm::vec4> faces, const DeformerSettings& s,
                    std::vector<glm::vec2>& drive) { sheet_drive(b.lattice, faces, s.sheet, drive); },
        .accumulation = [](const Lattice&, const DeformerSettings& s) {
            return Accumulation{s.sheet.max_fold, s.sheet.instantaneous, glm::vec2(0.0f)};
        },
        .deform = [](const Binding& b, std::span<const glm::vec2> state, const DeformerSettings& s,
                     std::vector<glm::vec3>& deformed) {
            if (s.sheet.method == SheetMethod::springs)  // warm start: the previous step
                sheet_springs(b.lattice, b.springs, state, s.sheet, deformed, s.threads);
            else
                sheet_lattice(b.lattice, state, s.sheet, deformed, s.threads);
        },
    };
    return definition;
}

}  // namespace simffd
