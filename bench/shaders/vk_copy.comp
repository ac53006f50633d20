#version 450
// The Vulkan roofline: a trivial vec4 copy of the bytes the apply stage reads and writes,
// one invocation per vec4, on the same device and queue as simffd's kernels.
layout(local_size_x = 64) in;
layout(push_constant) uniform PushBlock { uint count; } pc;
layout(std430, binding = 0) readonly buffer Src { vec4 src[]; };
layout(std430, binding = 1) writeonly buffer Dst { vec4 dst[]; };

void main() {
    uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
    if (i < pc.count) dst[i] = src[i];
}
