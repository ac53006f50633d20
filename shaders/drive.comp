#version 450
#extension GL_GOOGLE_include_directive : require
// Per-cell drive D and its accumulation into the bend/fold state (docs/design.md §4, §5): one
// invocation per cell. The face layout is the model's (params.model_layout): two pairs per
// cell (the match: (+x,−x), (+y,−y)) or one (the sheet: (top, bottom) in .x). The same
// shared formulas as match_drive/sheet_drive.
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
    uint pairs = uint(params.model_layout.y);
    uint first = 2u * pairs * c;
    d.x = drive_of(first, first + 1u);                           // +x, −x | top, bottom
    if (pairs == 2u) d.y = drive_of(first + 2u, first + 3u);     // +y, −y
    drive[c] = d;
    float limit = params.accumulate.x;
    bool instantaneous = params.accumulate.y != 0.0;
    vec2 s = state[c];
    s.x = simffd_accumulate(s.x, d.x, pc.dt, limit, instantaneous);
    s.y = simffd_accumulate(s.y, d.y, pc.dt, limit, instantaneous);
    if (params.model_layout.z != 0) s = simffd_limit_bend(s, params.accumulate.zw);
    state[c] = s;
}
