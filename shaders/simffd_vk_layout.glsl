// simffd_vk_layout.glsl — the interface between the Vulkan host code and the compute
// kernels: binding numbers, push constants and the parameter block, written once and
// included verbatim by the shaders (GLSL) and by src/simffd/vulkan/layout.hpp (C++/GLM).
//
// Rules: push-constant structs hold only 4-byte scalars (uint/int/float), the parameter
// block only vec4/ivec4/uvec4/mat4, so std430/std140 and the C++ layout agree member for
// member (the host static_asserts the sizes). Everything lives in descriptor set 0.
#ifndef SIMFFD_VK_LAYOUT_GLSL
#define SIMFFD_VK_LAYOUT_GLSL

// Specialization constant id of every kernel's workgroup size (local_size_x).
const int SIMFFD_SPEC_WORKGROUP_SIZE = 0;

// Binding of the parameter block (a uniform buffer) in every kernel that reads it.
const int SIMFFD_BINDING_PARAMS = 0;

// average.comp — level 1 of the per-face averaging (docs/design.md §3): one workgroup of
// SIMFFD_AVERAGE_LANES invocations per block of the bin table (simffd::FaceBins), one
// chunk of the bin tables per dispatch.
const int SIMFFD_AVERAGE_BLOCK_STARTS = 1;  // uint[blocks + 1]: first entry of each block
const int SIMFFD_AVERAGE_BIN_ENTRIES = 2;   // uvec4 (triangle, v0, v1, v2), one chunk
const int SIMFFD_AVERAGE_BIN_AREAS = 3;     // float, one chunk
const int SIMFFD_AVERAGE_TEMPERATURE = 4;   // float per vertex or triangle
const int SIMFFD_AVERAGE_PYROLYSIS = 5;     // float per vertex or triangle
const int SIMFFD_AVERAGE_BLOCK_SUMS = 6;    // vec4 per block: (Σ A·T, Σ A·dP/dt, Σ A, 0)
const int SIMFFD_AVERAGE_BLOCK_VERTEX_OFFSETS = 7;  // uint[blocks + 1]: per-vertex form
const int SIMFFD_AVERAGE_BLOCK_VERTICES = 8;        // uint: each block's distinct vertices
const int SIMFFD_AVERAGE_BLOCK_VERTEX_WEIGHTS = 9;  // float: w_v = Σ A_t/3 in the block
const int SIMFFD_AVERAGE_BLOCK_AREAS = 10;          // float per block: Σ A
const int SIMFFD_AVERAGE_FACE_REFS = 11;            // uvec2 per face: reference vertex, triangle
const int SIMFFD_AVERAGE_BLOCK_FACES = 12;          // uint per block: its face

// average_faces.comp — level 2: one workgroup per proxy face over its block sums.
const int SIMFFD_AVERAGE_FACES_BLOCK_OFFSETS = 1;  // uint[face_count + 1]: blocks per face
const int SIMFFD_AVERAGE_FACES_BLOCK_SUMS = 2;     // vec4 per block
const int SIMFFD_AVERAGE_FACES_FACE_VALUES = 3;    // vec4 per face: the means
const int SIMFFD_AVERAGE_FACES_TEMPERATURE = 4;    // as average.comp's, for the reference
const int SIMFFD_AVERAGE_FACES_PYROLYSIS = 5;
const int SIMFFD_AVERAGE_FACES_FACE_REFS = 6;      // uvec2 per face

// The reduction's shape, simffd::kAverageLanes / kAverageBlock (binding.hpp): both
// averaging kernels run with this workgroup size; a block holds at most BLOCK entries.
const uint SIMFFD_AVERAGE_LANES = 64u;
const uint SIMFFD_AVERAGE_BLOCK = 256u;

// drive.comp (or a model's own drive kernel, vulkan/gpu_models.cpp) — per cell D and the
// accumulated state (docs/design.md §4, §5).
const int SIMFFD_DRIVE_FACE_VALUES = 1;     // vec4 per face
const int SIMFFD_DRIVE_DRIVE = 2;           // vec2 per cell
const int SIMFFD_DRIVE_STATE = 3;           // vec2 per cell, read and written
const int SIMFFD_DRIVE_CELL_DATA = 4;       // vec4 per cell: the model's constants (Binding::cell_data)

// match_lattice.comp and sheet_lattice.comp — the deformed lattice from the state.
const int SIMFFD_LATTICE_STATE = 1;         // vec2 per cell
const int SIMFFD_LATTICE_REST = 2;          // vec4 per lattice vertex
const int SIMFFD_LATTICE_PIVOTS = 3;        // vec4 per cell: sheet cell centre / match pivot
const int SIMFFD_LATTICE_DEFORMED = 4;      // vec4 per lattice vertex, written

// relax.comp — Jacobi iterations, in → out (docs/design.md §6): one per dispatch, or all K in one
// workgroup for a small lattice.
const int SIMFFD_RELAX_OFFSETS = 1;         // uint[lattice vertices + 1]
const int SIMFFD_RELAX_NEIGHBOURS = 2;      // uint
const int SIMFFD_RELAX_REST_LENGTHS = 3;    // float
const int SIMFFD_RELAX_PINNED = 4;          // uint per lattice vertex
const int SIMFFD_RELAX_IN = 5;              // vec4 per lattice vertex
const int SIMFFD_RELAX_OUT = 6;             // vec4 per lattice vertex
const int SIMFFD_RELAX_SPARE = 7;           // vec4 per lattice vertex (all-K mode only)

// spring_model.comp — one Jacobi sweep of the sheet's spring model, in → out (issue 13.2).
const int SIMFFD_SPRING_OFFSETS = 1;        // uint[lattice vertices + 1], as relax.comp
const int SIMFFD_SPRING_NEIGHBOURS = 2;     // uint
const int SIMFFD_SPRING_REST = 3;           // vec4 per lattice vertex: the rest lattice
const int SIMFFD_SPRING_STATE = 4;          // vec2 per cell: the accumulated folds
const int SIMFFD_SPRING_IN = 5;             // vec4 per lattice vertex
const int SIMFFD_SPRING_OUT = 6;            // vec4 per lattice vertex

// stats.comp — worst stretch before/after relaxation and inverted tets.
const int SIMFFD_STATS_EDGES = 1;           // uvec2 per spring
const int SIMFFD_STATS_EDGE_REST_LENGTHS = 2;
const int SIMFFD_STATS_REST = 3;            // vec4 per lattice vertex
const int SIMFFD_STATS_BEFORE = 4;          // deformed lattice
const int SIMFFD_STATS_AFTER = 5;           // relaxed lattice
const int SIMFFD_STATS_RESULT = 6;          // uint[4], see SIMFFD_STAT_*

const int SIMFFD_STAT_MAX_STRETCH_BEFORE = 0;  // float bits (ratios are >= 0: max by uint)
const int SIMFFD_STAT_MAX_STRETCH_AFTER = 1;
const int SIMFFD_STAT_INVERTED_TETS = 2;
const int SIMFFD_STAT_COUNT = 4;

// apply.comp — per mesh vertex, one chunk of vertices per dispatch (docs/design.md §2).
const int SIMFFD_APPLY_REST_LATTICE = 1;    // vec4 per lattice vertex
const int SIMFFD_APPLY_LATTICE = 2;         // vec4 per lattice vertex: the relaxed lattice
const int SIMFFD_APPLY_REST_VERTICES = 3;   // float[6] per vertex: position, normal; chunk
const int SIMFFD_APPLY_OUTPUT = 4;          // float words of the output buffer, chunk
const int SIMFFD_APPLY_WORLD_POSITIONS = 5;  // float[3] per vertex (all): written for normals.comp

// normals.comp — smooth normals per mesh vertex from the world positions apply.comp wrote,
// gathered over the vertex → corner table (simffd::VertexCorners), one chunk per dispatch.
const int SIMFFD_NORMALS_OFFSETS = 1;       // uint[vertex_count + 1]
const int SIMFFD_NORMALS_CORNERS = 2;       // uvec2 (next, prev) per corner, chunk
const int SIMFFD_NORMALS_POSITIONS = 3;     // float[3] per vertex (all), world space
const int SIMFFD_NORMALS_REST_VERTICES = 4; // float[6] per vertex: position, normal; chunk
const int SIMFFD_NORMALS_OUTPUT = 5;        // float words of the output buffer, chunk

// map_forward.comp — arbitrary rest points → world (docs/design.md §8), one chunk per dispatch.
const int SIMFFD_FORWARD_LATTICE = 1;       // vec4 per lattice vertex: the relaxed lattice
const int SIMFFD_FORWARD_POINTS = 2;        // float[3] per point: rest positions, chunk
const int SIMFFD_FORWARD_OUTPUT = 3;        // float[3] per point: world positions, chunk

// map_inverse.comp — world points → rest through simffd::InverseMap's tables (docs/design.md §8),
// uploaded unchanged (InverseMapTables), one chunk of points per dispatch.
const int SIMFFD_INVERSE_GRID = 1;          // InverseGrid
const int SIMFFD_INVERSE_TET_GEOMETRY = 2;  // vec4[4] per tet: x0, (D')⁻¹ columns 0, 1, 2
const int SIMFFD_INVERSE_TET_VERTICES = 3;  // uvec4 per tet: lattice vertex indices
const int SIMFFD_INVERSE_CELL_OFFSETS = 4;  // uint[grid cells + 1], CSR
const int SIMFFD_INVERSE_CELL_TETS = 5;     // uint
const int SIMFFD_INVERSE_REST_LATTICE = 6;  // vec4 per lattice vertex
const int SIMFFD_INVERSE_POINTS = 7;        // float[3] per point: world positions, chunk
const int SIMFFD_INVERSE_OUTPUT = 8;        // vec4 per point: rest position, inside (1 or 0)

// The inverse map's grid, rebuilt with its tables (a storage buffer, std430; vec4/ivec4/mat4
// only, as the parameter block).
struct InverseGrid {
    mat4 world_to_object;
    vec4 grid_origin;         // xyz
    vec4 grid_cell_size;      // xyz
    ivec4 grid_resolution;    // xyz: cells per axis; w: number of tets
};

// Constant for a whole deformer (set once at construction), std140 uniform block.
struct GpuParams {
    vec4 lattice_origin;      // xyz: frame origin o
    vec4 lattice_x;           // xyz: e_x; w: 1/h_x (Lattice::grid_axis)
    vec4 lattice_y;           // xyz: e_y; w: 1/h_y
    vec4 lattice_z;           // xyz: e_z; w: 1/h_z
    vec4 lattice_cell_size;   // xyz: h = s / n (Lattice::cell_size)
    ivec4 lattice_cells;      // xyz: n; w: unused
    mat4 object_to_world;
    mat4 normal_to_world;     // inverse transpose of object_to_world's upper 3x3
    vec4 drive;               // alpha, beta, temperature threshold, pyrolysis threshold
    vec4 accumulate;          // x: |state| limit (<= 0: none), y: instantaneous (0/1),
                              // zw: simffd_limit_bend's argument (match_bend_limits)
    vec4 sheet_shape;         // lift λ, pull μ, falloff f (cells), hinge reach f_u (cells)
    uvec4 sheet_policy;       // window shape, fold-axis policy, seed,
                              // fold mode (bits 0–3) | sheet method << 4
    ivec4 model_layout;       // packed by the model's GPU half (vulkan/gpu_models.cpp):
                              // x: anchor slice (match_lattice.comp); y: drive pairs per
                              // cell (1: faces (2c, 2c+1); 2: also (4c+2, 4c+3), 4 faces a
                              // cell); z: 1 = limit the bend by accumulate.zw
    vec4 relax;               // tau, omega, z: the sheet hinge's sink (cells)
    vec4 model_params[2];     // the model's own constants, packed by its GPU half
                              // (sheet: [0].xy spring contraction κ, max contraction)
};

struct AveragePush {
    uint block_begin;         // first block of this chunk
    uint block_count;         // blocks in this chunk (one workgroup each)
    uint entry_begin;         // first CSR entry of this chunk's bin bindings
    uint per_triangle;        // fields per triangle (1) or per vertex (0)
    uint temperature_base;    // first element of the temperature array in its binding
    uint pyrolysis_base;
};

struct AverageFacesPush {
    uint face_count;
    uint per_triangle;
    uint temperature_base;
    uint pyrolysis_base;
};

struct DrivePush {
    float dt;
    uint cell_count;
};

struct LatticePush {
    uint vertex_count;        // lattice vertices
    uint cell_count;
};

struct RelaxPush {
    uint vertex_count;
    uint iterations;          // 0: one iteration IN → OUT; K: all K in this workgroup
};

struct StatsPush {
    uint edge_count;
    uint cell_count;
};

struct ApplyPush {
    uint vertex_count;        // vertices in this chunk
    uint output_base;         // word of this chunk's first vertex in the output binding
    uint output_stride;       // words per vertex
    uint position_offset;     // words
    uint normal_offset;       // words
    uint write_normals;       // 0/1: cof(F)·n normals (NormalMode::tet)
    uint first_vertex;        // mesh index of this chunk's first vertex
    uint write_world;         // 0/1: also write SIMFFD_APPLY_WORLD_POSITIONS (smooth normals)
};

struct NormalsPush {
    uint vertex_count;        // vertices in this chunk
    uint first_vertex;        // mesh index of this chunk's first vertex
    uint output_base;         // word of this chunk's first vertex in the output binding
    uint output_stride;       // words per vertex
    uint normal_offset;       // words
    float orientation;        // ±1: −1 when object_to_world mirrors
    uint corner_base;         // corner index of the first corner in this chunk's binding
    uint pad0;
};

struct MapPush {
    uint point_count;         // points in this chunk
};

#endif
