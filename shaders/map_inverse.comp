#version 450
#extension GL_GOOGLE_include_directive : require
// The inverse map (docs/design.md §8): world points → rest, one invocation per point of one chunk,
// through simffd::InverseMap's tables uploaded unchanged. The same search as
// InverseMap::locate (src/simffd/inverse.cpp): the point's grid cell, then rings of cells
// around it until one lists a tet; best candidate by simffd_better_candidate (largest
// smallest barycentric, ties to the lowest tet index — independent of visit order); inside
// when that is >= SIMFFD_INSIDE_TOLERANCE. Output: (rest position, inside 1/0); a
// non-finite point gives (NaN, 0); a far point is pulled back first (finite, outside).
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { MapPush pc; };

layout(std430, binding = SIMFFD_INVERSE_GRID) readonly buffer GridBlock { InverseGrid grid; };
layout(std430, binding = SIMFFD_INVERSE_TET_GEOMETRY) readonly buffer TetGeometry { vec4 geometry[]; };
layout(std430, binding = SIMFFD_INVERSE_TET_VERTICES) readonly buffer TetVertices { uvec4 tet_vertices[]; };
layout(std430, binding = SIMFFD_INVERSE_CELL_OFFSETS) readonly buffer CellOffsets { uint cell_offsets[]; };
layout(std430, binding = SIMFFD_INVERSE_CELL_TETS) readonly buffer CellTets { uint cell_tets[]; };
layout(std430, binding = SIMFFD_INVERSE_REST_LATTICE) readonly buffer RestLattice { vec4 rest_lattice[]; };
layout(std430, binding = SIMFFD_INVERSE_POINTS) readonly buffer Points { float points[]; };
layout(std430, binding = SIMFFD_INVERSE_OUTPUT) writeonly buffer Output { vec4 result[]; };

// The search state, as InverseMap::locate keeps it.
vec3 p;
uint best_tet;
vec4 best_weights;
float best_min;
bool found_any;

void visit(ivec3 c) {
    ivec3 res = grid.grid_resolution.xyz;
    uint cell = uint(c.x + res.x * (c.y + res.y * c.z));
    uint end = cell_offsets[cell + 1u];
    for (uint e = cell_offsets[cell]; e < end; ++e) {
        uint t = cell_tets[e];
        mat3 inverse_edges = mat3(geometry[4u * t + 1u].xyz, geometry[4u * t + 2u].xyz,
                                  geometry[4u * t + 3u].xyz);
        vec4 w = simffd_barycentric(inverse_edges, geometry[4u * t].xyz, p);
        float m = simffd_min_component(w);
        found_any = true;
        if (simffd_better_candidate(m, t, best_min, best_tet)) {
            best_min = m;
            best_tet = t;
            best_weights = w;
        }
    }
}

void main() {
    uint i = simffd_invocation_index();
    if (i >= pc.point_count) return;
    vec3 world = vec3(points[3u * i], points[3u * i + 1u], points[3u * i + 2u]);
    if (!(simffd_is_finite(world.x) && simffd_is_finite(world.y) && simffd_is_finite(world.z))) {
        result[i] = vec4(uintBitsToFloat(0x7fc00000u), uintBitsToFloat(0x7fc00000u),
                         uintBitsToFloat(0x7fc00000u), 0.0);
        return;
    }
    p = (grid.world_to_object * vec4(world, 1.0)).xyz;
    ivec3 res = grid.grid_resolution.xyz;
    // Far points, as InverseMap::map: pulled back towards the grid box's centre to
    // Chebyshev distance kFarReach (1e4) half-extents, and outside.
    vec3 half_size = 0.5 * (grid.grid_cell_size.xyz * vec3(res));
    vec3 c = grid.grid_origin.xyz + half_size;
    float reach = 1e4 * max(max(half_size.x, half_size.y), half_size.z);
    vec3 d = p - c;
    bool overflowed = !(simffd_is_finite(p.x) && simffd_is_finite(p.y) && simffd_is_finite(p.z));
    if (overflowed) {
        const float s = 7.888609052210118e-31;  // 2^-100
        d = (grid.world_to_object * vec4(world * s, s)).xyz - c * s;
    }
    float m = max(max(abs(d.x), abs(d.y)), abs(d.z));
    bool far = overflowed || m > reach;
    if (far) p = m > 0.0 ? c + d * (reach / m) : c;
    ivec3 g = simffd_cell_of((p - grid.grid_origin.xyz) / grid.grid_cell_size.xyz, res);
    g = clamp(g, ivec3(0), res - 1);  // a huge point's float → int conversion stays in range

    best_tet = 0u;
    best_weights = vec4(0.0);
    best_min = -3.402823466e38;  // -FLT_MAX
    found_any = false;
    int max_ring = max(res.x, max(res.y, res.z));
    for (int ring = 0; ring <= max_ring && !found_any; ++ring) {
        // The cells at Chebyshev distance `ring` from g, clipped to the grid.
        ivec3 lo = max(g - ring, ivec3(0));
        ivec3 hi = min(g + ring, res - 1);
        for (int z = lo.z; z <= hi.z; ++z)
            for (int y = lo.y; y <= hi.y; ++y) {
                if (abs(z - g.z) == ring || abs(y - g.y) == ring) {
                    for (int x = lo.x; x <= hi.x; ++x) visit(ivec3(x, y, z));
                } else {  // only the two ends of the row are on the shell
                    if (g.x - ring >= 0) visit(ivec3(g.x - ring, y, z));
                    if (g.x + ring < res.x) visit(ivec3(g.x + ring, y, z));
                }
            }
    }

    uvec4 v = tet_vertices[best_tet];
    vec3 rest = rest_lattice[v.x].xyz * best_weights.x + rest_lattice[v.y].xyz * best_weights.y +
                rest_lattice[v.z].xyz * best_weights.z + rest_lattice[v.w].xyz * best_weights.w;
    result[i] = vec4(rest, !far && best_min >= SIMFFD_INSIDE_TOLERANCE ? 1.0 : 0.0);
}
