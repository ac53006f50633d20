#version 450
#extension GL_GOOGLE_include_directive : require
// One strain-limiting Jacobi iteration (DESIGN §6), in → out (two buffers, never in
// place): one invocation per lattice vertex gathers its springs in adjacency order, like
// the CPU relax_iteration. The host dispatches it K times with barriers in between.
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { RelaxPush pc; };

layout(std430, binding = SIMFFD_RELAX_OFFSETS) readonly buffer Offsets { uint spring_offsets[]; };
layout(std430, binding = SIMFFD_RELAX_NEIGHBOURS) readonly buffer Neighbours { uint neighbours[]; };
layout(std430, binding = SIMFFD_RELAX_REST_LENGTHS) readonly buffer RestLengths { float rest_lengths[]; };
layout(std430, binding = SIMFFD_RELAX_PINNED) readonly buffer Pinned { uint pinned[]; };
layout(std430, binding = SIMFFD_RELAX_IN) readonly buffer In { vec4 x_in[]; };
layout(std430, binding = SIMFFD_RELAX_OUT) writeonly buffer Out { vec4 x_out[]; };

void main() {
    uint v = simffd_invocation_index();
    if (v >= pc.vertex_count) return;
    vec3 x = x_in[v].xyz;
    if (pinned[v] != 0u) {
        x_out[v] = vec4(x, 0.0);
        return;
    }
    vec4 sum = vec4(0.0);
    for (uint e = spring_offsets[v]; e < spring_offsets[v + 1u]; ++e) {
        uint u = neighbours[e];
        sum += simffd_spring_correction(x, x_in[u].xyz, rest_lengths[e], params.relax.x,
                                        pinned[u] != 0u);
    }
    x_out[v] = vec4(simffd_relaxed_position(x, sum, params.relax.y), 0.0);
}
