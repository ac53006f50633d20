#version 450
#extension GL_GOOGLE_include_directive : require
// Per-face averaging (DESIGN §3), level 2: one workgroup of SIMFFD_AVERAGE_LANES
// invocations per proxy face reduces the face's block sums (average.comp) in the fixed
// order of simffd::FaceBins: lane i sums blocks i, i + LANES, ... in order, the pairwise
// tree adds the lanes, lane 0 writes the mean (all zero for an empty face).
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { AverageFacesPush pc; };

layout(std430, binding = SIMFFD_AVERAGE_FACES_BLOCK_OFFSETS) readonly buffer BlockOffsets { uint block_offsets[]; };
layout(std430, binding = SIMFFD_AVERAGE_FACES_BLOCK_SUMS) readonly buffer BlockSums { vec4 block_sums[]; };
layout(std430, binding = SIMFFD_AVERAGE_FACES_FACE_VALUES) writeonly buffer FaceValues { vec4 face_values[]; };

shared vec3 lanes[SIMFFD_AVERAGE_LANES];

void main() {
    const uint f = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    if (f >= pc.face_count) return;  // the whole workgroup, before any barrier
    const uint lane = gl_LocalInvocationID.x;
    const uint end = block_offsets[f + 1u];
    precise vec3 sum = vec3(0.0);
    for (uint b = block_offsets[f] + lane; b < end; b += SIMFFD_AVERAGE_LANES)
        sum = sum + block_sums[b].xyz;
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
    if (lane == 0u) face_values[f] = simffd_face_mean(lanes[0]);
}
