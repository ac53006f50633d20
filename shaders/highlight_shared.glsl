// highlight_shared.glsl — the highlight model's math (docs/design.md §11), shared verbatim by
// the CPU reference (src/simffd/highlight.cpp, inside namespace simffd::shared) and its
// kernels (highlight_drive.comp, highlight_lattice.comp). Include after simffd_shared.glsl;
// the same rules: values in, a value out, names GLSL and GLM spell alike.
#ifndef SIMFFD_HIGHLIGHT_SHARED_GLSL
#define SIMFFD_HIGHLIGHT_SHARED_GLSL

// A cell's target log-scale from the area-weighted field sum over its neighbourhood
// (sum.x = Σ A·v, sum.y = Σ A): g·(v̂ − ½) with v̂ the mean normalised to [low, high] and
// clamped to [0, 1]; 0 (neutral) where the neighbourhood holds no surface.
SIMFFD_FN float simffd_highlight_target(vec2 sum, float low, float high, float gain) {
    if (!(sum.y > 0.0f)) return 0.0f;
    float v = clamp((sum.x / sum.y - low) / (high - low), 0.0f, 1.0f);
    return gain * (v - 0.5f);
}

// A cell's state (ḡ, t): the running time-mean of its target and the clock, updated by one
// step of `dt` with target g. ḡ moves toward g by dt/(t + dt) (1 on the first step), so up
// to the clock's cap it is exactly ∫ g dt / ∫ dt, and a static field's mean is g and stays
// g; the clock stops at SIMFFD_STATE_CAP, after which ḡ follows a changing field as a
// moving average over about that many seconds. ḡ is a convex mix of targets, so it stays
// within ±|gain|/2 (no cap needed); a non-finite result keeps the state.
SIMFFD_FN vec2 simffd_highlight_accumulate(vec2 state, float target, float dt) {
    float t = min(state.y + dt, SIMFFD_STATE_CAP);
    vec2 next = vec2(state.x + (target - state.x) * (dt / (state.y + dt)), t);
    if (!simffd_is_finite(next.x) || !simffd_is_finite(next.y)) return state;
    return next;
}

// The log-scale a cell shows: its time-mean target (state.x, simffd_highlight_accumulate)
// eased in over `ramp_time` seconds of its clock (state.y) by a smoothstep, so the growth
// starts and ends gently.
SIMFFD_FN float simffd_highlight_log_scale(vec2 state, float ramp_time) {
    if (!(state.y > 0.0f)) return 0.0f;
    float u = clamp(state.y / ramp_time, 0.0f, 1.0f);
    return state.x * (u * u * (3.0f - 2.0f * u));
}

// A lattice edge's scale: the geometric mean of the scales of the `count` (1 to 4) cells
// that share it, from the sum of their log-scales; neighbouring edges share cells, which
// is what makes the transition between a grown and a shrunk cell gradual.
SIMFFD_FN float simffd_highlight_edge_scale(float log_sum, float count) {
    return exp(log_sum / count);
}

// Where a lattice vertex lies along one axis, from the origin of the frame: `before` is the
// sum of the scales of the edges before it on its lattice line, `total` that of the whole
// line, h the rest cell size and n the cells on the axis. Free: the line keeps its centre
// and each edge is h·scale long. Keep bounds: the line's ends stay on the rest lattice's
// boundary planes (0 and n·h, exactly) and the edges share that length by their scales.
SIMFFD_FN float simffd_highlight_coordinate(float before, float total, float h, int n,
                                            bool keep_bounds) {
    float extent = h * float(n);
    if (keep_bounds) return extent * (before / total);
    return 0.5f * extent + h * (before - 0.5f * total);
}

#endif
