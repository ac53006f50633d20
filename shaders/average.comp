#version 450
#extension GL_GOOGLE_include_directive : require
// Per-face averaging (DESIGN §3), level 1: one workgroup of SIMFFD_AVERAGE_LANES
// invocations per block of the face-sorted bin table (at most SIMFFD_AVERAGE_BLOCK entries
// of one face, simffd::FaceBins). Lane i sums entries begin + i, begin + i + LANES, ... in
// order (at most BLOCK / LANES of them), then a fixed pairwise tree in shared memory adds
// the lanes. average_faces.comp reduces each face's block sums the same way. The CPU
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

shared vec3 lanes[SIMFFD_AVERAGE_LANES];

void main() {
    // The workgroup is the block (the host dispatches LANES invocations per block, in rows
    // of workgroups); a workgroup past the end leaves as a whole, before any barrier.
    const uint block = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    if (block >= pc.block_count) return;
    const uint lane = gl_LocalInvocationID.x;
    const uint b = pc.block_begin + block;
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
        sum = simffd_face_accumulate(sum, bin_areas[e - pc.entry_begin], t, p);
    }
    lanes[lane] = sum;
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
    if (lane == 0u) block_sums[b] = vec4(lanes[0], 0.0);
}
