#version 450
#extension GL_GOOGLE_include_directive : require
// Strain-limiting Jacobi (docs/design.md §6), in → out (two buffers, never in place): one
// invocation per lattice vertex gathers its springs in adjacency order, like the CPU
// relax_iteration.
//
// Two modes. pc.iterations == 0: one iteration, IN → OUT; the host dispatches it K times
// with barriers in between (large lattices). pc.iterations == K: all K iterations in this
// one dispatch, which must be a single workgroup (a small lattice: the host uses it when
// the lattice has no more vertices than the workgroup has invocations). Iteration 0 reads
// IN and writes OUT, then they alternate OUT → SPARE → OUT ..., with a buffer barrier
// between iterations; the result lands where the K-dispatch mode leaves it (OUT for odd K,
// SPARE for even), so both modes give the same bits.
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { RelaxPush pc; };

layout(std430, binding = SIMFFD_RELAX_OFFSETS) readonly buffer Offsets { uint spring_offsets[]; };
layout(std430, binding = SIMFFD_RELAX_NEIGHBOURS) readonly buffer Neighbours { uint neighbours[]; };
layout(std430, binding = SIMFFD_RELAX_REST_LENGTHS) readonly buffer RestLengths { float rest_lengths[]; };
layout(std430, binding = SIMFFD_RELAX_PINNED) readonly buffer Pinned { uint pinned[]; };
layout(std430, binding = SIMFFD_RELAX_IN) readonly buffer In { vec4 x_in[]; };
layout(std430, binding = SIMFFD_RELAX_OUT) coherent buffer Out { vec4 x_out[]; };
layout(std430, binding = SIMFFD_RELAX_SPARE) coherent buffer Spare { vec4 x_spare[]; };

const uint FROM_IN = 0u, FROM_OUT = 1u, FROM_SPARE = 2u;

vec3 position(uint from, uint v) {
    if (from == FROM_IN) return x_in[v].xyz;
    if (from == FROM_OUT) return x_out[v].xyz;
    return x_spare[v].xyz;
}

// One Jacobi update of vertex v, reading `from`, writing OUT (to_out) or SPARE.
void relax_vertex(uint v, uint from, bool to_out) {
    vec3 x = position(from, v);
    vec3 result = x;
    if (pinned[v] == 0u) {
        vec4 sum = vec4(0.0);
        for (uint e = spring_offsets[v]; e < spring_offsets[v + 1u]; ++e) {
            uint u = neighbours[e];
            sum += simffd_spring_correction(x, position(from, u), rest_lengths[e], params.relax.x,
                                            pinned[u] != 0u);
        }
        result = simffd_relaxed_position(x, sum, params.relax.y);
    }
    if (to_out)
        x_out[v] = vec4(result, 0.0);
    else
        x_spare[v] = vec4(result, 0.0);
}

void main() {
    if (pc.iterations == 0u) {
        uint v = simffd_invocation_index();
        if (v < pc.vertex_count) relax_vertex(v, FROM_IN, true);
        return;
    }
    for (uint it = 0u; it < pc.iterations; ++it) {
        const uint from = it == 0u ? FROM_IN : (it % 2u == 1u ? FROM_OUT : FROM_SPARE);
        for (uint v = gl_LocalInvocationID.x; v < pc.vertex_count; v += gl_WorkGroupSize.x)
            relax_vertex(v, from, it % 2u == 0u);
        memoryBarrierBuffer();
        barrier();
    }
}
