#include "colors.hpp"

#include <algorithm>

namespace simffd::app {

std::uint32_t pack_color(glm::vec3 c) {
    glm::uvec3 u = glm::uvec3(glm::clamp(c, 0.0f, 1.0f) * 255.0f + 0.5f);
    return u.x | (u.y << 8) | (u.z << 16) | 0xff000000u;
}

float ease(float a, float b, float x) {
    float t = std::clamp((x - a) / (b - a), 0.0f, 1.0f);
    return t * t * (3.0f - 2.0f * t);
}

VertexColor burn_color(glm::vec3 base, float T, float fuel, float initial_fuel, bool charred,
                       float rate) {
    const glm::vec3 scorched(0.36f, 0.2f, 0.09f), char_black(0.045f, 0.04f, 0.035f);
    float burnt = charred ? 1.0f : ease(0.1f, 0.8f, 1.0f - fuel / std::max(initial_fuel, 1e-6f));
    glm::vec3 albedo = glm::mix(base, scorched, 0.7f * ease(420.0f, 620.0f, T));
    albedo = glm::mix(albedo, char_black, burnt);
    float g = ease(650.0f, 1120.0f, T);
    glm::vec3 ramp = g < 0.6f ? glm::mix(glm::vec3(0.45f, 0.02f, 0.0f), glm::vec3(1.0f, 0.32f, 0.02f), g / 0.6f)
                              : glm::mix(glm::vec3(1.0f, 0.32f, 0.02f), glm::vec3(1.0f, 0.8f, 0.35f), (g - 0.6f) / 0.4f);
    float strength = g * (rate > 0.0f ? 1.0f : 0.6f);
    return {pack_color(albedo), pack_color(ramp * strength)};
}

}  // namespace simffd::app
