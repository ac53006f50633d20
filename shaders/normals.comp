#version 450
#extension GL_GOOGLE_include_directive : require
// Smooth normals (docs/design.md §2): one invocation per mesh vertex of one chunk, after apply.comp
// wrote every vertex's world position. The vertex's corner terms are summed in the table's
// order (simffd::smooth_normals does the same on the CPU), normalized, and written at the
// caller's stride; where the sum vanishes, the rest normal mapped by normal_to_world.
// The loop runs over the vertex's own corners: its valence, not a mesh-sized range.
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { NormalsPush pc; };

layout(std430, binding = SIMFFD_NORMALS_OFFSETS) readonly buffer Offsets { uint offsets[]; };
layout(std430, binding = SIMFFD_NORMALS_CORNERS) readonly buffer Corners { uvec2 corners[]; };
layout(std430, binding = SIMFFD_NORMALS_POSITIONS) readonly buffer World { float world[]; };
layout(std430, binding = SIMFFD_NORMALS_REST_VERTICES) readonly buffer RestVertices { float rest_vertices[]; };
layout(std430, binding = SIMFFD_NORMALS_OUTPUT) writeonly buffer Output { float words[]; };

vec3 world_position(uint v) {
    return vec3(world[3u * v], world[3u * v + 1u], world[3u * v + 2u]);
}

void main() {
    uint i = simffd_invocation_index();
    if (i >= pc.vertex_count) return;
    uint v = pc.first_vertex + i;
    vec3 p = world_position(v);
    precise vec3 sum = vec3(0.0);
    for (uint e = offsets[v]; e < offsets[v + 1u]; ++e) {
        uvec2 c = corners[e - pc.corner_base];
        sum = sum + simffd_corner_normal(p, world_position(c.x), world_position(c.y));
    }
    uint r = 6u * i + 3u;
    vec3 m = mat3(params.normal_to_world) * vec3(rest_vertices[r], rest_vertices[r + 1u], rest_vertices[r + 2u]);
    float len = length(m);
    vec3 n = simffd_finish_normal(sum, pc.orientation, len > 0.0 ? m / len : vec3(0.0));
    uint out_word = pc.output_base + i * pc.output_stride + pc.normal_offset;
    words[out_word] = n.x;
    words[out_word + 1u] = n.y;
    words[out_word + 2u] = n.z;
}
