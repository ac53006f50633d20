// simffd_kernel.glsl — what every simffd compute kernel starts with: the shared math, the
// host/shader interface, the workgroup size as a specialization constant, and the
// parameter block. Include after `#extension GL_GOOGLE_include_directive : require`.
#ifndef SIMFFD_KERNEL_GLSL
#define SIMFFD_KERNEL_GLSL

#include "simffd_shared.glsl"
#include "simffd_vk_layout.glsl"

layout(local_size_x_id = SIMFFD_SPEC_WORKGROUP_SIZE) in;

layout(std140, binding = SIMFFD_BINDING_PARAMS) uniform ParamsBlock {
    GpuParams params;
};

// This invocation's linear index. Large dispatches are split over gl_NumWorkGroups.y rows
// by the host (maxComputeWorkGroupCount[0] may be as low as 65535), so every kernel indexes
// its work through this and ignores indices past its count.
uint simffd_invocation_index() {
    return (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * gl_WorkGroupSize.x +
           gl_LocalInvocationID.x;
}

// Linear lattice vertex index of grid vertex (i, j, k): i + (n_x+1)·(j + (n_y+1)·k).
uint simffd_lattice_vertex(ivec3 v) {
    ivec3 n = params.lattice_cells.xyz;
    return uint(v.x + (n.x + 1) * (v.y + (n.y + 1) * v.z));
}

// Where a rest point sits in the lattice, as simffd::locate_point: the clamped cell
// (simffd_cell_of), its tet from the clamped local coordinates (simffd_pick_tet), the
// tet's 4 lattice vertex indices and the weights at the unclamped coordinates (affine
// extrapolation outside the lattice, docs/design.md §2). Used by apply.comp and map_forward.comp.
struct SimffdRestLocation {
    TetPick pick;
    uvec4 vertices;
};

SimffdRestLocation simffd_locate_rest(vec3 p) {
    // Lattice::to_grid, the one shared function.
    vec3 grid = simffd_to_grid(p, params.lattice_origin.xyz, params.lattice_x, params.lattice_y,
                               params.lattice_z);
    ivec3 cell = simffd_cell_of(grid, params.lattice_cells.xyz);
    // Float clamping keeps finite points in range; this keeps NaN ones' indices in range.
    cell = clamp(cell, ivec3(0), params.lattice_cells.xyz - 1);
    SimffdRestLocation r;
    r.pick = simffd_pick_tet(grid - vec3(cell), (cell.x + cell.y + cell.z) & 1);
    for (int a = 0; a < 4; ++a)
        r.vertices[a] = simffd_lattice_vertex(cell + simffd_corner_offset(r.pick.corners[a]));
    return r;
}

#endif
