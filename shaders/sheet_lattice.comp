#version 450
#extension GL_GOOGLE_include_directive : require
// Sheet lattice deformation accumulation (DESIGN §5): one invocation per lattice vertex
// gathers every cell's fold displacement in ascending cell order, from the rest lattice
// and the accumulated folds (never incremental), like the CPU sheet_lattice.
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { LatticePush pc; };

layout(std430, binding = SIMFFD_LATTICE_STATE) readonly buffer State { vec2 state[]; };
layout(std430, binding = SIMFFD_LATTICE_REST) readonly buffer Rest { vec4 rest[]; };
layout(std430, binding = SIMFFD_LATTICE_PIVOTS) readonly buffer Centers { vec4 cell_centers[]; };
layout(std430, binding = SIMFFD_LATTICE_DEFORMED) writeonly buffer Deformed { vec4 deformed[]; };

void main() {
    uint v = simffd_invocation_index();
    if (v >= pc.vertex_count) return;
    ivec3 n = params.lattice_cells.xyz;
    vec3 h = params.lattice_cell_size.xyz;
    vec3 r = rest[v].xyz;
    vec3 sum = vec3(0.0);
    for (int j = 0; j < n.y; ++j) {
        for (int i = 0; i < n.x; ++i) {
            int cell = i + n.x * j;
            float fold = state[cell].x;
            if (fold == 0.0) continue;
            bool along_y = simffd_fold_axis(i, j, int(params.sheet_policy.y),
                                            params.sheet_policy.z) == 1;
            vec3 u = along_y ? params.lattice_y.xyz : params.lattice_x.xyz;
            vec3 w = along_y ? params.lattice_x.xyz : params.lattice_y.xyz;
            sum += simffd_fold_displacement(r - cell_centers[cell].xyz, u, w,
                                            params.lattice_z.xyz, along_y ? h.x : h.y, fold,
                                            params.sheet_shape.x, params.sheet_shape.y,
                                            params.sheet_shape.z, int(params.sheet_policy.x));
        }
    }
    deformed[v] = vec4(r + sum, 0.0);
}
