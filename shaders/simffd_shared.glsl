// simffd_shared.glsl — math shared verbatim by the CPU reference (C++ with GLM) and the
// compute shaders (GLSL), so the two backends cannot drift apart. docs/design.md §2, §4, §5.
//
// Rules for this file: plain functions, values in and a value out (no references, no
// `out` parameters, no arrays), only names that GLSL and GLM spell the same way.
// C++ includes it through src/simffd/detail/shared_math.hpp, inside namespace
// simffd::shared; GLSL includes it with GL_GOOGLE_include_directive.
#ifndef SIMFFD_SHARED_GLSL
#define SIMFFD_SHARED_GLSL

#ifdef __cplusplus
#define SIMFFD_FN inline
#define SIMFFD_PRECISE
#else
#define SIMFFD_FN
// No contraction into fused multiply-adds and no reassociation: what C++ computes with
// -ffp-contract=off. Used where a rounding difference would change a discrete choice.
#define SIMFFD_PRECISE precise
#endif

const float SIMFFD_PI = 3.14159265358979f;

// Window shapes for the sheet fold falloff (docs/design.md §5).
const int SIMFFD_WINDOW_COSINE = 0;
const int SIMFFD_WINDOW_GAUSSIAN = 1;

// Fold-axis policies for the sheet (docs/design.md §5).
const int SIMFFD_AXIS_ALTERNATE = 0;
const int SIMFFD_AXIS_X = 1;
const int SIMFFD_AXIS_Y = 2;
const int SIMFFD_AXIS_RANDOM = 3;
const int SIMFFD_AXIS_ANGLE = 4;  // any angle in [0, π), a hash of (i, j, seed)

// How a sheet cell's fold moves the lattice (issue 13.1), and the sheet's model (13.2).
const int SIMFFD_FOLD_LITERAL = 0;   // eq. 4–6 as printed: A·|a|·w(b̃)·(λ·n − μ·b̃·v)
const int SIMFFD_FOLD_HINGE = 1;     // a local rotation about the fold axis
const int SIMFFD_SHEET_FOLD = 0;     // the fold superposition (paper §5)
const int SIMFFD_SHEET_SPRINGS = 1;  // a spring system simulated toward equilibrium (§3)

// A point's tetrahedron inside one lattice cell: `corners` are cube-corner numbers
// c = a + 2b + 4c of the cell, `weights` the barycentric coordinates for them.
struct TetPick {
    int tet;        // 0..3 corner tets, 4 the central tet (in the cell's own configuration)
    ivec4 corners;
    vec4 weights;
};

// True when the float is neither NaN nor ±Inf, by its bits (immune to fast-math).
SIMFFD_FN bool simffd_is_finite(float x) {
    return (floatBitsToUint(x) & 0x7f800000u) != 0x7f800000u;
}

// Grid coordinates of a rest point (docs/design.md §2): per axis a, ((p − o)·e_a) · (1/h_a), the dot
// summed x, y, z in that order. `axis_a` holds e_a in xyz and 1/h_a in w (computed once on
// the host as 1.0f / h_a). Every backend and kernel locates points through this one
// function with the same operations and rounding, so a vertex exactly on a lattice plane
// picks the same cell and tetrahedron on the CPU, in its SIMD kernels and on the GPU.
SIMFFD_FN vec3 simffd_to_grid(vec3 p, vec3 origin, vec4 axis_x, vec4 axis_y, vec4 axis_z) {
    SIMFFD_PRECISE vec3 d = p - origin;
    SIMFFD_PRECISE float gx = (d.x * axis_x.x + d.y * axis_x.y + d.z * axis_x.z) * axis_x.w;
    SIMFFD_PRECISE float gy = (d.x * axis_y.x + d.y * axis_y.y + d.z * axis_y.z) * axis_y.w;
    SIMFFD_PRECISE float gz = (d.x * axis_z.x + d.y * axis_z.y + d.z * axis_z.z) * axis_z.w;
    return vec3(gx, gy, gz);
}

// Tetrahedron and barycentrics of the cell-local point `local` (each in [0,1] inside the
// cell) for a cell of the given parity (i+j+k)&1. The tet is chosen from the clamped
// coordinates and the weights are evaluated at the unclamped ones: affine extrapolation
// for points outside the lattice (docs/design.md §2). Odd cells are even cells mirrored in x.
SIMFFD_FN TetPick simffd_pick_tet(vec3 local, int parity) {
    float u = local.x;
    if (parity != 0) u = 1.0f - u;
    float v = local.y;
    float w = local.z;
    float uc = clamp(u, 0.0f, 1.0f);
    float vc = clamp(v, 0.0f, 1.0f);
    float wc = clamp(w, 0.0f, 1.0f);
    // The choice: the four corner-tet tests, each sum in this order on every backend.
    SIMFFD_PRECISE float s0 = uc + vc + wc;
    SIMFFD_PRECISE float s1 = uc + vc - wc;
    SIMFFD_PRECISE float s2 = uc - vc + wc;
    SIMFFD_PRECISE float s3 = vc + wc - uc;
    TetPick r;
    if (s0 <= 1.0f) {
        r.tet = 0;
        r.corners = ivec4(0, 1, 2, 4);
        r.weights = vec4(1.0f - u - v - w, u, v, w);
    } else if (s1 >= 1.0f) {
        r.tet = 1;
        r.corners = ivec4(3, 1, 2, 7);
        r.weights = vec4(u + v - w - 1.0f, 1.0f - v, 1.0f - u, w);
    } else if (s2 >= 1.0f) {
        r.tet = 2;
        r.corners = ivec4(5, 1, 4, 7);
        r.weights = vec4(u - v + w - 1.0f, 1.0f - w, 1.0f - u, v);
    } else if (s3 >= 1.0f) {
        r.tet = 3;
        r.corners = ivec4(6, 2, 4, 7);
        r.weights = vec4(v + w - u - 1.0f, 1.0f - w, 1.0f - v, u);
    } else {
        r.tet = 4;
        float l7 = (u + v + w - 1.0f) * 0.5f;
        r.corners = ivec4(1, 2, 4, 7);
        r.weights = vec4(u - l7, v - l7, w - l7, l7);
    }
    if (parity != 0) r.corners = r.corners ^ ivec4(1);
    return r;
}

// The lattice cell of a point in grid coordinates, clamped to the lattice: clamping in float
// first makes truncation equal to floor and keeps far-away points from overflowing an int.
SIMFFD_FN ivec3 simffd_cell_of(vec3 grid, ivec3 cells) {
    return ivec3(clamp(grid, vec3(0.0f), vec3(cells - ivec3(1))));
}

// Corner numbers of tetrahedron `tet` (0..4) of a cell of the given parity.
SIMFFD_FN ivec4 simffd_tet_corners(int tet, int parity) {
    ivec4 c = ivec4(1, 2, 4, 7);
    if (tet == 0) c = ivec4(0, 1, 2, 4);
    if (tet == 1) c = ivec4(3, 1, 2, 7);
    if (tet == 2) c = ivec4(5, 1, 4, 7);
    if (tet == 3) c = ivec4(6, 2, 4, 7);
    if (parity != 0) c = c ^ ivec4(1);
    return c;
}

// Offset (a,b,c) of cube corner number `corner` from the cell's (i,j,k) vertex.
SIMFFD_FN ivec3 simffd_corner_offset(int corner) {
    return ivec3(corner & 1, (corner >> 1) & 1, (corner >> 2) & 1);
}

// Edge matrix [x1-x0, x2-x0, x3-x0] of a tetrahedron.
SIMFFD_FN mat3 simffd_edge_matrix(vec3 x0, vec3 x1, vec3 x2, vec3 x3) {
    return mat3(x1 - x0, x2 - x0, x3 - x0);
}

// cof(M)·n for M = [a b c]: cof(M) = [b×c, c×a, a×b] (column-wise).
SIMFFD_FN vec3 simffd_cofactor_times(mat3 m, vec3 n) {
    return cross(m[1], m[2]) * n.x + cross(m[2], m[0]) * n.y + cross(m[0], m[1]) * n.z;
}

// Deformed normal of a tet with rest edges D and deformed edges Dd (docs/design.md §2):
// cof(F)·n with F = Dd·D⁻¹, using cof(F) = cof(Dd)·cof(D⁻¹) = cof(Dd)·Dᵀ / det(D).
// The result is normalized; a zero vector is returned for a degenerate deformed tet.
SIMFFD_FN vec3 simffd_deform_normal(mat3 rest_edges, mat3 deformed_edges, vec3 n) {
    vec3 dtn = transpose(rest_edges) * n;
    vec3 m = simffd_cofactor_times(deformed_edges, dtn);
    if (determinant(rest_edges) < 0.0f) m = -m;
    float len2 = dot(m, m);
    return len2 > 0.0f ? m * inversesqrt(len2) : vec3(0.0f);
}

// Smooth normals (docs/design.md §2): one corner's term of a vertex's normal, the cross product of
// the corner's two edges (p_next − p, p_prev − p): twice its triangle's area times the
// triangle's unit normal, so summing the terms weights triangles by area. Written out, with
// no contraction, so every backend computes the same bits from the same positions.
SIMFFD_FN vec3 simffd_corner_normal(vec3 p, vec3 next, vec3 prev) {
    SIMFFD_PRECISE vec3 a = next - p;
    SIMFFD_PRECISE vec3 b = prev - p;
    SIMFFD_PRECISE float x = a.y * b.z - a.z * b.y;
    SIMFFD_PRECISE float y = a.z * b.x - a.x * b.z;
    SIMFFD_PRECISE float z = a.x * b.y - a.y * b.x;
    return vec3(x, y, z);
}

// The unit normal from a vertex's summed corner terms times `orientation` (±1: −1 when the
// object-to-world map mirrors), or `fallback` where the sum vanishes (no triangle with area).
SIMFFD_FN vec3 simffd_finish_normal(vec3 sum, float orientation, vec3 fallback) {
    float len2 = dot(sum, sum);
    return len2 > 0.0f ? sum * (orientation * inversesqrt(len2)) : fallback;
}

// Rotation matrix for a rotation vector (axis·angle), Rodrigues' formula.
SIMFFD_FN mat3 simffd_rotation(vec3 omega) {
    float angle = length(omega);
    if (angle < 1e-12f) return mat3(1.0f);
    vec3 k = omega / angle;
    float c = cos(angle);
    float s = sin(angle);
    float t = 1.0f - c;
    return mat3(
        vec3(t * k.x * k.x + c, t * k.x * k.y + s * k.z, t * k.x * k.z - s * k.y),
        vec3(t * k.x * k.y - s * k.z, t * k.y * k.y + c, t * k.y * k.z + s * k.x),
        vec3(t * k.x * k.z + s * k.y, t * k.y * k.z - s * k.x, t * k.z * k.z + c));
}

// Per-face averaging (docs/design.md §3): `sum` = (Σ area·T, Σ area·dP/dt, Σ area) over the face's
// triangles in CSR order. A triangle with a non-finite value is "no data" and left out.
SIMFFD_FN vec3 simffd_face_accumulate(vec3 sum, float area, float t, float p) {
    if (!simffd_is_finite(t) || !simffd_is_finite(p)) return sum;
    return sum + vec3(area * t, area * p, area);
}

// (mean T, mean dP/dt, area, 0); all zero for an empty face.
SIMFFD_FN vec4 simffd_face_mean(vec3 sum) {
    return sum.z > 0.0f ? vec4(sum.x / sum.z, sum.y / sum.z, sum.z, 0.0f) : vec4(0.0f);
}

// A triangle's value from its three vertices' values.
SIMFFD_FN float simffd_triangle_value(float a, float b, float c) {
    return (a + b + c) / 3.0f;
}

// Per-cell drive D (paper eq. 1–3): zero unless both faces hold data and all four values
// reach their thresholds. Face values are (T, dP/dt, area, 0); area 0 means empty.
SIMFFD_FN float simffd_drive(vec4 face_i, vec4 face_j, float alpha, float beta,
                             float t_thresh, float p_thresh) {
    bool engaged = face_i.z > 0.0f && face_j.z > 0.0f && face_i.x >= t_thresh &&
                   face_j.x >= t_thresh && face_i.y >= p_thresh && face_j.y >= p_thresh;
    return engaged ? alpha * (face_i.x - face_j.x) + beta * (face_i.y - face_j.y) : 0.0f;
}

// Accumulate a rate into an angle-like state, optionally clamped to |value| <= limit
// (limit <= 0: no clamp). In instantaneous mode the state is the drive itself.
// Whatever the inputs, the state stays finite and within ±SIMFFD_STATE_CAP (far beyond any
// meaningful bend), so overflowing fields or parameters never turn into NaN positions.
const float SIMFFD_STATE_CAP = 1.0e4f;
SIMFFD_FN float simffd_accumulate(float state, float drive, float dt, float limit,
                                  bool instantaneous) {
    float next = instantaneous ? drive : state + drive * dt;
    // NaN (e.g. Inf − Inf upstream) keeps the state; ±Inf saturates at the cap below.
    if ((floatBitsToUint(next) & 0x7fffffffu) > 0x7f800000u) next = state;
    float cap = limit > 0.0f ? min(limit, SIMFFD_STATE_CAP) : SIMFFD_STATE_CAP;
    return clamp(next, -cap, cap);
}

// Match only: a cell's bend strains the lattice's fibres across its cross-section, by about
// |θx|·s_x/(2·h_z) + |θy|·s_y/(2·h_z) at the outer edges (rotation about the cell centre).
// The state is scaled down, both components together, so that this stays within the limit:
// `inverse_limits` = (s_x, s_y) / (2·h_z·max_bend_strain), zero for no limit. A thick object
// (wide cross-section, short cells) thus bends less per cell and never tears the lattice.
SIMFFD_FN vec2 simffd_limit_bend(vec2 bend, vec2 inverse_limits) {
    float e = abs(bend.x) * inverse_limits.x + abs(bend.y) * inverse_limits.y;
    return e > 1.0f ? bend * (1.0f / e) : bend;
}

// Match only: where cell k turns, as a lateral offset (along e_x, e_y) of its pivot from the
// cross-section centre. Turning θ about the centre stretches the cooler outer fibres by
// e = (|θx|·s_x/2 + |θy|·s_y/2)/h_z and compresses the hotter ones by as much. The burning
// side contracts (paper §4); the cooler side should not lengthen beyond what the relaxation
// accepts. So when e > `max_stretch` (the relaxation's τ), the pivot moves from the centre
// toward the cooler corner (−sign θx·s_x/2, −sign θy·s_y/2) by the fraction λ = 1 − τ/e:
// the cooler fibres then stretch by exactly τ (to first order; the exact stretch,
// h·cos(θ/2) + 2u·sin(θ/2) over h, is smaller), the hotter ones shorten by 2e − τ, and no
// spring of the cell is left for the relaxation. `half_extent` = (s_x, s_y)/2, `h` = h_z.
SIMFFD_FN vec2 simffd_bend_pivot_offset(vec2 bend, vec2 half_extent, float h, float max_stretch) {
    float e = (abs(bend.x) * half_extent.x + abs(bend.y) * half_extent.y) / h;
    if (!(e > max_stretch)) return vec2(0.0f);
    float lambda = 1.0f - max_stretch / e;
    return vec2(-lambda * sign(bend.x) * half_extent.x, -lambda * sign(bend.y) * half_extent.y);
}

// Falloff window across the fold axis, `b` in cells, `f` the half-width in cells.
SIMFFD_FN float simffd_window(float b, float f, int shape) {
    if (shape == SIMFFD_WINDOW_GAUSSIAN) {
        float x = b / f;
        return abs(x) < 2.0f ? exp(-2.0f * x * x) : 0.0f;
    }
    return abs(b) < f ? cos(b * (SIMFFD_PI / (2.0f * f))) : 0.0f;
}

// PCG hash (Jarzynski & Olano 2020) and a 3-input form chained through it, for the seeded
// random fold-axis policy: every input bit affects every output bit.
SIMFFD_FN uint simffd_pcg(uint v) {
    uint state = v * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

SIMFFD_FN uint simffd_hash3(uint a, uint b, uint c) {
    return simffd_pcg(a ^ simffd_pcg(b ^ simffd_pcg(c)));
}

// Fold axis of sheet cell (i, j): 0 = e_x, 1 = e_y.
SIMFFD_FN int simffd_fold_axis(int i, int j, int policy, uint seed) {
    if (policy == SIMFFD_AXIS_X) return 0;
    if (policy == SIMFFD_AXIS_Y) return 1;
    if (policy == SIMFFD_AXIS_RANDOM) return int(simffd_hash3(uint(i), uint(j), seed) & 1u);
    return (i + j) & 1;
}

// One sheet cell's contribution to a lattice vertex (docs/design.md §5, eq. 4–6): `d` = r_j − c_i,
// `u` the fold axis, `v` the in-plane axis across it, `n` = e_z, `h_v` the cell size along
// v, `fold` the accumulated A_i. Zero outside the window.
// It is split in two so that a caller may evaluate the window once per distinct b̃ (the CPU
// reference memoizes it); simffd_fold_displacement is exactly the two in sequence.
SIMFFD_FN float simffd_fold_across(vec3 d, vec3 v, float h_v) {
    return dot(d, v) / h_v;
}

// The contribution for a given b̃ = simffd_fold_across(d, v, h_v) and its window value w.
SIMFFD_FN vec3 simffd_fold_term(vec3 d, vec3 u, vec3 v, vec3 n, float b, float w, float fold,
                                float lift, float pull) {
    if (w == 0.0f) return vec3(0.0f);
    float a = dot(d, u);
    return (fold * abs(a) * w) * (lift * n - (pull * b) * v);
}

SIMFFD_FN vec3 simffd_fold_displacement(vec3 d, vec3 u, vec3 v, vec3 n, float h_v, float fold,
                                        float lift, float pull, float falloff, int shape) {
    float b = simffd_fold_across(d, v, h_v);
    return simffd_fold_term(d, u, v, n, b, simffd_window(b, falloff, shape), fold, lift, pull);
}

// Fold-axis direction of sheet cell (i, j) as (cos φ, sin φ) in the lattice's (e_x, e_y):
// the two lattice axes for the axis-aligned policies, any angle for SIMFFD_AXIS_ANGLE
// (φ = 24 hashed bits · π/2^24, exact in float).
SIMFFD_FN vec2 simffd_fold_direction(int i, int j, int policy, uint seed) {
    if (policy == SIMFFD_AXIS_ANGLE) {
        float phi = float(simffd_hash3(uint(i), uint(j), seed ^ 0x9e3779b9u) >> 8u) *
                    (SIMFFD_PI / 16777216.0f);
        return vec2(cos(phi), sin(phi));
    }
    return simffd_fold_axis(i, j, policy, seed) == 1 ? vec2(0.0f, 1.0f) : vec2(1.0f, 0.0f);
}

// Cells [lo, hi] of one lattice axis whose centres (index + 0.5) can lie within `reach`
// cells of grid coordinate `g`, one extra cell each side for rounding, clamped to 0..n−1.
SIMFFD_FN ivec2 simffd_cell_range(float g, float reach, int n) {
    float lo = clamp(floor(g - 0.5f - reach) - 1.0f, 0.0f, float(n - 1));
    float hi = clamp(ceil(g - 0.5f + reach) + 1.0f, 0.0f, float(n - 1));
    return ivec2(int(lo), int(hi));
}

// In-plane distance (a length) beyond which a sheet cell's fold term is exactly zero, for
// the cell ranges each vertex visits: |ã| < k·f_u and |b̃| < k·f (k = 2 for the Gaussian
// window), and a cell of the metric is at most max(h_x, h_y) long in any direction. Literal
// folds do not fade along the axis: 1e30 (every cell).
SIMFFD_FN float simffd_sheet_reach(float falloff, float reach, int shape, int mode, float h_x,
                                   float h_y) {
    if (mode != SIMFFD_FOLD_HINGE) return 1.0e30f;
    float k = shape == SIMFFD_WINDOW_GAUSSIAN ? 2.0f : 1.0f;
    return k * sqrt(falloff * falloff + reach * reach) * max(h_x, h_y) * 1.0001f;
}

// One sheet cell's fold at a lattice vertex, any axis direction, in lattice coordinates
// (issue 13.1). `q` = ((r−c)·e_x, (r−c)·e_y, (r−c)·e_z), `dir` the axis direction,
// `inv_h` = (1/h_x, 1/h_y); a and b (along, across the axis) are measured in cells of the
// lattice's metric along that direction (a/h_x, b/h_y for the axis-aligned e_x axis).
// Hinge: the paper's "rotation about the axis", local both ways: the sheet's mid-surface
// point at offset b across the axis turns about the axis by ψ = λ·A·w(ã; f_u)·w(b̃; f)·
// clamp(2b̃, −1, 1), so both sides of the axis rise toward the hotter face (A > 0: top) and
// the rotation fades along the axis (f_u, `reach`) and across it (f). Both layers of the
// lattice take their mid-surface point's move (the thickness direction stays along n: on a
// lattice a few percent of a cell thick, turning it too makes neighbouring folds invert
// tets; cof(F) still gives the turned surface's normal). A rotation moves a point by O(ψ)
// only out of the plane, so in-plane lengths change by O(ψ²): the hinge preserves length to
// first order. μ (pull) is not used. The hinge alone
// only lifts (both sides rise toward the hotter face); `sink` (in cells) lowers the fold's
// window by sink·h_v·λ·A·w(ã)·w(b̃) along n, so that the fold is a local dimple rather than a
// lift of the burning region as a whole: 0.53 makes its mean lift over the default cosine
// window (f = π/2) zero. A normal offset changes lengths by second order only.
// Literal: eq. 4–6 for an axis at any angle (`reach` unused: no falloff along the axis).
SIMFFD_FN vec3 simffd_sheet_fold_term(vec3 q, vec2 dir, vec2 inv_h, float fold, float lift,
                                      float pull, float falloff, float reach, float sink,
                                      int shape, int mode) {
    vec2 perp = vec2(-dir.y, dir.x);
    float a = q.x * dir.x + q.y * dir.y;
    float b = q.x * perp.x + q.y * perp.y;
    float k_v = length(perp * inv_h);  // 1 / h_v
    float bt = b * k_v;
    float wb = simffd_window(bt, falloff, shape);
    if (wb == 0.0f) return vec3(0.0f);
    if (mode != SIMFFD_FOLD_HINGE) {
        float s = fold * abs(a) * wb;
        return vec3(perp * (-s * pull * bt), s * lift);
    }
    float wa = simffd_window(a * length(dir * inv_h), reach, shape);
    if (wa == 0.0f) return vec3(0.0f);
    float amount = lift * fold * wa * wb;
    float psi = amount * clamp(2.0f * bt, -1.0f, 1.0f);
    float sn = sin(psi);
    float half_sn = sin(0.5f * psi);
    float cm1 = -2.0f * half_sn * half_sn;  // cos ψ − 1 without cancellation
    return vec3(perp * (b * cm1), b * sn - sink * amount / k_v);
}

// The spring model (issue 13.2): the rest length of a spring whose rest offset has in-plane
// part `in_plane2` (squared) and normal part `normal` when its in-plane fibres have
// contracted by the fraction `s` (0 ≤ s < 1).
SIMFFD_FN float simffd_contracted_length(float in_plane2, float normal, float s) {
    float k = 1.0f - s;
    return sqrt(k * k * in_plane2 + normal * normal);
}

// The same for the spring from rest position r_v to r_u, `n` the sheet normal e_z, `s` the
// spring's contraction (the mean of its two ends').
SIMFFD_FN float simffd_spring_target(vec3 r_v, vec3 r_u, vec3 n, float s) {
    vec3 q = r_u - r_v;
    float nz = dot(q, n);
    return simffd_contracted_length(max(dot(q, q) - nz * nz, 0.0f), nz, s);
}

// A vertex's in-plane fibre contraction from the summed positive fold (the hotter face's
// share: +A on the top layer, −A on the bottom) over its `count` incident cells, κ per unit
// fold, clamped to [0, max_s].
SIMFFD_FN float simffd_vertex_contraction(float positive_fold_sum, float count, float kappa,
                                          float max_s) {
    return count > 0.0f ? clamp(kappa * (positive_fold_sum / count), 0.0f, max_s) : 0.0f;
}

// One Jacobi step of the spring system toward its (contracted) rest lengths: the move of x_v
// that brings its spring to x_u to `target`, half each end, as (move, 1); (0, 0) for a
// degenerate spring. Unlike strain limiting every spring acts, stretched or compressed.
SIMFFD_FN vec4 simffd_spring_target_correction(vec3 x_v, vec3 x_u, float target) {
    vec3 d = x_u - x_v;
    float len = length(d);
    if (!(len > 0.0f)) return vec4(0.0f);
    return vec4(d * ((len - target) / len * 0.5f), 1.0f);
}

// Strain limiting (docs/design.md §6): the move of vertex x_v that brings its spring to x_u back to
// (1+τ)·L0, as (move, 1) when the spring is over-stretched, else (0, 0). The move is half
// the excess, or all of it when the other end is pinned.
SIMFFD_FN vec4 simffd_spring_correction(vec3 x_v, vec3 x_u, float rest_length, float tau,
                                        bool other_pinned) {
    vec3 d = x_u - x_v;
    float limit = (1.0f + tau) * rest_length;
    // Most springs are not over-stretched: decide on squared lengths, so that only the
    // active ones pay for the square root.
    if (!(dot(d, d) > limit * limit)) return vec4(0.0f);
    float len = length(d);
    if (!(len > limit)) return vec4(0.0f);
    float share = other_pinned ? 1.0f : 0.5f;
    return vec4(d * ((len - limit) / len * share), 1.0f);
}

// New position of a free vertex from its summed corrections (xyz) and their count (w).
SIMFFD_FN vec3 simffd_relaxed_position(vec3 x_v, vec4 corrections, float omega) {
    return corrections.w > 0.0f ? x_v + vec3(corrections) * (omega / corrections.w) : x_v;
}

// The inverse map's point location (docs/design.md §8), shared by simffd::InverseMap and the
// Vulkan query kernel. Barycentric coordinates of object-space point `p` in a deformed
// tetrahedron given by its corner 0 and the inverse of its edge matrix (D')⁻¹.
SIMFFD_FN vec4 simffd_barycentric(mat3 inverse_edges, vec3 x0, vec3 p) {
    vec3 l = inverse_edges * (p - x0);
    return vec4(1.0f - l.x - l.y - l.z, l.x, l.y, l.z);
}

// Smallest component: >= 0 inside the tetrahedron, and the larger the deeper inside.
SIMFFD_FN float simffd_min_component(vec4 w) {
    return min(min(w.x, w.y), min(w.z, w.w));
}

// The search's choice rule: candidate (m, t) beats the best so far (best_m, best_t) when its
// smallest barycentric is larger, ties (shared faces) going to the lower tet index. A total
// order on finite m, so the result does not depend on the order candidates are visited in;
// a NaN m never wins.
SIMFFD_FN bool simffd_better_candidate(float m, uint t, float best_m, uint best_t) {
    return m > best_m || (m == best_m && t < best_t);
}

// A point is inside the deformed lattice when its best candidate's smallest barycentric is
// at least this (a relative tolerance; points on a shared face count as inside).
const float SIMFFD_INSIDE_TOLERANCE = -1e-5f;

#endif
