#version 450
#extension GL_GOOGLE_include_directive : require
// Per-cell drive D and its accumulation into the bend/fold state (DESIGN §4, §5): one
// invocation per cell. Match cell k: D of the (+x,−x) and (+y,−y) face pairs; sheet cell:
// D of (top, bottom) in .x. The same shared formulas as match_drive/sheet_drive.
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { DrivePush pc; };

layout(std430, binding = SIMFFD_DRIVE_FACE_VALUES) readonly buffer FaceValues { vec4 face_values[]; };
layout(std430, binding = SIMFFD_DRIVE_DRIVE) writeonly buffer Drive { vec2 drive[]; };
layout(std430, binding = SIMFFD_DRIVE_STATE) buffer State { vec2 state[]; };

float drive_of(uint face_i, uint face_j) {
    return simffd_drive(face_values[face_i], face_values[face_j], params.drive.x,
                        params.drive.y, params.drive.z, params.drive.w);
}

void main() {
    uint c = simffd_invocation_index();
    if (c >= pc.cell_count) return;
    vec2 d = vec2(0.0);
    if (params.lattice_cells.w == SIMFFD_MODEL_MATCH) {
        d.x = drive_of(4u * c + 0u, 4u * c + 1u);  // +x, −x
        d.y = drive_of(4u * c + 2u, 4u * c + 3u);  // +y, −y
    } else {
        d.x = drive_of(2u * c + 0u, 2u * c + 1u);  // top, bottom
    }
    drive[c] = d;
    float limit = params.accumulate.x;
    bool instantaneous = params.accumulate.y != 0.0;
    vec2 s = state[c];
    s.x = simffd_accumulate(s.x, d.x, pc.dt, limit, instantaneous);
    s.y = simffd_accumulate(s.y, d.y, pc.dt, limit, instantaneous);
    if (params.lattice_cells.w == SIMFFD_MODEL_MATCH) s = simffd_limit_bend(s, params.accumulate.zw);
    state[c] = s;
}
