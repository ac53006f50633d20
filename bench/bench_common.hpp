// Deterministic inputs, traffic counts and counters shared by the CPU and Vulkan benchmarks.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <glm/glm.hpp>

#include <simffd/simffd.hpp>

namespace simffd::bench {

// Vertex counts of every per-vertex benchmark (the mesh generators round them a little;
// labels carry the exact count).
inline const std::vector<long> kVertexCounts = {10000, 100000, 1000000, 4000000};
inline constexpr int kMatchCells = 20;         // the paper's N, a 1×1×20 lattice
inline constexpr int kSheetCells = 64;         // 64×64×1
inline constexpr float kStepDt = 0.02f;

// The meshes, built once per process (a 4M-vertex matchstick takes a while).
inline const Mesh& matchstick(long vertices) {
    static std::map<long, std::unique_ptr<Mesh>> cache;
    auto& m = cache[vertices];
    if (!m) m = std::make_unique<Mesh>(make_matchstick(std::size_t(vertices)));
    return *m;
}
inline const Mesh& sheet(long vertices) {
    static std::map<long, std::unique_ptr<Mesh>> cache;
    auto& m = cache[vertices];
    if (!m) m = std::make_unique<Mesh>(make_sheet(std::size_t(vertices)));
    return *m;
}

// A lattice bent like a burning match halfway through: a smooth arc of ~60° overall.
inline std::vector<glm::vec3> bent_match_lattice(const Lattice& lattice) {
    std::vector<glm::vec2> bend(std::size_t(lattice.cells.z), glm::vec2(0.01f, 1.0f / lattice.cells.z));
    std::vector<glm::vec3> out;
    match_lattice(lattice, bend, Anchor::start, RelaxParams{}.tau, out);
    return out;
}

// Per-vertex fields of a burn front travelling from the +x end, hotter on top (+z).
struct Fields {
    std::vector<float> temperature, pyrolysis_rate;
    FieldsView view() const { return {temperature.data(), pyrolysis_rate.data(), temperature.size()}; }
};
inline Fields burn_front_fields(const Mesh& mesh) {
    glm::vec3 lo(1e30f), hi(-1e30f);
    for (auto p : mesh.positions) lo = glm::min(lo, p), hi = glm::max(hi, p);
    Fields f;
    f.temperature.resize(mesh.positions.size());
    f.pyrolysis_rate.resize(mesh.positions.size());
    for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
        glm::vec3 t = (mesh.positions[v] - lo) / glm::max(hi - lo, glm::vec3(1e-6f));
        f.temperature[v] = 400.0f + 500.0f * t.x + 150.0f * t.z;
        f.pyrolysis_rate[v] = 0.02f * t.x;
    }
    return f;
}

inline DeformerSettings settings_for(Model model, int threads) {
    DeformerSettings s;
    s.model = model;
    s.match.cells = kMatchCells;
    s.sheet.cells_x = s.sheet.cells_y = kSheetCells;
    s.threads = threads;
    return s;
}

// ---- Traffic counts: bytes each stage must read or write at least once per step ----------
// (every array touched counted once, the small lattice tables too; re-reads from cache are
// not counted). GBps counters divide these by the measured time.

// Apply: rest position + normal in, position + normal out (12 bytes each); the lattice is
// small and cached.
inline constexpr double kApplyBytesPerVertex = 4 * 12.0;

inline double apply_bytes(std::size_t vertices) { return double(vertices) * kApplyBytesPerVertex; }

// Face averaging with per-vertex fields: per bin entry the triangle id, its area and its 3
// indices; the two fields once per vertex; one vec4 out per face.
inline double average_bytes(const Binding& b, std::size_t vertices) {
    const double entries = double(b.faces.triangles.size());
    return entries * (4 + 4 + 12) + double(vertices) * 8 + double(b.faces.face_count()) * 16 +
           double(b.faces.offsets.size()) * 4;
}

// Drive + accumulation + lattice deformation: face values in, per-cell drive/state in and
// out, rest lattice in, deformed lattice out.
inline double deform_bytes(const Binding& b) {
    return double(b.faces.face_count()) * 16 + double(b.lattice.cell_count()) * 8 * 3 +
           double(b.lattice.vertex_count()) * 12 * 2;
}

// Relaxation: K Jacobi sweeps, each reading positions, the adjacency (neighbour + rest
// length) and pins, and writing positions.
inline double relax_bytes(const Binding& b, int iterations) {
    const double n = double(b.lattice.vertex_count());
    const double per_sweep = n * (12 + 12 + 1 + 4) + double(b.springs.neighbours.size()) * 8;
    return per_sweep * iterations;
}

inline double step_bytes(const Binding& b, std::size_t vertices, int iterations) {
    return average_bytes(b, vertices) + deform_bytes(b) + relax_bytes(b, iterations) +
           apply_bytes(vertices);
}

// GBps and Mverts_per_s on every benchmark: `bytes` and `vertices` per iteration.
inline void set_counters(benchmark::State& state, double vertices, double bytes) {
    const double it = double(state.iterations());
    state.counters["Mverts_per_s"] = benchmark::Counter(vertices * it / 1e6, benchmark::Counter::kIsRate);
    state.counters["GBps"] = benchmark::Counter(bytes * it / 1e9, benchmark::Counter::kIsRate);
    state.counters["bytes"] = bytes;
    state.counters["vertices"] = vertices;
}

// Milliseconds, wall time (the threads run in parallel).
inline void size_policy(benchmark::internal::Benchmark* b) {
    b->Unit(benchmark::kMillisecond)->UseRealTime();
}

}  // namespace simffd::bench
