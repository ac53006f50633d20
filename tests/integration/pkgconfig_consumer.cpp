// The smallest program a pkg-config user builds against an installed simffd:
//   c++ -std=c++20 pkgconfig_consumer.cpp $(pkg-config --cflags --libs simffd)
// It needs no Vulkan device. It checks that the library's symbols are there, including the
// type information an exception needs to be caught outside a shared libsimffd_core.
// Exit 0 on success, 1 on a wrong result.
#include <cstdio>
#include <string>
#include <vector>

#include <simffd/simffd.hpp>
#ifdef SIMFFD_CONSUMER_VULKAN
#include <simffd/vulkan.hpp>
#endif

int main() {
    const simffd::Mesh mesh = simffd::make_matchstick(500);
    simffd::DeformerSettings settings;
    settings.match.instantaneous = true;
    std::vector<float> temperature(mesh.positions.size(), 900.0f), rate(mesh.positions.size(), 0.05f);
    simffd::CpuDeformer deformer(mesh.view(), settings);
    deformer.step({temperature.data(), rate.data(), temperature.size()}, 0.1f);
    if (deformer.stages().positions.size() != mesh.positions.size()) return 1;

    bool caught = false;
    try {
        deformer.step({temperature.data(), rate.data(), 1}, 0.1f);  // too few field values
    } catch (const simffd::Error&) {
        caught = true;
    }
    if (!caught) {
        std::printf("simffd::Error thrown by the library was not caught as simffd::Error\n");
        return 1;
    }
#ifdef SIMFFD_CONSUMER_VULKAN
    if (std::string(simffd::vk::result_name(VK_ERROR_DEVICE_LOST)) != "VK_ERROR_DEVICE_LOST") return 1;
#endif
    std::printf("simffd %s via pkg-config: ok\n", simffd::version_string());
    return 0;
}
