// The app's renderer: draws the vertex buffer simffd's apply stage writes
// ({position, normal}, 24 bytes, binding 0) with per-vertex colours (binding 1) and
// how burnt away each vertex is (binding 2).
#version 450

layout(location = 0) in vec3 in_position;  // deformed, world space
layout(location = 1) in vec3 in_normal;    // deformed (cof(F)·n), unit
layout(location = 2) in vec4 in_albedo;
layout(location = 3) in vec4 in_emission;
layout(location = 4) in float in_burnt;    // 0 intact … 1 burnt away

layout(push_constant) uniform Push {
    mat4 view_proj;
    vec4 light_dir;  // towards the light
    vec4 eye;
} pc;

layout(location = 0) out vec3 v_position;
layout(location = 1) out vec3 v_normal;
layout(location = 2) out vec3 v_albedo;
layout(location = 3) out vec3 v_emission;
layout(location = 4) out float v_burnt;

void main() {
    v_position = in_position;
    v_normal = in_normal;
    v_albedo = in_albedo.rgb;
    v_emission = in_emission.rgb;
    v_burnt = in_burnt;
    gl_Position = pc.view_proj * vec4(in_position, 1.0);
}
