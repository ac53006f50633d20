#version 450
#extension GL_GOOGLE_include_directive : require
// Step statistics (docs/design.md §6, §2): the worst spring stretch L/L0 before and after
// relaxation, and the number of tets of the relaxed lattice with non-positive volume.
// Invocation i handles spring i and tet i (5 per cell, cell-major). Both reductions are
// order-independent (max of non-negative floats compared as uints, an integer count), so
// the atomics keep runs bit-identical.
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { StatsPush pc; };

layout(std430, binding = SIMFFD_STATS_EDGES) readonly buffer Edges { uvec2 edges[]; };
layout(std430, binding = SIMFFD_STATS_EDGE_REST_LENGTHS) readonly buffer EdgeRest {
    float edge_rest_lengths[];
};
layout(std430, binding = SIMFFD_STATS_REST) readonly buffer Rest { vec4 rest[]; };
layout(std430, binding = SIMFFD_STATS_BEFORE) readonly buffer Before { vec4 before[]; };
layout(std430, binding = SIMFFD_STATS_AFTER) readonly buffer After { vec4 after[]; };
layout(std430, binding = SIMFFD_STATS_RESULT) buffer Result { uint result[]; };

void record_stretch(int slot, float ratio) {
    if (ratio == ratio) atomicMax(result[slot], floatBitsToUint(ratio));  // NaN never wins, as in std::max
}

void main() {
    uint i = simffd_invocation_index();
    if (i < pc.edge_count) {
        uvec2 e = edges[i];
        float l0 = edge_rest_lengths[i];
        record_stretch(SIMFFD_STAT_MAX_STRETCH_BEFORE, length(before[e.y].xyz - before[e.x].xyz) / l0);
        record_stretch(SIMFFD_STAT_MAX_STRETCH_AFTER, length(after[e.y].xyz - after[e.x].xyz) / l0);
    }
    if (i < pc.cell_count * 5u) {
        uint cell = i / 5u;
        int tet = int(i % 5u);
        ivec3 n = params.lattice_cells.xyz;
        ivec3 c = ivec3(int(cell) % n.x, (int(cell) / n.x) % n.y, int(cell) / (n.x * n.y));
        ivec4 corners = simffd_tet_corners(tet, (c.x + c.y + c.z) & 1);
        uvec4 v;
        for (int a = 0; a < 4; ++a) v[a] = simffd_lattice_vertex(c + simffd_corner_offset(corners[a]));
        mat3 rest_edges = simffd_edge_matrix(rest[v.x].xyz, rest[v.y].xyz, rest[v.z].xyz, rest[v.w].xyz);
        mat3 edges_after = simffd_edge_matrix(after[v.x].xyz, after[v.y].xyz, after[v.z].xyz, after[v.w].xyz);
        float rest_sign = determinant(rest_edges) < 0.0 ? -1.0 : 1.0;
        float volume = rest_sign * determinant(edges_after) / 6.0;  // as tet_volumes
        if (!(volume > 0.0)) atomicAdd(result[SIMFFD_STAT_INVERTED_TETS], 1u);
    }
}
