#version 450
#extension GL_GOOGLE_include_directive : require
// The apply stage (docs/design.md §2): one invocation per mesh vertex of one chunk. The cell and
// tet come from the rest position (simffd_pick_tet, as the CPU apply_deformation), the
// deformed position is Σ λ_a·L'[corner_a], the normal normalize(cof(F)·n); both then go
// through object_to_world and are written as 3 floats each at the caller's stride,
// leaving every other word of the output untouched. With smooth normals the world
// positions also go to a packed array, and normals.comp writes the normals after this.
#include "simffd_kernel.glsl"

layout(push_constant) uniform PushBlock { ApplyPush pc; };

layout(std430, binding = SIMFFD_APPLY_REST_LATTICE) readonly buffer RestLattice { vec4 rest_lattice[]; };
layout(std430, binding = SIMFFD_APPLY_LATTICE) readonly buffer Lattice { vec4 lattice[]; };
layout(std430, binding = SIMFFD_APPLY_REST_VERTICES) readonly buffer RestVertices { float rest_vertices[]; };
layout(std430, binding = SIMFFD_APPLY_OUTPUT) writeonly buffer Output { float words[]; };
layout(std430, binding = SIMFFD_APPLY_WORLD_POSITIONS) writeonly buffer World { float world[]; };

vec3 load_rest(uint word) {
    return vec3(rest_vertices[word], rest_vertices[word + 1u], rest_vertices[word + 2u]);
}

void store(uint word, vec3 x) {
    words[word] = x.x;
    words[word + 1u] = x.y;
    words[word + 2u] = x.z;
}

void main() {
    uint i = simffd_invocation_index();
    if (i >= pc.vertex_count) return;
    vec3 p = load_rest(6u * i);

    SimffdRestLocation loc = simffd_locate_rest(p);
    TetPick pick = loc.pick;
    uvec4 v = loc.vertices;

    vec3 x = lattice[v.x].xyz * pick.weights.x + lattice[v.y].xyz * pick.weights.y +
             lattice[v.z].xyz * pick.weights.z + lattice[v.w].xyz * pick.weights.w;
    mat3 linear = mat3(params.object_to_world);
    uint out_word = pc.output_base + i * pc.output_stride;
    vec3 xw = linear * x + params.object_to_world[3].xyz;
    store(out_word + pc.position_offset, xw);
    if (pc.write_world != 0u) {
        uint w = 3u * (pc.first_vertex + i);
        world[w] = xw.x;
        world[w + 1u] = xw.y;
        world[w + 2u] = xw.z;
    }

    if (pc.write_normals != 0u) {
        mat3 rest_edges = simffd_edge_matrix(rest_lattice[v.x].xyz, rest_lattice[v.y].xyz,
                                             rest_lattice[v.z].xyz, rest_lattice[v.w].xyz);
        mat3 deformed_edges = simffd_edge_matrix(lattice[v.x].xyz, lattice[v.y].xyz,
                                                 lattice[v.z].xyz, lattice[v.w].xyz);
        vec3 n = simffd_deform_normal(rest_edges, deformed_edges, load_rest(6u * i + 3u));
        vec3 nw = mat3(params.normal_to_world) * n;
        float len = length(nw);
        store(out_word + pc.normal_offset, len > 0.0 ? nw / len : nw);
    }
}
