#version 450
#extension GL_GOOGLE_include_directive : require
// Per-face averaging (docs/design.md §3), level 2: one workgroup of SIMFFD_AVERAGE_LANES
// invocations per proxy face reduces the face's block sums (average.comp) in the fixed
// order of simffd::FaceBins: lane i sums blocks i, i + LANES, ... in order, the pairwise
// tree adds the lanes, lane 0 writes the mean x_r + Σ / Σ A about the face's reference
// value x_r (all zero for an empty face).
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { AverageFacesPush pc; };

layout(std430, binding = SIMFFD_AVERAGE_FACES_BLOCK_OFFSETS) readonly buffer BlockOffsets { uint block_offsets[]; };
layout(std430, binding = SIMFFD_AVERAGE_FACES_BLOCK_SUMS) readonly buffer BlockSums { vec4 block_sums[]; };
layout(std430, binding = SIMFFD_AVERAGE_FACES_FACE_VALUES) writeonly buffer FaceValues { vec4 face_values[]; };
layout(std430, binding = SIMFFD_AVERAGE_FACES_TEMPERATURE) readonly buffer Temperature { float temperature[]; };
layout(std430, binding = SIMFFD_AVERAGE_FACES_PYROLYSIS) readonly buffer Pyrolysis { float pyrolysis[]; };
layout(std430, binding = SIMFFD_AVERAGE_FACES_FACE_REFS) readonly buffer FaceRefs { uvec2 face_refs[]; };

// The face's reference value, as average.comp.
vec2 face_ref(uint f) {
    const uint i = pc.per_triangle != 0u ? face_refs[f].y : face_refs[f].x;
    const float t = temperature[pc.temperature_base + i];
    const float p = pyrolysis[pc.pyrolysis_base + i];
    return vec2(simffd_is_finite(t) ? t : 0.0, simffd_is_finite(p) ? p : 0.0);
}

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
    if (lane == 0u) {
        const vec3 total = lanes[0];
        if (total.z > 0.0) {
            const vec2 ref = face_ref(f);
            precise vec2 mean = ref + total.xy / total.z;
            face_values[f] = vec4(mean, total.z, 0.0);
        } else {
            face_values[f] = vec4(0.0);
        }
    }
}
