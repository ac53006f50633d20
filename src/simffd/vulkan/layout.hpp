// The host side of shaders/simffd_vk_layout.glsl: the same file, compiled as C++ with GLM
// types standing in for GLSL's, so binding numbers and push-constant/parameter layouts
// are written once. Internal to simffd::vulkan.
#pragma once

#include <cstddef>
#include <cstdint>

#include <glm/glm.hpp>

namespace simffd::vk::gpu {
using glm::ivec4;
using glm::mat4;
using glm::uvec4;
using glm::vec4;
using uint = std::uint32_t;

#include "simffd_vk_layout.glsl"

// std140/std430 agree with these C++ layouts only while every member keeps its size.
static_assert(sizeof(vec4) == 16 && sizeof(mat4) == 64 && sizeof(ivec4) == 16);
static_assert(sizeof(GpuParams) == 352);
static_assert(offsetof(GpuParams, object_to_world) == 96);
static_assert(offsetof(GpuParams, relax) == 304);
static_assert(offsetof(GpuParams, model_params) == 320);
static_assert(sizeof(AveragePush) == 24);
static_assert(sizeof(AverageFacesPush) == 16);
static_assert(sizeof(DrivePush) == 8);
static_assert(sizeof(LatticePush) == 8);
static_assert(sizeof(RelaxPush) == 8);
static_assert(sizeof(StatsPush) == 8);
static_assert(sizeof(ApplyPush) == 32);
static_assert(sizeof(NormalsPush) == 32);
static_assert(sizeof(InverseGrid) == 112);
static_assert(sizeof(MapPush) == 4);
}  // namespace simffd::vk::gpu
