#version 450
#extension GL_GOOGLE_include_directive : require
// Per-face averaging (docs/design.md §3), level 1: one workgroup of SIMFFD_AVERAGE_LANES
// invocations per block of the face-sorted bin table (at most SIMFFD_AVERAGE_BLOCK entries
// of one face, simffd::FaceBins). Per-vertex fields: lane i sums w_v·x_v over the block's
// vertices i, i + LANES, ... (at most 3·BLOCK / LANES), then a fixed pairwise tree in
// shared memory adds the lanes; a non-finite total (no-data values) sends the block down
// the per-triangle path, which per-triangle fields always take: lane i sums entries
// begin + i, begin + i + LANES, ... in order (at most BLOCK / LANES), then the tree. average_faces.comp reduces each face's block sums the same way. The CPU
// average_faces makes exactly these additions in this order (no atomics), so runs are
// bit-identical and match the reference. A chunk of the bin tables (one dispatch) holds
// whole blocks: blocks never cross a multiple of SIMFFD_AVERAGE_BLOCK entries, chunk
// starts are multiples of it.
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { AveragePush pc; };

layout(std430, binding = SIMFFD_AVERAGE_BLOCK_STARTS) readonly buffer BlockStarts { uint block_starts[]; };
layout(std430, binding = SIMFFD_AVERAGE_BIN_ENTRIES) readonly buffer BinEntries { uvec4 bin_entries[]; };
layout(std430, binding = SIMFFD_AVERAGE_BIN_AREAS) readonly buffer BinAreas { float bin_areas[]; };
layout(std430, binding = SIMFFD_AVERAGE_TEMPERATURE) readonly buffer Temperature { float temperature[]; };
layout(std430, binding = SIMFFD_AVERAGE_PYROLYSIS) readonly buffer Pyrolysis { float pyrolysis[]; };
layout(std430, binding = SIMFFD_AVERAGE_BLOCK_SUMS) writeonly buffer BlockSums { vec4 block_sums[]; };
layout(std430, binding = SIMFFD_AVERAGE_BLOCK_VERTEX_OFFSETS) readonly buffer BlockVertexOffsets { uint block_vertex_offsets[]; };
layout(std430, binding = SIMFFD_AVERAGE_BLOCK_VERTICES) readonly buffer BlockVertices { uint block_vertices[]; };
layout(std430, binding = SIMFFD_AVERAGE_BLOCK_VERTEX_WEIGHTS) readonly buffer BlockVertexWeights { float block_vertex_weights[]; };
layout(std430, binding = SIMFFD_AVERAGE_BLOCK_AREAS) readonly buffer BlockAreas { float block_areas[]; };
layout(std430, binding = SIMFFD_AVERAGE_FACE_REFS) readonly buffer FaceRefs { uvec2 face_refs[]; };
layout(std430, binding = SIMFFD_AVERAGE_BLOCK_FACES) readonly buffer BlockFaces { uint block_faces[]; };

// The face's reference value (simffd::FaceBins): every value is summed relative to it.
vec2 face_ref(uint f) {
    const uint i = pc.per_triangle != 0u ? face_refs[f].y : face_refs[f].x;
    const float t = temperature[pc.temperature_base + i];
    const float p = pyrolysis[pc.pyrolysis_base + i];
    return vec2(simffd_is_finite(t) ? t : 0.0, simffd_is_finite(p) ? p : 0.0);
}

shared vec3 lanes[SIMFFD_AVERAGE_LANES];

// lanes[0] = the fixed pairwise tree over the lanes (every invocation calls it).
void lane_tree(uint lane) {
    memoryBarrierShared();
    barrier();
    for (uint s = SIMFFD_AVERAGE_LANES / 2u; s > 0u; s >>= 1u) {
        if (lane < s) {
            precise vec3 pair = lanes[lane] + lanes[lane + s];
            lanes[lane] = pair;
        }
        memoryBarrierShared();
        barrier();
    }
}

void main() {
    // The workgroup is the block (the host dispatches LANES invocations per block, in rows
    // of workgroups); a workgroup past the end leaves as a whole, before any barrier.
    const uint block = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    if (block >= pc.block_count) return;
    const uint lane = gl_LocalInvocationID.x;
    const uint b = pc.block_begin + block;
    const vec2 ref = face_ref(block_faces[b]);
    if (pc.per_triangle == 0u) {
        // The per-vertex form (simffd::FaceBins): Σ w_v·x_v over the block's vertices.
        const uint vertices_end = block_vertex_offsets[b + 1u];
        precise vec2 vsum = vec2(0.0);
        for (uint i = block_vertex_offsets[b] + lane; i < vertices_end; i += SIMFFD_AVERAGE_LANES) {
            const uint v = block_vertices[i];
            const float w = block_vertex_weights[i];
            precise vec2 term = vec2(w * (temperature[pc.temperature_base + v] - ref.x),
                                     w * (pyrolysis[pc.pyrolysis_base + v] - ref.y));
            vsum = vsum + term;
        }
        lanes[lane] = vec3(vsum, 0.0);
        lane_tree(lane);
        const vec2 total = lanes[0].xy;  // the same for the whole workgroup
        if (simffd_is_finite(total.x) && simffd_is_finite(total.y)) {
            if (lane == 0u) block_sums[b] = vec4(total, block_areas[b], 0.0);
            return;
        }
        // Some vertex value is no data: sum the block per triangle (below), which leaves out
        // exactly the triangles that touch it. Everyone has read lanes[0] first.
        barrier();
    }
    const uint end = block_starts[b + 1u];
    precise vec3 sum = vec3(0.0);
    for (uint e = block_starts[b] + lane; e < end; e += SIMFFD_AVERAGE_LANES) {
        const uvec4 entry = bin_entries[e - pc.entry_begin];  // (triangle, v0, v1, v2)
        precise float t, p;
        if (pc.per_triangle != 0u) {
            t = temperature[pc.temperature_base + entry.x];
            p = pyrolysis[pc.pyrolysis_base + entry.x];
        } else {
            t = simffd_triangle_value(temperature[pc.temperature_base + entry.y],
                                      temperature[pc.temperature_base + entry.z],
                                      temperature[pc.temperature_base + entry.w]);
            p = simffd_triangle_value(pyrolysis[pc.pyrolysis_base + entry.y],
                                      pyrolysis[pc.pyrolysis_base + entry.z],
                                      pyrolysis[pc.pyrolysis_base + entry.w]);
        }
        precise float dt = t - ref.x, dp = p - ref.y;
        sum = simffd_face_accumulate(sum, bin_areas[e - pc.entry_begin], dt, dp);
    }
    lanes[lane] = sum;
    lane_tree(lane);
    if (lane == 0u) block_sums[b] = vec4(lanes[0], 0.0);
}
