// Uses simffd the way a renderer would: the CPU reference, then the Vulkan backend on a
// headless context. Exit 0 on success; 1 on wrong results; 2 when Vulkan is unavailable
// and not required (CI=true makes it required).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include <simffd/simffd.hpp>
#include <simffd/vulkan.hpp>

int main() {
    const simffd::Mesh mesh = simffd::make_matchstick(2000);
    simffd::DeformerSettings settings;
    settings.match.instantaneous = true;
    std::vector<float> temperature(mesh.positions.size()), rate(mesh.positions.size(), 0.05f);
    for (std::size_t v = 0; v < mesh.positions.size(); ++v)
        temperature[v] = mesh.positions[v].z > 0.0f ? 900.0f : 700.0f;  // hotter on top
    const simffd::FieldsView fields{temperature.data(), rate.data(), temperature.size()};

    simffd::CpuDeformer cpu(mesh.view(), settings);
    cpu.step(fields, 0.1f);
    float lift = -1e30f;
    for (std::size_t v = 0; v < mesh.positions.size(); ++v)
        lift = std::max(lift, cpu.stages().positions[v].z - mesh.positions[v].z);
    std::printf("simffd %s: cpu lift of the free end %.4f\n", simffd::version_string(), lift);
    if (!(lift > 0.0f)) return 1;

    try {
        auto context = simffd::vk::Context::create_headless();
        simffd::vk::VulkanDeformer gpu(context, mesh.view(), settings);
        gpu.step(fields, 0.1f);
        simffd::StageData stages;
        gpu.read_stages(stages);
        float worst = 0.0f;
        for (std::size_t v = 0; v < mesh.positions.size(); ++v)
            worst = std::max(worst, glm::length(stages.positions[v] - cpu.stages().positions[v]));
        std::printf("vulkan on %s: max |gpu - cpu| = %.2e\n", context->device_name().c_str(), worst);
        return worst < 1e-3f ? 0 : 1;
    } catch (const simffd::Error& e) {
        const char* ci = std::getenv("CI");
        std::printf("vulkan unavailable: %s\n", e.what());
        return ci && std::strcmp(ci, "true") == 0 ? 1 : 2;
    }
}
