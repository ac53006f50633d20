// CPU benchmarks: the reference backend's apply stage, each stage separately, a whole step
// of both models, and the host memcpy roofline. Every benchmark reports GBps (its stage's
// traffic count over the wall time) and Mverts_per_s; the thread count is in the name.
//   build/bench/simffd_bench --benchmark_filter=cpu
#include <benchmark/benchmark.h>

#include <cstring>
#include <thread>
#include <vector>

#include "bench_common.hpp"

#ifdef SIMFFD_BENCH_BURN
#include <burn/burn.hpp>
#endif

namespace {

using namespace simffd;
using namespace simffd::bench;

const int kThreads[] = {1, 2};

std::string cpu_label(int threads, std::size_t vertices) {
    return "threads=" + std::to_string(threads) + " kernel=" + apply_kernel_name() +
           " vertices=" + std::to_string(vertices);
}

// apply/cpu/<V>/threads:<T>: positions + normals, cell/tet derived from the rest position.
void apply_cpu(benchmark::State& state) {
    const Mesh& mesh = matchstick(state.range(0));
    const Lattice lattice = fit_match_lattice(mesh.view(), kMatchCells);
    const auto deformed = bent_match_lattice(lattice);
    const int threads = int(state.range(1));
    std::vector<glm::vec3> pos(mesh.positions.size()), nrm(mesh.positions.size());
    VertexOutput out{&pos[0].x, 12, &nrm[0].x, 12};
    // The result must not depend on the thread count or the kernel: check once, untimed.
    {
        std::vector<glm::vec3> p1(pos.size()), n1(pos.size());
        const bool simd = set_apply_simd(false);
        apply_deformation(lattice, deformed, mesh.view(), {&p1[0].x, 12, &n1[0].x, 12}, glm::mat4(1.0f), 1);
        set_apply_simd(simd);
        apply_deformation(lattice, deformed, mesh.view(), out, glm::mat4(1.0f), threads);
        if (std::memcmp(p1.data(), pos.data(), pos.size() * 12) != 0 ||
            std::memcmp(n1.data(), nrm.data(), nrm.size() * 12) != 0)
            state.SkipWithError("SIMD/threaded apply differs from the 1-thread scalar kernel");
    }
    for (auto _ : state) {
        apply_deformation(lattice, deformed, mesh.view(), out, glm::mat4(1.0f), threads);
        benchmark::DoNotOptimize(pos.data());
        benchmark::ClobberMemory();
    }
    state.SetLabel(cpu_label(threads, mesh.positions.size()));
    set_counters(state, double(mesh.positions.size()), apply_bytes(mesh.positions.size()));
}

// apply_bound/cpu/<V>/threads:<T>: the alternative of docs/design.md §2, cell/tet/weights bound
// once per mesh; reads 32 bytes of binding per vertex on top (counted).
void apply_bound_cpu(benchmark::State& state) {
    const Mesh& mesh = matchstick(state.range(0));
    const Lattice lattice = fit_match_lattice(mesh.view(), kMatchCells);
    const auto deformed = bent_match_lattice(lattice);
    const VertexBinding binding = bind_vertices(lattice, mesh.view());
    const int threads = int(state.range(1));
    std::vector<glm::vec3> pos(mesh.positions.size()), nrm(mesh.positions.size());
    VertexOutput out{&pos[0].x, 12, &nrm[0].x, 12};
    for (auto _ : state) {
        apply_deformation_bound(lattice, binding, deformed, mesh.view(), out, threads);
        benchmark::DoNotOptimize(pos.data());
        benchmark::ClobberMemory();
    }
    state.SetLabel("threads=" + std::to_string(threads) + " vertices=" + std::to_string(mesh.positions.size()));
    set_counters(state, double(mesh.positions.size()), apply_bytes(mesh.positions.size()) + 32.0 * double(mesh.positions.size()));
}

// step_{match,sheet}/cpu/<V>/threads:<T>: one whole CpuDeformer::step. Each timed step
// starts from rest (reset() untimed), so every iteration does the same work on the same
// inputs whatever the iteration count.
template <Model M>
void step_cpu(benchmark::State& state) {
    const Mesh& mesh = M == Model::match ? matchstick(state.range(0)) : sheet(state.range(0));
    const int threads = int(state.range(1));
    const DeformerSettings settings = settings_for(M, threads);
    CpuDeformer deformer(mesh.view(), settings);
    const auto fields = burn_front_fields(mesh);
    for (auto _ : state) {
        state.PauseTiming();
        deformer.reset();
        state.ResumeTiming();
        deformer.step(fields.view(), kStepDt);
    }
    state.SetLabel(cpu_label(threads, mesh.positions.size()));
    set_counters(state, double(mesh.positions.size()),
                 step_bytes(deformer.binding(), mesh.positions.size(), settings.relax.iterations));
}

// stage/cpu/<model>.<stage>/<V>/threads:<T>: the stages of CpuDeformer::step one by one,
// on the inputs a step would give them (stage outputs of one untimed step).
enum Stage { kAverage, kDeform, kRelax, kApply };

template <Model M, Stage S>
void stage_cpu(benchmark::State& state) {
    const Mesh& mesh = M == Model::match ? matchstick(state.range(0)) : sheet(state.range(0));
    const int threads = int(state.range(1));
    const DeformerSettings settings = settings_for(M, threads);
    CpuDeformer deformer(mesh.view(), settings);
    const auto fields = burn_front_fields(mesh);
    deformer.step(fields.view(), kStepDt);
    const Binding& b = deformer.binding();
    const StageData& st = deformer.stages();
    const MeshView view = deformer.rest_mesh();
    std::vector<glm::vec4> face_values;
    std::vector<glm::vec2> drive, state_out(st.state.size());
    std::vector<glm::vec3> lattice_out, positions(view.vertex_count), normals(view.vertex_count);
    double bytes = 0;
    switch (S) {
    case kAverage: bytes = average_bytes(b, view.vertex_count); break;
    case kDeform: bytes = deform_bytes(b); break;
    case kRelax: bytes = relax_bytes(b, settings.relax.iterations); break;
    case kApply: bytes = apply_bytes(view.vertex_count); break;
    }
    for (auto _ : state) {
        if constexpr (S == kAverage) {
            average_faces(b.faces, view, fields.view(), face_values, threads);
            benchmark::DoNotOptimize(face_values.data());
        } else if constexpr (S == kDeform) {
            // As CpuDeformer::step: drive, accumulation, lattice from rest + state.
            if constexpr (M == Model::match) {
                match_drive(b.lattice, st.face_values, settings.match, drive);
                for (std::size_t c = 0; c < drive.size(); ++c)
                    for (int a = 0; a < 2; ++a)
                        state_out[c][a] = st.state[c][a] + drive[c][a] * kStepDt;
                match_lattice(b.lattice, state_out, settings.match.anchor, settings.relax.tau,
                              lattice_out);
            } else {
                sheet_drive(b.lattice, st.face_values, settings.sheet, drive);
                for (std::size_t c = 0; c < drive.size(); ++c)
                    for (int a = 0; a < 2; ++a)
                        state_out[c][a] = st.state[c][a] + drive[c][a] * kStepDt;
                sheet_lattice(b.lattice, state_out, settings.sheet, lattice_out, threads);
            }
            benchmark::DoNotOptimize(lattice_out.data());
        } else if constexpr (S == kRelax) {
            // As CpuDeformer::step: stretch before/after, K sweeps, inverted-tet count.
            lattice_out = st.lattice_deformed;
            float before = max_stretch(b.springs, lattice_out);
            relax(b.springs, b.pinned, lattice_out, settings.relax, threads);
            float after = max_stretch(b.springs, lattice_out);
            std::size_t inverted = count_inverted_tets(b.lattice, lattice_out);
            benchmark::DoNotOptimize(before);
            benchmark::DoNotOptimize(after);
            benchmark::DoNotOptimize(inverted);
        } else {
            apply_deformation(b.lattice, st.lattice_relaxed, view, {&positions[0].x, 12, &normals[0].x, 12},
                              settings.object_to_world, threads);
            benchmark::DoNotOptimize(positions.data());
        }
        benchmark::ClobberMemory();
    }
    state.SetLabel(cpu_label(threads, view.vertex_count));
    set_counters(state, double(view.vertex_count), bytes);
}

// inverse/cpu/<points>/threads:<T>: world → rest for points spread through a crumpled
// 64×64 sheet lattice (20480 tets), rebuilding the tet grid each iteration as a step would.
void inverse_cpu(benchmark::State& state) {
    const Mesh mesh = make_sheet(20000);
    const Lattice lattice = fit_sheet_lattice(mesh.view(), 64, 64);
    std::vector<glm::vec2> fold(lattice.cell_count());
    for (std::size_t c = 0; c < fold.size(); ++c) fold[c].x = 0.002f * float(int(c * 2654435761u % 21) - 10);
    std::vector<glm::vec3> deformed;
    sheet_lattice(lattice, fold, SheetParams{}, deformed);
    std::vector<glm::vec3> rest(std::size_t(state.range(0))), world(rest.size()), back(rest.size());
    for (std::size_t i = 0; i < rest.size(); ++i) {
        const float u = float((i * 7919u) % 1000u) / 1000.0f, v = float((i * 104729u) % 997u) / 997.0f,
                    w = float((i * 31u) % 89u) / 89.0f;
        rest[i] = lattice.frame.origin + u * lattice.extent.x * lattice.frame.x +
                  v * lattice.extent.y * lattice.frame.y + w * lattice.extent.z * lattice.frame.z;
    }
    map_rest_to_world(lattice, deformed, glm::mat4(1.0f), rest, world, 2);
    for (auto _ : state) {
        const InverseMap inverse(lattice, deformed);
        inverse.map_batch(world, back, {}, int(state.range(1)));
        benchmark::DoNotOptimize(back.data());
    }
    state.SetLabel("threads=" + std::to_string(state.range(1)));
    // Per point: world position in, rest position out (12 bytes each).
    set_counters(state, double(rest.size()), double(rest.size()) * 24.0);
    state.counters["Mpoints_per_s"] =
        benchmark::Counter(double(rest.size()) * double(state.iterations()) / 1e6, benchmark::Counter::kIsRate);
}

// roofline/memcpy/<bytes>/threads:<T>: the host copy of the bytes the apply stage reads and
// writes (half read, half written), split over T threads like apply.
void roofline_memcpy(benchmark::State& state) {
    const std::size_t bytes = std::size_t(state.range(0));
    const int threads = int(state.range(1));
    std::vector<char> src(bytes / 2, 1), dst(bytes / 2);
    const auto copy = [&](std::size_t b, std::size_t e) { std::memcpy(dst.data() + b, src.data() + b, e - b); };
    for (auto _ : state) {
        if (threads <= 1) {
            copy(0, src.size());
        } else {
            std::vector<std::thread> pool;
            const std::size_t chunk = (src.size() / std::size_t(threads) + 63) & ~std::size_t(63);
            for (int t = 1; t < threads; ++t)
                pool.emplace_back(copy, std::min(src.size(), chunk * std::size_t(t)),
                                  std::min(src.size(), chunk * std::size_t(t + 1)));
            copy(0, std::min(src.size(), chunk));
            for (auto& th : pool) th.join();
        }
        benchmark::DoNotOptimize(dst.data());
        benchmark::ClobberMemory();
    }
    state.SetLabel("threads=" + std::to_string(threads));
    set_counters(state, double(bytes) / kApplyBytesPerVertex, double(bytes));
}

#ifdef SIMFFD_BENCH_BURN
// burn/cpu/<V>/threads:<T>: one frame of BurnSim at the match scene's defaults (dt 0.25 s,
// default BurnParams, the match-head igniter), from a state 2 s into the burn (head
// burning, plume active). Each timed frame starts from that state (copy untimed).
void burn_cpu(benchmark::State& state) {
    const Mesh& mesh = matchstick(state.range(0));
    const float dt = 0.25f;
    burn::BurnParams params;
    params.threads = int(state.range(1));
    burn::BurnSim warmed(mesh.view(), params, burn::auto_ignition(mesh.view(), true), 0);
    for (int i = 0; i < 8; ++i) warmed.step(mesh.positions, dt);
    burn::BurnSim sim = warmed;
    for (auto _ : state) {
        state.PauseTiming();
        sim = warmed;
        state.ResumeTiming();
        sim.step(mesh.positions, dt);
        benchmark::DoNotOptimize(sim.temperature().data());
    }
    const burn::BurnStats st = sim.stats();
    state.SetLabel("threads=" + std::to_string(params.threads) + " vertices=" + std::to_string(mesh.positions.size()) + " substeps=" + std::to_string(st.substeps) +
                   " sweeps=" + std::to_string(st.diffusion_iterations) +
                   " sources=" + std::to_string(st.plume_sources) + " points=" + std::to_string(st.plume_points));
    state.counters["Mverts_per_s"] = benchmark::Counter(double(mesh.positions.size()) * double(state.iterations()) / 1e6,
                                                        benchmark::Counter::kIsRate);
}
#endif

void vertex_args(benchmark::internal::Benchmark* b) {
    for (long v : kVertexCounts)
        for (int t : kThreads) b->Args({v, t});
    b->ArgNames({"", "threads"});
    size_policy(b);
}

void stage_args(benchmark::internal::Benchmark* b) {
    for (long v : {100000L, 1000000L})
        for (int t : kThreads) b->Args({v, t});
    b->ArgNames({"", "threads"});
    size_policy(b);
}

BENCHMARK(apply_cpu)->Name("apply/cpu")->Apply(vertex_args);
BENCHMARK(apply_bound_cpu)->Name("apply_bound/cpu")->Apply(stage_args);
BENCHMARK(step_cpu<Model::match>)->Name("step_match/cpu")->Apply(vertex_args);
BENCHMARK(step_cpu<Model::sheet>)->Name("step_sheet/cpu")->Apply(vertex_args);
BENCHMARK(stage_cpu<Model::match, kAverage>)->Name("stage/cpu/match.average")->Apply(stage_args);
BENCHMARK(stage_cpu<Model::match, kDeform>)->Name("stage/cpu/match.deform")->Apply(stage_args);
BENCHMARK(stage_cpu<Model::match, kRelax>)->Name("stage/cpu/match.relax")->Apply(stage_args);
BENCHMARK(stage_cpu<Model::match, kApply>)->Name("stage/cpu/match.apply")->Apply(stage_args);
BENCHMARK(stage_cpu<Model::sheet, kAverage>)->Name("stage/cpu/sheet.average")->Apply(stage_args);
BENCHMARK(stage_cpu<Model::sheet, kDeform>)->Name("stage/cpu/sheet.deform")->Apply(stage_args);
BENCHMARK(stage_cpu<Model::sheet, kRelax>)->Name("stage/cpu/sheet.relax")->Apply(stage_args);
BENCHMARK(stage_cpu<Model::sheet, kApply>)->Name("stage/cpu/sheet.apply")->Apply(stage_args);
#ifdef SIMFFD_BENCH_BURN
void burn_args(benchmark::internal::Benchmark* b) {
    for (long v : {100000L, 400000L, 1000000L})
        for (int t : kThreads) b->Args({v, t});
    b->ArgNames({"", "threads"});
    size_policy(b);
}
BENCHMARK(burn_cpu)->Name("burn/cpu")->Apply(burn_args);
#endif
BENCHMARK(inverse_cpu)
    ->Name("inverse/cpu")
    ->Args({1000000, 1})
    ->Args({1000000, 2})
    ->ArgNames({"", "threads"})
    ->Apply(size_policy);

// One roofline per apply size, for the exact byte count of that mesh.
const bool kRooflinesRegistered = [] {
    for (long v : kVertexCounts) {
        const long bytes = long(apply_bytes(matchstick(v).positions.size()));
        for (int t : kThreads)
            benchmark::RegisterBenchmark("roofline/memcpy", roofline_memcpy)
                ->Args({bytes, t})
                ->ArgNames({"", "threads"})
                ->Apply(size_policy);
    }
    return true;
}();

}  // namespace
