#version 450
#extension GL_GOOGLE_include_directive : require
// The metal model's drive (docs/design.md §12): one invocation per cell. Cell temperature from
// its four side faces, yield moment from σ_y(T), fracture risk against the cell's gravity
// moment (SIMFFD_DRIVE_CELL_DATA), and the plastic bend rate accumulated into the state as
// drive.comp does (never decreasing: the rate points along the fixed ĝ and is >= 0).
// The same shared formulas as metal_drive on the CPU.
#include "simffd_kernel.glsl"
#include "metal_shared.glsl"

layout(push_constant) uniform PushBlock { DrivePush pc; };

layout(std430, binding = SIMFFD_DRIVE_FACE_VALUES) readonly buffer FaceValues { vec4 face_values[]; };
layout(std430, binding = SIMFFD_DRIVE_DRIVE) writeonly buffer Drive { vec2 drive[]; };
layout(std430, binding = SIMFFD_DRIVE_STATE) buffer State { vec2 state[]; };
layout(std430, binding = SIMFFD_DRIVE_CELL_DATA) readonly buffer CellData { vec4 cell_data[]; };

void main() {
    uint c = simffd_invocation_index();
    if (c >= pc.cell_count) return;
    uint f = 4u * c;
    // model_params[0]: (plastic rate rad/s, fallback temperature K); drive: the material.
    float t = simffd_metal_cell_temperature(face_values[f], face_values[f + 1u], face_values[f + 2u],
                                            face_values[f + 3u], params.model_params[0].y);
    vec4 cell = cell_data[c];
    float risk = simffd_metal_risk(t, cell, params.drive);
    vec2 d = simffd_metal_bend_rate(risk, cell, params.model_params[0].x);
    drive[c] = d;
    float limit = params.accumulate.x;
    vec2 s = state[c];
    s.x = simffd_accumulate(s.x, d.x, pc.dt, limit, false);
    s.y = simffd_accumulate(s.y, d.y, pc.dt, limit, false);
    state[c] = s;
}
