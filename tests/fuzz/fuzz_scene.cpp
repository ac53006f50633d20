// libFuzzer target for scene JSON: arbitrary bytes are parsed, converted and validated.
// The answer must be a valid scene or simffd::Error — never a crash or another exception.
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include <simffd/error.hpp>

#include "scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const nlohmann::json json = nlohmann::json::parse(data, data + size, nullptr, false);
    if (json.is_discarded()) return 0;  // not JSON: the loader's own parse error path
    try {
        const simffd::app::Scene scene = simffd::app::scene_from_json(json);
        simffd::app::validate_scene(scene);
        (void)simffd::app::scene_to_json(scene).dump();
    } catch (const simffd::Error&) {
    }
    return 0;
}
