// libFuzzer target for the core API on arbitrary inputs: a mesh, fields and settings built
// from the fuzzer's bytes. Every input must either be rejected with simffd::Error or give
// finite positions and normals — never a crash, a hang or NaN.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include <fuzzer/FuzzedDataProvider.h>

#include <simffd/simffd.hpp>

namespace {

float any_float(FuzzedDataProvider& in) {
    // Mostly sane magnitudes, sometimes raw bit patterns (NaN, Inf, denormals).
    if (in.ConsumeBool()) return in.ConsumeFloatingPointInRange<float>(-1000.0f, 1000.0f);
    return in.ConsumeFloatingPoint<float>();
}

bool all_finite(const std::vector<glm::vec3>& v) {
    for (auto p : v)
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) return false;
    return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    FuzzedDataProvider in(data, size);
    simffd::Mesh mesh;
    const std::size_t vertices = in.ConsumeIntegralInRange<std::size_t>(0, 64);
    for (std::size_t v = 0; v < vertices; ++v)
        mesh.positions.push_back({any_float(in), any_float(in), any_float(in)});
    const std::size_t indices = in.ConsumeIntegralInRange<std::size_t>(0, 3 * 96);
    for (std::size_t i = 0; i < indices; ++i)
        mesh.indices.push_back(in.ConsumeIntegralInRange<std::uint32_t>(0, std::uint32_t(vertices + 2)));

    simffd::DeformerSettings settings;
    settings.model = in.ConsumeBool() ? simffd::Model::match : simffd::Model::sheet;
    settings.match.cells = in.ConsumeIntegralInRange<int>(-1, 40);
    settings.match.anchor = simffd::Anchor(in.ConsumeIntegralInRange<int>(0, 2));
    settings.match.alpha = any_float(in);
    settings.match.instantaneous = in.ConsumeBool();
    settings.sheet.cells_x = in.ConsumeIntegralInRange<int>(0, 12);
    settings.sheet.cells_y = in.ConsumeIntegralInRange<int>(0, 12);
    settings.sheet.alpha = any_float(in);
    settings.sheet.lift = any_float(in);
    settings.sheet.pull = any_float(in);
    settings.sheet.falloff = any_float(in);
    settings.sheet.axis_policy = simffd::FoldAxisPolicy(in.ConsumeIntegralInRange<int>(0, 3));
    settings.relax.tau = any_float(in);
    settings.relax.iterations = in.ConsumeIntegralInRange<int>(-1, 24);
    settings.padding = any_float(in);
    settings.threads = 1;
    const float dt = any_float(in);

    try {
        simffd::CpuDeformer deformer(mesh.view(), settings);
        const bool per_vertex = in.ConsumeBool();
        const std::size_t count = per_vertex ? mesh.positions.size() : mesh.indices.size() / 3;
        std::vector<float> temperature(count), rate(count);
        for (std::size_t i = 0; i < count; ++i) {
            temperature[i] = any_float(in);
            rate[i] = any_float(in);
        }
        const simffd::FieldsView fields{temperature.data(), rate.data(), count,
                                        per_vertex ? simffd::FieldDomain::per_vertex
                                                   : simffd::FieldDomain::per_triangle};
        for (int s = 0; s < 3; ++s) deformer.step(fields, dt);
        if (!all_finite(deformer.stages().positions) || !all_finite(deformer.stages().normals) ||
            !all_finite(deformer.stages().lattice_relaxed))
            std::abort();  // the library let a non-finite value through: a bug
    } catch (const simffd::Error&) {
        // A clear rejection is a correct answer to bad input.
    }
    return 0;
}
