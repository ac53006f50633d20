#version 450
#extension GL_GOOGLE_include_directive : require
// Per-face averaging (DESIGN §3): one invocation per proxy face gathers its triangles'
// values in CSR order, exactly like the CPU average_faces, so the sums round the same way
// and runs are bit-identical (no atomics). A face's list may span several chunks of the
// bin tables (one dispatch each, see VulkanDeformer): the running sums then wait in
// face_values between dispatches and the last chunk turns them into means.
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { AveragePush pc; };

layout(std430, binding = SIMFFD_AVERAGE_FACE_OFFSETS) readonly buffer FaceOffsets { uint face_offsets[]; };
layout(std430, binding = SIMFFD_AVERAGE_BIN_ENTRIES) readonly buffer BinEntries { uvec4 bin_entries[]; };
layout(std430, binding = SIMFFD_AVERAGE_BIN_AREAS) readonly buffer BinAreas { float bin_areas[]; };
layout(std430, binding = SIMFFD_AVERAGE_TEMPERATURE) readonly buffer Temperature { float temperature[]; };
layout(std430, binding = SIMFFD_AVERAGE_PYROLYSIS) readonly buffer Pyrolysis { float pyrolysis[]; };
layout(std430, binding = SIMFFD_AVERAGE_FACE_VALUES) buffer FaceValues { vec4 face_values[]; };

void main() {
    uint f = simffd_invocation_index();
    if (f >= pc.face_count) return;
    vec3 sum = pc.first_chunk != 0u ? vec3(0.0) : face_values[f].xyz;
    uint begin = max(face_offsets[f], pc.entry_begin);
    uint end = min(face_offsets[f + 1u], pc.entry_end);
    for (uint e = begin; e < end; ++e) {
        uvec4 entry = bin_entries[e - pc.entry_begin];  // (triangle, v0, v1, v2)
        float t, p;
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
    face_values[f] = pc.last_chunk != 0u ? simffd_face_mean(sum) : vec4(sum, 0.0);
}
