// Vertex colours from each run's state (the renderer's VertexColor, RGBA8 albedo + emission):
// burning wood and paper, and the shared packing and easing the model views use.
#pragma once

#include <cstdint>

#include <glm/glm.hpp>

#include "renderer.hpp"

namespace simffd::app {

// Linear RGB in [0, 1] (clamped) → RGBA8, opaque.
std::uint32_t pack_color(glm::vec3 rgb);

// 0 below a, 1 above b, a smoothstep between.
float ease(float a, float b, float x);

// A burning surface at temperature T (K): `base` scorches above ~420 K and chars with the
// fuel it has lost; the glow goes dark red → orange → yellow from 650 to 1120 K, dimmer
// for embers (rate 0) than for a flaming surface.
VertexColor burn_color(glm::vec3 base, float T, float fuel, float initial_fuel, bool charred,
                       float rate);

}  // namespace simffd::app
