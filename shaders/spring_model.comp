#version 450
#extension GL_GOOGLE_include_directive : require
// The sheet's spring model (issue 13.2; paper §3 "constants for a spring system along edges
// of the proxy ... simulated to equilibrium"): one Jacobi sweep, in → out (two buffers),
// one invocation per lattice vertex gathering its springs in adjacency order, like the CPU
// sheet_springs. Each spring's rest length is its rest length with the in-plane part shrunk
// by the mean fibre contraction of its two ends (simffd_spring_target); a vertex's
// contraction comes from the folds of its incident cells, the hotter face's share
// (simffd_vertex_contraction). The host dispatches it spring_iterations times.
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { RelaxPush pc; };

layout(std430, binding = SIMFFD_SPRING_OFFSETS) readonly buffer Offsets { uint spring_offsets[]; };
layout(std430, binding = SIMFFD_SPRING_NEIGHBOURS) readonly buffer Neighbours { uint neighbours[]; };
layout(std430, binding = SIMFFD_SPRING_REST) readonly buffer Rest { vec4 rest[]; };
layout(std430, binding = SIMFFD_SPRING_STATE) readonly buffer State { vec2 state[]; };
layout(std430, binding = SIMFFD_SPRING_IN) readonly buffer In { vec4 x_in[]; };
layout(std430, binding = SIMFFD_SPRING_OUT) writeonly buffer Out { vec4 x_out[]; };

// As sheet_contraction: incident cells in ascending order (cj outer, ci inner).
float contraction(uint v) {
    ivec3 n = params.lattice_cells.xyz;
    int i = int(v % uint(n.x + 1));
    int j = int((v / uint(n.x + 1)) % uint(n.y + 1));
    int k = int(v / uint((n.x + 1) * (n.y + 1)));
    float sign = k > 0 ? 1.0 : -1.0;
    float sum = 0.0;
    float count = 0.0;
    for (int cj = max(j - 1, 0); cj <= min(j, n.y - 1); ++cj)
        for (int ci = max(i - 1, 0); ci <= min(i, n.x - 1); ++ci) {
            sum += max(sign * state[ci + n.x * cj].x, 0.0);
            count += 1.0;
        }
    return simffd_vertex_contraction(sum, count, params.model_params[0].x, params.model_params[0].y);
}

void main() {
    uint v = simffd_invocation_index();
    if (v >= pc.vertex_count) return;
    vec3 x = x_in[v].xyz;
    vec3 r = rest[v].xyz;
    float s_v = contraction(v);
    vec4 sum = vec4(0.0);
    for (uint e = spring_offsets[v]; e < spring_offsets[v + 1u]; ++e) {
        uint u = neighbours[e];
        float target = simffd_spring_target(r, rest[u].xyz, params.lattice_z.xyz,
                                            0.5 * (s_v + contraction(u)));
        sum += simffd_spring_target_correction(x, x_in[u].xyz, target);
    }
    x_out[v] = vec4(simffd_relaxed_position(x, sum, 1.0), 0.0);
}
