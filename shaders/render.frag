// Two-sided Lambert + a little specular, plus the burn's glow as emission. Holes: where
// the interpolated burnt value reaches 0.5 the fragment is discarded (the edge follows the
// iso-line, not triangle edges); a band just inside the edge glows as a burning rim.
#version 450

layout(push_constant) uniform Push {
    mat4 view_proj;
    vec4 light_dir;
    vec4 eye;
} pc;

layout(location = 0) in vec3 v_position;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec3 v_albedo;
layout(location = 3) in vec3 v_emission;
layout(location = 4) in float v_burnt;

layout(location = 0) out vec4 out_color;

void main() {
    if (v_burnt >= 0.5) discard;
    vec3 view = normalize(pc.eye.xyz - v_position);
    vec3 n = v_normal;
    float len = length(n);
    n = len > 0.0 ? n / len : view;
    if (dot(n, view) < 0.0) n = -n;  // thin sheets: light the side we see
    vec3 l = normalize(pc.light_dir.xyz);
    float diffuse = max(dot(n, l), 0.0);
    float fill = 0.5 + 0.5 * n.z;    // sky-ish fill from above
    float spec = pow(max(dot(n, normalize(l + view)), 0.0), 32.0);
    vec3 color = v_albedo * (0.18 + 0.62 * diffuse + 0.2 * fill) + 0.08 * spec + v_emission;
    // The rim: dark ember red far from the edge → bright orange at it.
    float rim = smoothstep(0.3, 0.5, v_burnt);
    color = mix(color, vec3(1.0, 0.45, 0.08), rim * rim);
    out_color = vec4(min(color, vec3(1.0)), 1.0);
}
