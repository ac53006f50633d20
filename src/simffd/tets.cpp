#include <simffd/tets.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

#include <simffd/detail/parallel.hpp>
#include <simffd/detail/shared_math.hpp>
#include <simffd/error.hpp>

namespace simffd {

namespace {

using shared::TetPick;

// Clamped cell of grid coordinates, and the cell-local coordinates (unclamped).
struct CellCoords {
    glm::ivec3 cell;
    glm::vec3 local;
};

CellCoords cell_of(const Lattice& l, glm::vec3 grid) {
    const glm::ivec3 cell = shared::simffd_cell_of(grid, l.cells);
    return {cell, grid - glm::vec3(cell)};
}

int parity_of(glm::ivec3 cell) { return (cell.x + cell.y + cell.z) & 1; }

glm::uvec4 corner_vertices(const Lattice& l, glm::ivec3 cell, glm::ivec4 corners) {
    glm::uvec4 out;
    for (int a = 0; a < 4; ++a) {
        glm::ivec3 c = cell + shared::simffd_corner_offset(corners[a]);
        out[a] = l.vertex_index(c.x, c.y, c.z);
    }
    return out;
}

glm::vec3 rest_of(const Lattice& l, std::uint32_t index) {
    int nx = l.cells.x + 1, ny = l.cells.y + 1;
    int i = int(index % std::uint32_t(nx));
    int j = int((index / std::uint32_t(nx)) % std::uint32_t(ny));
    int k = int(index / std::uint32_t(nx * ny));
    return l.rest_vertex(i, j, k);
}

glm::mat3 edges_of(std::span<const glm::vec3> x, glm::uvec4 v) {
    return shared::simffd_edge_matrix(x[v[0]], x[v[1]], x[v[2]], x[v[3]]);
}

glm::mat3 rest_edges_of(const Lattice& l, glm::uvec4 v) {
    return shared::simffd_edge_matrix(rest_of(l, v[0]), rest_of(l, v[1]), rest_of(l, v[2]),
                                      rest_of(l, v[3]));
}

glm::vec3 interpolate(std::span<const glm::vec3> x, glm::uvec4 v, glm::vec4 w) {
    return x[v[0]] * w[0] + x[v[1]] * w[1] + x[v[2]] * w[2] + x[v[3]] * w[3];
}

void check_deformed(const Lattice& l, std::span<const glm::vec3> deformed) {
    if (deformed.size() != l.vertex_count())
        throw Error("deformed lattice has " + std::to_string(deformed.size()) +
                    " vertices; the lattice has " + std::to_string(l.vertex_count()));
}

void check_output(const VertexOutput& out) {
    if (!out.positions) throw Error("apply: output positions pointer is null");
    if (out.position_stride < 12 || out.position_stride % 4 || (out.normals && (out.normal_stride < 12 || out.normal_stride % 4)))
        throw Error("apply: output stride must be >= 12 bytes and a multiple of 4");
}

float* at(float* base, std::size_t stride, std::size_t v) {
    return reinterpret_cast<float*>(reinterpret_cast<unsigned char*>(base) + v * stride);
}

void store(float* base, std::size_t stride, std::size_t v, glm::vec3 x) {
    float* p = at(base, stride, v);
    p[0] = x.x;
    p[1] = x.y;
    p[2] = x.z;
}

}  // namespace

PointLocation locate_point(const Lattice& l, glm::vec3 rest_point) {
    CellCoords cc = cell_of(l, l.to_grid(rest_point));
    TetPick pick = shared::simffd_pick_tet(cc.local, parity_of(cc.cell));
    PointLocation loc;
    loc.cell = cc.cell;
    loc.tet = pick.tet;
    loc.vertices = corner_vertices(l, cc.cell, pick.corners);
    loc.weights = pick.weights;
    return loc;
}

glm::uvec4 tet_vertices(const Lattice& l, glm::ivec3 cell, int tet) {
    return corner_vertices(l, cell, shared::simffd_tet_corners(tet, parity_of(cell)));
}

glm::vec3 deform_point(const Lattice& l, std::span<const glm::vec3> deformed,
                       glm::vec3 rest_point) {
    check_deformed(l, deformed);
    PointLocation loc = locate_point(l, rest_point);
    return interpolate(deformed, loc.vertices, loc.weights);
}

glm::vec3 deform_normal(const Lattice& l, std::span<const glm::vec3> deformed,
                        glm::vec3 rest_point, glm::vec3 rest_normal) {
    check_deformed(l, deformed);
    PointLocation loc = locate_point(l, rest_point);
    return shared::simffd_deform_normal(rest_edges_of(l, loc.vertices),
                                        edges_of(deformed, loc.vertices), rest_normal);
}

namespace {

// What the apply loop needs, prepared once per call from the (small) lattice: the deformed
// lattice already in world space (barycentric weights sum to 1, so the affine
// object-to-world map commutes with interpolation), and per tetrahedron the world normal
// matrix N·cof(F), so the per-vertex work is a table look-up and two small products.
//
// For the SIMD kernel the same numbers are also laid out as one 96-byte record per
// tetrahedron (cell-major, 5 per cell): its 4 world corners in the tet's corner order, then
// the normal matrix (column-major), so 8 vertices' tets are fetched with 128-bit loads and
// transposed in registers instead of 21 scalar gathers per vertex.
struct alignas(32) TetRecord {
    float corners[12];  // corner a, component c at [3a + c]
    float normal[9];    // glm column-major: m[col][row] at [3col + row]
    float pad[3];
};
static_assert(sizeof(TetRecord) == 96);

// Outputs (positions + normals) at least this large are streamed past the caches by the SIMD
// kernel (about the size of a core's share of the last-level cache on the machines measured).
constexpr std::size_t kStreamBytes = std::size_t(8) << 20;

struct PreparedLattice {
    glm::vec3 origin;
    glm::vec4 axes[3];  // Lattice::grid_axis: e_a, 1/h_a
    glm::ivec3 cells;
    std::uint32_t corner_step[8];
    std::vector<glm::vec3> world;
    std::vector<glm::mat3> normal_matrices;  // per tet, cell-major
    std::vector<TetRecord> records;          // per tet, cell-major (SIMD kernel only)
};

// Records are only worth building when the mesh has more vertices than the lattice has
// tetrahedra (the table costs about as much per tet as the kernel saves per vertex), and
// their size stays within a bound (the largest lattice, 2^20 cells, would need 480 MB).
bool use_records(const Lattice& l, std::size_t vertex_count) {
    const std::size_t tets = l.cell_count() * kTetsPerCell;
    return tets <= vertex_count && tets * sizeof(TetRecord) <= (std::size_t(64) << 20);
}

PreparedLattice prepare(const Lattice& l, std::span<const glm::vec3> deformed,
                        const glm::mat4& object_to_world, bool normals, bool records, int threads) {
    PreparedLattice p;
    p.origin = l.frame.origin;
    for (int a = 0; a < 3; ++a) p.axes[a] = l.grid_axis(a);
    p.cells = l.cells;
    for (int c = 0; c < 8; ++c) {
        glm::ivec3 o = shared::simffd_corner_offset(c);
        p.corner_step[c] = l.vertex_index(o.x, o.y, o.z);
    }
    const glm::mat3 linear(object_to_world);
    const glm::vec3 translation(object_to_world[3]);
    p.world.resize(deformed.size());
    for (std::size_t v = 0; v < deformed.size(); ++v) p.world[v] = linear * deformed[v] + translation;
    if (normals) p.normal_matrices.resize(l.cell_count() * kTetsPerCell);
    if (records) p.records.resize(l.cell_count() * kTetsPerCell);
    if (!normals && !records) return p;
    const std::vector<glm::vec3> rest = l.rest_vertices();  // == rest_of(l, index)
    const glm::mat3 normal_world = glm::transpose(glm::inverse(linear));
    // Each tet's entries depend only on the tet: any split over threads gives the same table.
    // Split by tets, not cells: a 64×64 sheet (20480 tets) then uses both threads.
    detail::parallel_for(l.cell_count() * kTetsPerCell, threads, [&](std::size_t t_begin, std::size_t t_end) {
        for (std::size_t t = t_begin; t < t_end; ++t) {
            const std::size_t c = t / kTetsPerCell;
            const int tet = int(t % kTetsPerCell);
            const int i = int(c % std::size_t(l.cells.x));
            const int j = int((c / std::size_t(l.cells.x)) % std::size_t(l.cells.y));
            const int k = int(c / (std::size_t(l.cells.x) * std::size_t(l.cells.y)));
            {
                const glm::uvec4 v = tet_vertices(l, {i, j, k}, tet);
                glm::mat3 world_normal(0.0f);
                if (normals) {
                    const glm::mat3 rest_edges =
                        shared::simffd_edge_matrix(rest[v[0]], rest[v[1]], rest[v[2]], rest[v[3]]);
                    const glm::mat3 def = edges_of(deformed, v);
                    // cof(F) = cof(D')·Dᵀ/det(D); only its direction matters for normals.
                    glm::mat3 cof_def(glm::cross(def[1], def[2]), glm::cross(def[2], def[0]),
                                      glm::cross(def[0], def[1]));
                    glm::mat3 m = cof_def * glm::transpose(rest_edges);
                    if (glm::determinant(rest_edges) < 0.0f) m = -m;
                    world_normal = normal_world * m;
                    p.normal_matrices[t] = world_normal;
                }
                if (records) {
                    TetRecord& r = p.records[t];
                    for (int a = 0; a < 4; ++a)
                        for (int e = 0; e < 3; ++e) r.corners[3 * a + e] = p.world[v[a]][e];
                    for (int col = 0; col < 3; ++col)
                        for (int row = 0; row < 3; ++row) r.normal[3 * col + row] = world_normal[col][row];
                    r.pad[0] = r.pad[1] = r.pad[2] = 0.0f;
                }
            }
        }
    });
    return p;
}

// The scalar kernel: one vertex at a time, the formulas of simffd_shared.glsl as written.
// The SIMD kernel below must produce the same bits; this one also handles the remainder.
void apply_scalar(const Lattice& l, const PreparedLattice& p, const MeshView& mesh,
                  const VertexOutput& out, bool normals, std::size_t begin, std::size_t end) {
    for (std::size_t v = begin; v < end; ++v) {
        const glm::vec3 grid = shared::simffd_to_grid(mesh.position(v), p.origin, p.axes[0], p.axes[1], p.axes[2]);
        CellCoords cc = cell_of(l, grid);
        // Float clamping already keeps finite points in range; this keeps NaN ones there.
        cc.cell = glm::clamp(cc.cell, glm::ivec3(0), l.cells - 1);
        const int parity = (cc.cell.x + cc.cell.y + cc.cell.z) & 1;
        const TetPick pick = shared::simffd_pick_tet(cc.local, parity);
        const std::uint32_t base = l.vertex_index(cc.cell.x, cc.cell.y, cc.cell.z);
        glm::vec3 x(0.0f);
        for (int a = 0; a < 4; ++a) x += p.world[base + p.corner_step[pick.corners[a]]] * pick.weights[a];
        store(out.positions, out.position_stride, v, x);
        if (normals) {
            const std::size_t tet =
                std::size_t(l.cell_index(cc.cell.x, cc.cell.y, cc.cell.z)) * kTetsPerCell + std::size_t(pick.tet);
            glm::vec3 n = p.normal_matrices[tet] * mesh.normal(v);
            const float len2 = glm::dot(n, n);
            store(out.normals, out.normal_stride, v, len2 > 0.0f ? n * (1.0f / std::sqrt(len2)) : glm::vec3(0.0f));
        }
    }
}

// The SIMD kernels use GCC's per-function target pragmas; other compilers (clang builds the
// fuzzers) take the scalar path, which gives the same bits.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define SIMFFD_APPLY_AVX2 1

#pragma GCC push_options
#pragma GCC target("avx2")
#define SIMFFD_KERNEL_NS avx2
#include "tets_kernel.inl"
#undef SIMFFD_KERNEL_NS
#pragma GCC pop_options

#pragma GCC push_options
#pragma GCC target("avx2,avx512f,avx512vl,avx512dq,avx512bw")
#define SIMFFD_KERNEL_NS avx512vl
#include "tets_kernel.inl"
#undef SIMFFD_KERNEL_NS
#pragma GCC pop_options

enum class Isa { scalar, avx2, avx512vl };

Isa cpu_isa() {
    static const Isa isa = [] {
        __builtin_cpu_init();
        if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
            __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw"))
            return Isa::avx512vl;
        return __builtin_cpu_supports("avx2") ? Isa::avx2 : Isa::scalar;
    }();
    return isa;
}
#endif

// Test and benchmark knob, and the SIMFFD_APPLY_SIMD environment variable: "0" forces the
// scalar kernel, "avx2" caps it at AVX2 (CI runs the tests with each, so every kernel passes
// the same suite).
std::atomic<int> g_simd_override{-1};  // -1: not set (environment / automatic)

bool simd_enabled() {
    const int o = g_simd_override.load(std::memory_order_relaxed);
    if (o >= 0) return o != 0;
    static const bool from_env = [] {
        const char* e = std::getenv("SIMFFD_APPLY_SIMD");
        return !(e && (std::strcmp(e, "0") == 0 || std::strcmp(e, "scalar") == 0));
    }();
    return from_env;
}

#ifdef SIMFFD_APPLY_AVX2
Isa kernel_isa() {
    if (!simd_enabled()) return Isa::scalar;
    static const bool cap_avx2 = [] {
        const char* e = std::getenv("SIMFFD_APPLY_SIMD");
        return e && std::strcmp(e, "avx2") == 0;
    }();
    const Isa isa = cpu_isa();
    return cap_avx2 && isa == Isa::avx512vl ? Isa::avx2 : isa;
}
#endif

}  // namespace

const char* apply_kernel_name() {
#ifdef SIMFFD_APPLY_AVX2
    if (kernel_isa() == Isa::avx512vl) return "avx512vl";
    if (kernel_isa() == Isa::avx2) return "avx2";
#endif
    return "scalar";
}

bool set_apply_simd(bool enabled) {
    const bool previous = simd_enabled();
    g_simd_override.store(enabled ? 1 : 0, std::memory_order_relaxed);
    return previous;
}

void apply_deformation(const Lattice& l, std::span<const glm::vec3> deformed,
                       const MeshView& mesh, const VertexOutput& out,
                       const glm::mat4& object_to_world, int threads) {
    check_deformed(l, deformed);
    check_output(out);
    const bool normals = out.normals != nullptr && mesh.normals != nullptr;
    bool simd = false;
#ifdef SIMFFD_APPLY_AVX2
    const Isa isa = use_records(l, mesh.vertex_count) ? kernel_isa() : Isa::scalar;
    simd = isa != Isa::scalar;
#endif
    const PreparedLattice p = prepare(l, deformed, object_to_world, normals, simd, threads);
    detail::parallel_for(mesh.vertex_count, threads, [&](std::size_t begin, std::size_t end) {
#ifdef SIMFFD_APPLY_AVX2
        if (isa == Isa::avx512vl) return avx512vl::apply(l, p, mesh, out, normals, begin, end);
        if (isa == Isa::avx2) return avx2::apply(l, p, mesh, out, normals, begin, end);
#endif
        apply_scalar(l, p, mesh, out, normals, begin, end);
    });
}

VertexBinding bind_vertices(const Lattice& l, const MeshView& mesh) {
    VertexBinding b;
    b.vertices.resize(mesh.vertex_count);
    b.weights.resize(mesh.vertex_count);
    b.tets.resize(mesh.vertex_count);
    b.cells.resize(mesh.vertex_count);
    for (std::size_t v = 0; v < mesh.vertex_count; ++v) {
        PointLocation loc = locate_point(l, mesh.position(v));
        b.vertices[v] = loc.vertices;
        b.weights[v] = loc.weights;
        b.tets[v] = std::uint8_t(loc.tet);
        b.cells[v] = l.cell_index(loc.cell.x, loc.cell.y, loc.cell.z);
    }
    return b;
}

void apply_deformation_bound(const Lattice& l, const VertexBinding& b,
                             std::span<const glm::vec3> deformed, const MeshView& mesh,
                             const VertexOutput& out, int threads) {
    check_deformed(l, deformed);
    check_output(out);
    if (b.vertices.size() != mesh.vertex_count) throw Error("binding does not match the mesh");
    const bool normals = out.normals != nullptr && mesh.normals != nullptr;
    detail::parallel_for(mesh.vertex_count, threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t v = begin; v < end; ++v) {
            store(out.positions, out.position_stride, v,
                  interpolate(deformed, b.vertices[v], b.weights[v]));
            if (normals)
                store(out.normals, out.normal_stride, v,
                      shared::simffd_deform_normal(rest_edges_of(l, b.vertices[v]),
                                                   edges_of(deformed, b.vertices[v]),
                                                   mesh.normal(v)));
        }
    });
}

std::vector<float> tet_volumes(const Lattice& l, std::span<const glm::vec3> positions) {
    check_deformed(l, positions);
    std::vector<float> out;
    out.reserve(l.cell_count() * kTetsPerCell);
    for (int k = 0; k < l.cells.z; ++k)
        for (int j = 0; j < l.cells.y; ++j)
            for (int i = 0; i < l.cells.x; ++i)
                for (int t = 0; t < kTetsPerCell; ++t) {
                    glm::uvec4 v = tet_vertices(l, {i, j, k}, t);
                    float rest_sign = glm::determinant(rest_edges_of(l, v)) < 0.0f ? -1.0f : 1.0f;
                    out.push_back(rest_sign * glm::determinant(edges_of(positions, v)) / 6.0f);
                }
    return out;
}

std::size_t count_inverted_tets(const Lattice& l, std::span<const glm::vec3> deformed) {
    std::vector<float> volumes = tet_volumes(l, deformed);
    return std::size_t(std::count_if(volumes.begin(), volumes.end(), [](float v) { return !(v > 0.0f); }));
}

}  // namespace simffd
