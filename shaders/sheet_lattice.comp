#version 450
#extension GL_GOOGLE_include_directive : require
// Sheet lattice deformation accumulation (docs/design.md §5, issue 13.1): one invocation per lattice
// vertex gathers the fold displacement of the cells within reach in ascending cell order,
// from the rest lattice and the accumulated folds (never incremental), like the CPU
// sheet_lattice. sheet_policy.w & 15 is the fold mode (SIMFFD_FOLD_*), sheet_shape.w the
// hinge reach along the axis.
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { LatticePush pc; };

layout(std430, binding = SIMFFD_LATTICE_STATE) readonly buffer State { vec2 state[]; };
layout(std430, binding = SIMFFD_LATTICE_REST) readonly buffer Rest { vec4 rest[]; };
layout(std430, binding = SIMFFD_LATTICE_PIVOTS) readonly buffer Centers { vec4 cell_centers[]; };
layout(std430, binding = SIMFFD_LATTICE_DEFORMED) writeonly buffer Deformed { vec4 deformed[]; };

// Hinge folds and folds about any axis (issue 13.1), as the CPU sheet_lattice_general: the
// cells within simffd_sheet_reach, ascending (j outer, i inner), summed in lattice coordinates.
vec3 general_fold(vec3 r, ivec3 n, vec3 h) {
    int shape = int(params.sheet_policy.x);
    int policy = int(params.sheet_policy.y);
    int mode = int(params.sheet_policy.w & 15u);
    vec2 inv_h = vec2(1.0 / h.x, 1.0 / h.y);
    float reach = simffd_sheet_reach(params.sheet_shape.z, params.sheet_shape.w, shape, mode,
                                     h.x, h.y);
    vec3 g = r - params.lattice_origin.xyz;
    ivec2 ri = simffd_cell_range(dot(g, params.lattice_x.xyz) / h.x, reach / h.x, n.x);
    ivec2 rj = simffd_cell_range(dot(g, params.lattice_y.xyz) / h.y, reach / h.y, n.y);
    vec3 sum = vec3(0.0);
    for (int j = rj.x; j <= rj.y; ++j)
        for (int i = ri.x; i <= ri.y; ++i) {
            int cell = i + n.x * j;
            float fold = state[cell].x;
            if (fold == 0.0) continue;
            vec3 d = r - cell_centers[cell].xyz;
            vec3 q = vec3(dot(d, params.lattice_x.xyz), dot(d, params.lattice_y.xyz),
                          dot(d, params.lattice_z.xyz));
            sum += simffd_sheet_fold_term(q, simffd_fold_direction(i, j, policy, params.sheet_policy.z),
                                          inv_h, fold, params.sheet_shape.x, params.sheet_shape.y,
                                          params.sheet_shape.z, params.sheet_shape.w, params.relax.z,
                                          shape, mode);
        }
    return r + (sum.x * params.lattice_x.xyz + sum.y * params.lattice_y.xyz +
                sum.z * params.lattice_z.xyz);
}

void main() {
    uint v = simffd_invocation_index();
    if (v >= pc.vertex_count) return;
    ivec3 n = params.lattice_cells.xyz;
    vec3 h = params.lattice_cell_size.xyz;
    vec3 r = rest[v].xyz;
    if (int(params.sheet_policy.w & 15u) != SIMFFD_FOLD_LITERAL ||
        int(params.sheet_policy.y) == SIMFFD_AXIS_ANGLE) {
        deformed[v] = vec4(general_fold(r, n, h), 0.0);
        return;
    }
    // Literal eq. 4–6 with an axis-aligned policy (docs/design.md §5), unchanged:
    // Only cells within the window's reach across their fold axis can contribute: axis-x
    // cells of rows near the vertex, axis-y cells of columns near it. The range is a
    // superset (one extra cell each side covers rounding); the window itself still decides,
    // and the cells are visited in ascending order, so the sum is the full loop's.
    vec3 g = vec3(dot(r - params.lattice_origin.xyz, params.lattice_x.xyz) / h.x,
                  dot(r - params.lattice_origin.xyz, params.lattice_y.xyz) / h.y, 0.0);
    float reach = (int(params.sheet_policy.x) == SIMFFD_WINDOW_GAUSSIAN ? 2.0 : 1.0) *
                  params.sheet_shape.z;
    int row_lo = int(clamp(floor(g.y - 0.5 - reach) - 1.0, 0.0, float(n.y - 1)));
    int row_hi = int(clamp(ceil(g.y - 0.5 + reach) + 1.0, 0.0, float(n.y - 1)));
    int col_lo = int(clamp(floor(g.x - 0.5 - reach) - 1.0, 0.0, float(n.x - 1)));
    int col_hi = int(clamp(ceil(g.x - 0.5 + reach) + 1.0, 0.0, float(n.x - 1)));
    vec3 sum = vec3(0.0);
    for (int j = 0; j < n.y; ++j) {
        bool near_row = j >= row_lo && j <= row_hi;
        int i_begin = near_row ? 0 : col_lo;
        int i_end = near_row ? n.x - 1 : col_hi;
        for (int i = i_begin; i <= i_end; ++i) {
            int cell = i + n.x * j;
            float fold = state[cell].x;
            if (fold == 0.0) continue;
            bool along_y = simffd_fold_axis(i, j, int(params.sheet_policy.y),
                                            params.sheet_policy.z) == 1;
            // An axis-x cell off the near rows (or an axis-y cell off the near columns) is
            // outside its window: skip it without evaluating.
            if (!near_row && !along_y) continue;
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
