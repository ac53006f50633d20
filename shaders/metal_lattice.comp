#version 450
#extension GL_GOOGLE_include_directive : require
// The metal's deformed lattice (docs/design.md §12): one invocation per lattice vertex. The
// match's kinematic chain (match_lattice.comp, composed in the same order as the CPU's
// match_lattice) on the accumulated plastic bend; with both ends held (model_layout.w), then
// the rigid turn about the pin slice's centre that puts the roller slice back on its support
// line, each invocation composing the roller slice's chain too (a 1×1×N lattice is small).
#include "simffd_kernel.glsl"
#include "metal_shared.glsl"

layout(push_constant) uniform PushBlock { LatticePush pc; };

layout(std430, binding = SIMFFD_LATTICE_STATE) readonly buffer State { vec2 state[]; };
layout(std430, binding = SIMFFD_LATTICE_REST) readonly buffer Rest { vec4 rest[]; };
layout(std430, binding = SIMFFD_LATTICE_PIVOTS) readonly buffer Pivots { vec4 pivots[]; };
layout(std430, binding = SIMFFD_LATTICE_DEFORMED) writeonly buffer Deformed { vec4 deformed[]; };

// Rotation of cell k, reversed (sign −1) below the anchor: match_rotation_vector's ω.
mat3 cell_rotation(int k, float sign) {
    vec2 bend = state[k];
    vec3 omega = -bend.y * params.lattice_x.xyz + bend.x * params.lattice_y.xyz;
    return simffd_rotation(sign * omega);
}

// Slice `slice`'s rigid map x ↦ A·x + b, composed cell by cell outward from the anchor.
void chain(int slice, int anchor, out mat3 A, out vec3 b) {
    A = mat3(1.0);
    b = vec3(0.0);
    if (slice > anchor) {
        for (int s = anchor + 1; s <= slice; ++s) {
            vec3 c = pivots[s - 1].xyz;
            mat3 R = cell_rotation(s - 1, 1.0);
            b = A * (c - R * c) + b;
            A = A * R;
        }
    } else {
        for (int s = anchor - 1; s >= slice; --s) {
            vec3 c = pivots[s].xyz;
            mat3 R = cell_rotation(s, -1.0);
            b = A * (c - R * c) + b;
            A = A * R;
        }
    }
}

// The centre of slice s moved by (A, b), its vertices summed in index order as the CPU does.
vec3 slice_centre(int s, mat3 A, vec3 b) {
    ivec3 n = params.lattice_cells.xyz;
    vec3 c = vec3(0.0);
    for (int j = 0; j <= n.y; ++j)
        for (int i = 0; i <= n.x; ++i) c += A * rest[simffd_lattice_vertex(ivec3(i, j, s))].xyz + b;
    return c * (1.0 / float((n.x + 1) * (n.y + 1)));
}

void main() {
    uint v = simffd_invocation_index();
    if (v >= pc.vertex_count) return;
    ivec3 n = params.lattice_cells.xyz;
    int slice = int(v) / ((n.x + 1) * (n.y + 1));
    int anchor = params.model_layout.x;
    vec3 x = rest[v].xyz;
    mat3 A;
    vec3 b;
    if (slice != anchor) {
        chain(slice, anchor, A, b);
        x = A * x + b;
    }
    if (params.model_layout.w != 0) {
        int roller = params.model_layout.y;
        vec3 o = slice_centre(anchor, mat3(1.0), vec3(0.0));
        chain(roller, anchor, A, b);
        vec3 d = slice_centre(roller, A, b) - o;
        vec3 w = (roller > anchor ? 1.0 : -1.0) * params.lattice_z.xyz;
        vec3 dn = params.model_params[0].z * params.lattice_x.xyz + params.model_params[0].w * params.lattice_y.xyz;
        x = o + simffd_rotation(simffd_metal_roller_turn(d, w, dn)) * (x - o);
    }
    deformed[v] = vec4(x, 0.0);
}
