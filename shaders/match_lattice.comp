#version 450
#extension GL_GOOGLE_include_directive : require
// The bent match lattice (docs/design.md §4): one invocation per lattice vertex. Each composes the
// chain of per-cell rotations from the anchor slice out to its own slice, in the same
// order as the CPU match_lattice (M_s = M_{s∓1} ∘ T_k), so both round alike; a 1×1×N
// lattice is small, so repeating the O(N) chain per vertex costs nothing worth a pass.
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { LatticePush pc; };

layout(std430, binding = SIMFFD_LATTICE_STATE) readonly buffer State { vec2 state[]; };
layout(std430, binding = SIMFFD_LATTICE_REST) readonly buffer Rest { vec4 rest[]; };
layout(std430, binding = SIMFFD_LATTICE_PIVOTS) readonly buffer Pivots { vec4 pivots[]; };
layout(std430, binding = SIMFFD_LATTICE_DEFORMED) writeonly buffer Deformed { vec4 deformed[]; };

// Where cell k turns: its rest pivot, moved toward the cooler side (match_bent_pivot); the
// most a bend may stretch a fibre is the relaxation's τ.
vec3 cell_pivot(int k) {
    vec2 half_extent = 0.5 * params.lattice_cell_size.xy * vec2(params.lattice_cells.xy);
    vec2 off = simffd_bend_pivot_offset(state[k], half_extent, params.lattice_cell_size.z,
                                        params.relax.x);
    return pivots[k].xyz + off.x * params.lattice_x.xyz + off.y * params.lattice_y.xyz;
}

// Rotation of cell k, reversed (sign −1) for slices below the anchor; the rotation vector
// is match_rotation_vector: ω = −θy·e_x + θx·e_y.
mat3 cell_rotation(int k, float sign) {
    vec2 bend = state[k];
    vec3 omega = -bend.y * params.lattice_x.xyz + bend.x * params.lattice_y.xyz;
    return simffd_rotation(sign * omega);
}

void main() {
    uint v = simffd_invocation_index();
    if (v >= pc.vertex_count) return;
    ivec3 n = params.lattice_cells.xyz;
    int slice = int(v) / ((n.x + 1) * (n.y + 1));
    int anchor = params.model_layout.x;
    vec3 x = rest[v].xyz;
    if (slice == anchor) {
        deformed[v] = vec4(x, 0.0);
        return;
    }
    // x ↦ A·x + b, composed cell by cell outward from the anchor.
    mat3 A = mat3(1.0);
    vec3 b = vec3(0.0);
    if (slice > anchor) {
        for (int s = anchor + 1; s <= slice; ++s) {
            vec3 c = cell_pivot(s - 1);
            mat3 R = cell_rotation(s - 1, 1.0);
            b = A * (c - R * c) + b;
            A = A * R;
        }
    } else {
        for (int s = anchor - 1; s >= slice; --s) {
            vec3 c = cell_pivot(s);
            mat3 R = cell_rotation(s, -1.0);
            b = A * (c - R * c) + b;
            A = A * R;
        }
    }
    deformed[v] = vec4(A * x + b, 0.0);
}
