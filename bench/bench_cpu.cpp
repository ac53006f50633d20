// CPU benchmarks: the reference backend stage by stage and a whole step, plus the host
// memcpy roofline. Run: build/bench/simffd_bench --benchmark_filter=cpu
#include <benchmark/benchmark.h>

#include <cstring>
#include <thread>

#include "bench_common.hpp"

namespace {

using namespace simffd;

const int kThreads[] = {1, 2};

void set_counters(benchmark::State& state, std::size_t vertices, double bytes_per_vertex) {
    const double n = double(vertices) * double(state.iterations());
    state.counters["Mverts_per_s"] = benchmark::Counter(n / 1e6, benchmark::Counter::kIsRate);
    state.counters["GBps"] = benchmark::Counter(n * bytes_per_vertex / 1e9, benchmark::Counter::kIsRate);
}

// apply/cpu/<V>/threads:<T> — positions + normals, cell/tet derived from the rest position.
void apply_cpu(benchmark::State& state) {
    const Mesh mesh = make_matchstick(std::size_t(state.range(0)));
    const Lattice lattice = fit_match_lattice(mesh.view(), 20);
    const auto deformed = bench::bent_match_lattice(lattice);
    std::vector<glm::vec3> pos(mesh.positions.size()), nrm(mesh.positions.size());
    VertexOutput out{&pos[0].x, 12, &nrm[0].x, 12};
    for (auto _ : state) {
        apply_deformation(lattice, deformed, mesh.view(), out, glm::mat4(1.0f), int(state.range(1)));
        benchmark::DoNotOptimize(pos.data());
        benchmark::ClobberMemory();
    }
    state.SetLabel("vertices=" + std::to_string(mesh.positions.size()));
    set_counters(state, mesh.positions.size(), bench::kApplyBytesPerVertex);
}

// apply_bound/cpu/<V>/threads:<T> — the same with cell/tet/weights precomputed (binding):
// reads 32 bytes of binding per vertex instead of deriving them.
void apply_bound_cpu(benchmark::State& state) {
    const Mesh mesh = make_matchstick(std::size_t(state.range(0)));
    const Lattice lattice = fit_match_lattice(mesh.view(), 20);
    const auto deformed = bench::bent_match_lattice(lattice);
    const VertexBinding binding = bind_vertices(lattice, mesh.view());
    std::vector<glm::vec3> pos(mesh.positions.size()), nrm(mesh.positions.size());
    VertexOutput out{&pos[0].x, 12, &nrm[0].x, 12};
    for (auto _ : state) {
        apply_deformation_bound(lattice, binding, deformed, mesh.view(), out, int(state.range(1)));
        benchmark::DoNotOptimize(pos.data());
        benchmark::ClobberMemory();
    }
    state.SetLabel("vertices=" + std::to_string(mesh.positions.size()));
    set_counters(state, mesh.positions.size(), bench::kApplyBytesPerVertex + 32.0);
}

template <Model M>
void step_cpu(benchmark::State& state) {
    const Mesh mesh = M == Model::match ? make_matchstick(std::size_t(state.range(0)))
                                        : make_sheet(std::size_t(state.range(0)));
    DeformerSettings settings;
    settings.model = M;
    settings.sheet.cells_x = settings.sheet.cells_y = 64;
    settings.threads = int(state.range(1));
    CpuDeformer deformer(mesh.view(), settings);
    const auto fields = bench::burn_front_fields(mesh);
    for (auto _ : state) deformer.step(fields.view(), 0.02f);
    state.SetLabel("vertices=" + std::to_string(mesh.positions.size()));
    set_counters(state, mesh.positions.size(), bench::kApplyBytesPerVertex + 8.0);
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
    state.counters["Mpoints_per_s"] =
        benchmark::Counter(double(rest.size()) * double(state.iterations()) / 1e6, benchmark::Counter::kIsRate);
}

// roofline/memcpy/<bytes>: the host copy of the bytes the apply stage reads and writes.
void roofline_memcpy(benchmark::State& state) {
    const std::size_t bytes = std::size_t(state.range(0));
    std::vector<char> src(bytes / 2, 1), dst(bytes / 2);
    for (auto _ : state) {
        std::memcpy(dst.data(), src.data(), src.size());
        benchmark::DoNotOptimize(dst.data());
        benchmark::ClobberMemory();
    }
    state.counters["GBps"] = benchmark::Counter(double(bytes) * double(state.iterations()) / 1e9,
                                                benchmark::Counter::kIsRate);
}

void vertex_args(benchmark::internal::Benchmark* b) {
    for (long v : {10000L, 100000L, 1000000L, 4000000L})
        for (int t : kThreads) b->Args({v, t});
    b->ArgNames({"", "threads"})->Unit(benchmark::kMillisecond)->UseRealTime();
}

void step_args(benchmark::internal::Benchmark* b) {
    for (long v : {100000L, 1000000L})
        for (int t : kThreads) b->Args({v, t});
    b->ArgNames({"", "threads"})->Unit(benchmark::kMillisecond)->UseRealTime();
}

BENCHMARK(apply_cpu)->Name("apply/cpu")->Apply(vertex_args);
BENCHMARK(apply_bound_cpu)->Name("apply_bound/cpu")->Apply(vertex_args);
BENCHMARK(step_cpu<Model::match>)->Name("step_match/cpu")->Apply(step_args);
BENCHMARK(step_cpu<Model::sheet>)->Name("step_sheet/cpu")->Apply(step_args);
BENCHMARK(inverse_cpu)
    ->Name("inverse/cpu")
    ->Args({1000000, 1})
    ->Args({1000000, 2})
    ->ArgNames({"", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(roofline_memcpy)
    ->Name("roofline/memcpy")
    ->Arg(long(1000000 * simffd::bench::kApplyBytesPerVertex))
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
