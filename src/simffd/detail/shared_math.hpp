// The GLSL/C++ shared math (shaders/simffd_shared.glsl) seen from C++: GLM spells every
// GLSL name the file uses the same way, so it is included here unchanged.
#pragma once

#include <glm/glm.hpp>

namespace simffd::shared {
using glm::ivec2;
using glm::ivec3;
using glm::ivec4;
using glm::mat3;
using glm::vec2;
using glm::vec3;
using glm::vec4;
using uint = unsigned int;
using glm::abs;
using glm::clamp;
using glm::cos;
using glm::cross;
using glm::determinant;
using glm::dot;
using glm::exp;
using glm::floatBitsToUint;
using glm::inversesqrt;
using glm::length;
using glm::ceil;
using glm::floor;
using glm::sqrt;
using glm::max;
using glm::min;
using glm::sign;
using glm::sin;
using glm::transpose;

#include "simffd_shared.glsl"
}  // namespace simffd::shared
