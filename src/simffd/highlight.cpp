// The highlight model (docs/design.md §11): its drive, its lattice and its definition.
#include <simffd/highlight.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include <simffd/binding.hpp>
#include <simffd/detail/parallel.hpp>
#include <simffd/detail/shared_math.hpp>
#include <simffd/error.hpp>
#include <simffd/models.hpp>

namespace simffd {
namespace shared {
#include "highlight_shared.glsl"
}  // namespace shared

void validate_highlight_params(const HighlightParams& p) {
    // The cap bounds the lattice step's cost (highlight.hpp, kMaxHighlightCellsPerAxis).
    for (int a = 0; a < 3; ++a)
        if (p.cells[a] < 1 || p.cells[a] > kMaxHighlightCellsPerAxis)
            throw Error("highlight: cells must be within 1.." + std::to_string(kMaxHighlightCellsPerAxis) +
                        " per axis (the lattice step reads every lattice line per vertex), got " +
                        std::to_string(p.cells[a]) + " on axis " + std::to_string(a));
    if (std::size_t(p.cells.x) * p.cells.y * p.cells.z > kMaxCells)
        throw Error("highlight: at most 2^20 cells");
    if (!(std::isfinite(p.low) && std::isfinite(p.high) && p.high > p.low &&
          std::isfinite(p.high - p.low)))
        throw Error("highlight: low and high must be finite with high > low, got " +
                    std::to_string(p.low) + ", " + std::to_string(p.high));
    // e^{±4} per edge keeps every scale, and the lattice sums, far inside float range.
    if (!(std::abs(p.gain) <= 8.0f)) throw Error("highlight: gain must be within ±8");
    if (p.radius < 0 || p.radius > 3)
        throw Error("highlight: radius must be within 0..3, got " + std::to_string(p.radius));
    // The ramp runs on the state's clock, which stops at SIMFFD_STATE_CAP seconds.
    if (!(std::isfinite(p.ramp_time) && p.ramp_time > 0.0f && p.ramp_time <= shared::SIMFFD_STATE_CAP))
        throw Error("highlight: ramp_time must be within (0, 1e4] seconds");
}

void highlight_drive(const Lattice& l, std::span<const glm::vec4> face_values,
                     const HighlightParams& p, std::vector<glm::vec2>& drive) {
    if (face_values.size() != l.cell_count())
        throw Error("highlight: face value count does not match the lattice");
    const glm::ivec3 n = l.cells;
    drive.assign(l.cell_count(), glm::vec2(0.0f));
    for (int k = 0; k < n.z; ++k)
        for (int j = 0; j < n.y; ++j)
            for (int i = 0; i < n.x; ++i) {
                // The neighbourhood in ascending cell order, as highlight_drive.comp.
                glm::vec2 sum(0.0f);
                for (int ck = std::max(k - p.radius, 0); ck <= std::min(k + p.radius, n.z - 1); ++ck)
                    for (int cj = std::max(j - p.radius, 0); cj <= std::min(j + p.radius, n.y - 1); ++cj)
                        for (int ci = std::max(i - p.radius, 0); ci <= std::min(i + p.radius, n.x - 1); ++ci) {
                            const glm::vec4 f = face_values[l.cell_index(ci, cj, ck)];
                            sum += glm::vec2(f.z * f.x, f.z);
                        }
                drive[l.cell_index(i, j, k)] =
                    glm::vec2(shared::simffd_highlight_target(sum, p.low, p.high, p.gain), 1.0f);
            }
}

namespace {

// One lattice line along `axis` through vertex `v`: the vertex's coordinate on that axis
// (highlight_lattice.comp's line_coordinate, the same loops in the same order).
float line_coordinate(const Lattice& l, std::span<const float> log_scale, glm::ivec3 v, int axis,
                      const HighlightParams& p) {
    const glm::ivec3 n = l.cells;
    const int b = (axis + 1) % 3, c = (axis + 2) % 3;
    float before = 0.0f, total = 0.0f;
    for (int e = 0; e < n[axis]; ++e) {
        if (e == v[axis]) before = total;
        float sum = 0.0f, count = 0.0f;
        for (int cc = std::max(v[c] - 1, 0); cc <= std::min(v[c], n[c] - 1); ++cc)
            for (int cb = std::max(v[b] - 1, 0); cb <= std::min(v[b], n[b] - 1); ++cb) {
                glm::ivec3 cell;
                cell[axis] = e, cell[b] = cb, cell[c] = cc;
                sum += log_scale[l.cell_index(cell.x, cell.y, cell.z)];
                count += 1.0f;
            }
        total += shared::simffd_highlight_edge_scale(sum, count);
    }
    if (v[axis] == n[axis]) before = total;
    return shared::simffd_highlight_coordinate(before, total, l.cell_size()[axis], n[axis],
                                               p.keep_bounds);
}

}  // namespace

void highlight_lattice(const Lattice& l, std::span<const glm::vec2> state, const HighlightParams& p,
                       std::vector<glm::vec3>& deformed, int threads) {
    if (state.size() != l.cell_count()) throw Error("highlight: one state per cell is needed");
    std::vector<float> log_scale(state.size());
    for (std::size_t c = 0; c < state.size(); ++c)
        log_scale[c] = shared::simffd_highlight_log_scale(state[c], p.ramp_time);
    deformed.resize(l.vertex_count());
    const glm::ivec3 n = l.cells;
    // One vertex per index, in the kernel's order (highlight_lattice.comp).
    detail::parallel_for(deformed.size(), threads, 256, [&](std::size_t begin, std::size_t end) {
        for (std::size_t index = begin; index < end; ++index) {
            const int w = int(index);
            const glm::ivec3 v(w % (n.x + 1), (w / (n.x + 1)) % (n.y + 1), w / ((n.x + 1) * (n.y + 1)));
            const float x = line_coordinate(l, log_scale, v, 0, p);
            const float y = line_coordinate(l, log_scale, v, 1, p);
            const float z = line_coordinate(l, log_scale, v, 2, p);
            deformed[index] = l.frame.origin + x * l.frame.x + y * l.frame.y + z * l.frame.z;
        }
    });
}

// --- The highlight as a model (models.hpp) ---

namespace {

float highlight_padding(const DeformerSettings& s) { return s.highlight.keep_bounds ? 0.0f : s.padding; }

}  // namespace

const ModelDefinition& highlight_model_definition() {
    static const ModelDefinition definition{
        .model = Model::highlight,
        .name = "highlight",
        .simulated = true,
        .cells = [](const DeformerSettings& s) { return s.highlight.cells; },
        // World axes (or the explicit frame, make_binding). Keeping the bounds fits tight
        // (padding 0: the fit's 1e-4 floor), so that the mesh's extreme points lie on the
        // planes the lattice keeps.
        .fit = [](const MeshView& mesh, const DeformerSettings& s) {
            return fit_lattice(mesh, Frame{}, s.highlight.cells, highlight_padding(s));
        },
        .padding = highlight_padding,
        .face_count = [](const Lattice& l) { return l.cell_count(); },
        // Faces are the cells: a triangle belongs to the cell holding its centroid.
        .face_of_triangle = [](const Lattice& l, glm::vec3 centroid, glm::vec3) {
            const glm::vec3 g = l.to_grid(centroid);
            const int i = std::clamp(int(std::floor(g.x)), 0, l.cells.x - 1);
            const int j = std::clamp(int(std::floor(g.y)), 0, l.cells.y - 1);
            const int k = std::clamp(int(std::floor(g.z)), 0, l.cells.z - 1);
            return long(l.cell_index(i, j, k));
        },
        // Keeping the bounds holds the boundary vertices: the lattice kernel puts them on
        // the rest planes exactly, and the relaxation (any τ) must not pull them off.
        // Free: nothing is held.
        .pinned = [](const Lattice& l, const DeformerSettings& s) {
            std::vector<std::uint8_t> pinned(l.vertex_count(), 0);
            if (!s.highlight.keep_bounds) return pinned;
            for (int k = 0; k <= l.cells.z; ++k)
                for (int j = 0; j <= l.cells.y; ++j)
                    for (int i = 0; i <= l.cells.x; ++i)
                        if (i == 0 || j == 0 || k == 0 || i == l.cells.x || j == l.cells.y || k == l.cells.z)
                            pinned[l.vertex_index(i, j, k)] = 1;
            return pinned;
        },
        .pivots = [](const Lattice& l) {  // unused by the kernel; the cell centres, as the sheet
            std::vector<glm::vec3> pivots;
            for (int k = 0; k < l.cells.z; ++k)
                for (int j = 0; j < l.cells.y; ++j)
                    for (int i = 0; i < l.cells.x; ++i) pivots.push_back(l.cell_center(i, j, k));
            return pivots;
        },
        .cell_data = nullptr,
        .drive = [](const Binding& b, std::span<const glm::vec4> faces, const DeformerSettings& s,
                    std::vector<glm::vec2>& drive) { highlight_drive(b.lattice, faces, s.highlight, drive); },
        // Not the generic integrals: (running mean of g, clock), simffd_highlight_accumulate.
        .accumulation = [](const Lattice&, const DeformerSettings&) { return Accumulation{}; },
        .accumulate = [](glm::vec2 state, glm::vec2 drive, float dt) {
            return shared::simffd_highlight_accumulate(state, drive.x, dt);
        },
        .deform = [](const Binding& b, std::span<const glm::vec2> state, const DeformerSettings& s,
                     std::vector<glm::vec3>& deformed) {
            highlight_lattice(b.lattice, state, s.highlight, deformed, s.threads);
        },
    };
    return definition;
}

}  // namespace simffd
