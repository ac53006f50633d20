#version 450
#extension GL_GOOGLE_include_directive : require
// The forward map (docs/design.md §8): arbitrary rest points → world, one invocation per point of
// one chunk. The apply kernel's position math (simffd_locate_rest, Σ λ_a·L'[corner_a], then
// object_to_world), without normals; points are 3 tightly packed floats in and out.
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { MapPush pc; };

layout(std430, binding = SIMFFD_FORWARD_LATTICE) readonly buffer Lattice { vec4 lattice[]; };
layout(std430, binding = SIMFFD_FORWARD_POINTS) readonly buffer Points { float points[]; };
layout(std430, binding = SIMFFD_FORWARD_OUTPUT) writeonly buffer Output { float words[]; };

void main() {
    uint i = simffd_invocation_index();
    if (i >= pc.point_count) return;
    vec3 p = vec3(points[3u * i], points[3u * i + 1u], points[3u * i + 2u]);
    SimffdRestLocation loc = simffd_locate_rest(p);
    uvec4 v = loc.vertices;
    vec4 w = loc.pick.weights;
    vec3 x = lattice[v.x].xyz * w.x + lattice[v.y].xyz * w.y + lattice[v.z].xyz * w.z +
             lattice[v.w].xyz * w.w;
    vec3 world = mat3(params.object_to_world) * x + params.object_to_world[3].xyz;
    words[3u * i] = world.x;
    words[3u * i + 1u] = world.y;
    words[3u * i + 2u] = world.z;
}
