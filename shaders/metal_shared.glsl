// metal_shared.glsl — the metal model's per-cell formulas (docs/design.md §12), shared verbatim
// by the CPU reference (src/simffd/metal.cpp, C++ with GLM) and shaders/metal_drive.comp,
// under the rules of simffd_shared.glsl (include that first).
//
// A cell's constants (Binding::cell_data, metal_cell_data): (M, W, b̂x, b̂y) — the gravity
// bending moment M (N·m) at the cell's pivot from the weight it carries, the section modulus
// W (m³) about the bending axis, and the unit direction (in the lattice's e_x, e_y) the part
// beyond the cell turns toward: the load's ĝ held at one end, −ĝ with both ends held. The material: (σ_0 Pa, T_ref K, T_soft K, f_min).
#ifndef SIMFFD_METAL_SHARED_GLSL
#define SIMFFD_METAL_SHARED_GLSL

// Area-weighted mean T of a cell's four side faces (T, dP/dt, area, 0); a face without data
// (area 0, or T not finite) is left out; `fallback` when no face has data.
SIMFFD_FN float simffd_metal_cell_temperature(vec4 f0, vec4 f1, vec4 f2, vec4 f3, float fallback) {
    SIMFFD_PRECISE float sum = 0.0f;
    SIMFFD_PRECISE float area = 0.0f;
    if (f0.z > 0.0f && simffd_is_finite(f0.x)) { sum = sum + f0.x * f0.z; area = area + f0.z; }
    if (f1.z > 0.0f && simffd_is_finite(f1.x)) { sum = sum + f1.x * f1.z; area = area + f1.z; }
    if (f2.z > 0.0f && simffd_is_finite(f2.x)) { sum = sum + f2.x * f2.z; area = area + f2.z; }
    if (f3.z > 0.0f && simffd_is_finite(f3.x)) { sum = sum + f3.x * f3.z; area = area + f3.z; }
    return area > 0.0f ? sum / area : fallback;
}

// σ_y(T)/σ_0: 1 up to T_ref, falling linearly to f_min at T_soft, f_min beyond.
SIMFFD_FN float simffd_metal_yield_fraction(float t, float t_ref, float t_soft, float min_fraction) {
    float s = clamp((t - t_ref) / (t_soft - t_ref), 0.0f, 1.0f);
    return 1.0f - (1.0f - min_fraction) * s;
}

// Fracture risk r = |M| / M_y with the yield moment M_y = σ_y(T)·W (> 0 for valid params).
SIMFFD_FN float simffd_metal_risk(float t, vec4 cell, vec4 material) {
    SIMFFD_PRECISE float yield_moment =
        material.x * simffd_metal_yield_fraction(t, material.y, material.z, material.w) * cell.y;
    return abs(cell.x) / yield_moment;
}

// Plastic bend rate (rad/s, the match's (θx, θy) layout): rate·max(0, r − 1) toward ĝ. The
// excess is capped at 1e6 so a vanishing yield gives a huge but finite rate (the
// accumulation's max_angle clamp then holds the bend).
SIMFFD_FN vec2 simffd_metal_bend_rate(float risk, vec4 cell, float plastic_rate) {
    float excess = min(max(risk - 1.0f, 0.0f), 1.0e6f);
    return (plastic_rate * excess) * vec2(cell.z, cell.w);
}

// Both ends held (a pin and a roller): the rigid turn about the pin slice's centre o that
// puts the roller slice's centre back on its support line. d = roller centre − o after the
// chain, w = the rest direction from o to the roller (unit), dn = the unit load direction
// (⊥ w; either sign gives the same turn). The rotation vector −α·(w × dn),
// α = atan(d·dn, d·w): the roller slides along w.
SIMFFD_FN vec3 simffd_metal_roller_turn(vec3 d, vec3 w, vec3 dn) {
    float alpha = atan(dot(d, dn), dot(d, w));
    return -alpha * cross(w, dn);
}

#endif
