#version 450
#extension GL_GOOGLE_include_directive : require
// The highlight model's lattice (docs/design.md §11): one invocation per lattice vertex. Each
// of its three coordinates is its place on its lattice line, re-spaced by the scales of the
// line's edges (each the geometric mean of the ≤ 4 cells sharing it): the same loops, in
// the same order, as line_coordinate in src/simffd/highlight.cpp. A line holds at most
// n cells × 4, so repeating it per vertex is cheap next to a reduction pass.
#include "simffd_kernel.glsl"
#include "highlight_shared.glsl"

layout(push_constant) uniform PushBlock { LatticePush pc; };

layout(std430, binding = SIMFFD_LATTICE_STATE) readonly buffer State { vec2 state[]; };
layout(std430, binding = SIMFFD_LATTICE_DEFORMED) writeonly buffer Deformed { vec4 deformed[]; };

float log_scale(ivec3 cell) {
    ivec3 n = params.lattice_cells.xyz;
    return simffd_highlight_log_scale(state[cell.x + n.x * (cell.y + n.y * cell.z)],
                                      params.model_params[1].x);
}

float line_coordinate(ivec3 v, int axis) {
    ivec3 n = params.lattice_cells.xyz;
    int b = (axis + 1) % 3, c = (axis + 2) % 3;
    float before = 0.0, total = 0.0;
    for (int e = 0; e < n[axis]; ++e) {
        if (e == v[axis]) before = total;
        float sum = 0.0, count = 0.0;
        for (int cc = max(v[c] - 1, 0); cc <= min(v[c], n[c] - 1); ++cc)
            for (int cb = max(v[b] - 1, 0); cb <= min(v[b], n[b] - 1); ++cb) {
                ivec3 cell;
                cell[axis] = e;
                cell[b] = cb;
                cell[c] = cc;
                sum += log_scale(cell);
                count += 1.0;
            }
        total += simffd_highlight_edge_scale(sum, count);
    }
    if (v[axis] == n[axis]) before = total;
    return simffd_highlight_coordinate(before, total, params.lattice_cell_size[axis], n[axis],
                                       params.model_params[1].y != 0.0);
}

void main() {
    uint v = simffd_invocation_index();
    if (v >= pc.vertex_count) return;
    ivec3 n = params.lattice_cells.xyz;
    ivec3 g = ivec3(int(v) % (n.x + 1), (int(v) / (n.x + 1)) % (n.y + 1), int(v) / ((n.x + 1) * (n.y + 1)));
    float x = line_coordinate(g, 0), y = line_coordinate(g, 1), z = line_coordinate(g, 2);
    vec3 p = params.lattice_origin.xyz + x * params.lattice_x.xyz + y * params.lattice_y.xyz +
             z * params.lattice_z.xyz;
    deformed[v] = vec4(p, 0.0);
}
