#version 450
#extension GL_GOOGLE_include_directive : require
// The highlight model's drive (docs/design.md §11): one invocation per cell. The faces are the
// cells; the cell's target log-scale comes from the area-weighted field mean over its
// (2r+1)³ neighbourhood, summed in the order of the CPU highlight_drive; the state
// (running mean of g, clock) follows simffd_highlight_accumulate, as the CPU's.
#include "simffd_kernel.glsl"
#include "highlight_shared.glsl"

layout(push_constant) uniform PushBlock { DrivePush pc; };

layout(std430, binding = SIMFFD_DRIVE_FACE_VALUES) readonly buffer FaceValues { vec4 face_values[]; };
layout(std430, binding = SIMFFD_DRIVE_DRIVE) writeonly buffer Drive { vec2 drive[]; };
layout(std430, binding = SIMFFD_DRIVE_STATE) buffer State { vec2 state[]; };

void main() {
    uint c = simffd_invocation_index();
    if (c >= pc.cell_count) return;
    ivec3 n = params.lattice_cells.xyz;
    ivec3 cell = ivec3(int(c) % n.x, (int(c) / n.x) % n.y, int(c) / (n.x * n.y));
    vec4 hp = params.model_params[0];  // low, high, gain, radius
    int r = int(hp.w);
    vec2 sum = vec2(0.0);
    for (int ck = max(cell.z - r, 0); ck <= min(cell.z + r, n.z - 1); ++ck)
        for (int cj = max(cell.y - r, 0); cj <= min(cell.y + r, n.y - 1); ++cj)
            for (int ci = max(cell.x - r, 0); ci <= min(cell.x + r, n.x - 1); ++ci) {
                vec4 f = face_values[ci + n.x * (cj + n.y * ck)];
                sum += vec2(f.z * f.x, f.z);
            }
    vec2 d = vec2(simffd_highlight_target(sum, hp.x, hp.y, hp.z), 1.0);
    drive[c] = d;
    state[c] = simffd_highlight_accumulate(state[c], d.x, pc.dt);
}
