#include <simffd/tets.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>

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

struct PreparedLattice {
    glm::vec3 origin;
    glm::mat3 world_to_grid;  // rows e_a / h_a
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
    const glm::vec3 h = l.cell_size();
    p.world_to_grid = glm::transpose(glm::mat3(l.frame.x / h.x, l.frame.y / h.y, l.frame.z / h.z));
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
    detail::parallel_for(l.cell_count(), threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t c = begin; c < end; ++c) {
            const int i = int(c % std::size_t(l.cells.x));
            const int j = int((c / std::size_t(l.cells.x)) % std::size_t(l.cells.y));
            const int k = int(c / (std::size_t(l.cells.x) * std::size_t(l.cells.y)));
            for (int tet = 0; tet < kTetsPerCell; ++tet) {
                const std::size_t t = c * kTetsPerCell + std::size_t(tet);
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
        const glm::vec3 grid = p.world_to_grid * (mesh.position(v) - p.origin);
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

#if defined(__x86_64__) && defined(__GNUC__)
#define SIMFFD_APPLY_AVX2 1

// 8 vertices at a time with AVX2, the scalar kernel's operations in the same order and on
// the same values (no FMA: simffd_core builds with -ffp-contract=off and no FMA target), so
// every output bit equals apply_scalar's. Chosen at run time; the binary stays portable.
#define SIMFFD_AVX2 __attribute__((target("avx2")))

// 8 packed xyz triples (24 floats) → x, y, z vectors.
SIMFFD_AVX2 inline void load_xyz8(const float* s, __m256& x, __m256& y, __m256& z) {
    const __m256 m03 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(s + 0)), _mm_loadu_ps(s + 12), 1);
    const __m256 m14 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(s + 4)), _mm_loadu_ps(s + 16), 1);
    const __m256 m25 = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(s + 8)), _mm_loadu_ps(s + 20), 1);
    const __m256 xy = _mm256_shuffle_ps(m14, m25, _MM_SHUFFLE(2, 1, 3, 2));
    const __m256 yz = _mm256_shuffle_ps(m03, m14, _MM_SHUFFLE(1, 0, 2, 1));
    x = _mm256_shuffle_ps(m03, xy, _MM_SHUFFLE(2, 0, 3, 0));
    y = _mm256_shuffle_ps(yz, xy, _MM_SHUFFLE(3, 1, 2, 0));
    z = _mm256_shuffle_ps(yz, m25, _MM_SHUFFLE(3, 0, 3, 1));
}

// x, y, z vectors → 8 packed xyz triples.
SIMFFD_AVX2 inline void store_xyz8(float* d, __m256 x, __m256 y, __m256 z) {
    const __m256 rxy = _mm256_shuffle_ps(x, y, _MM_SHUFFLE(2, 0, 2, 0));
    const __m256 ryz = _mm256_shuffle_ps(y, z, _MM_SHUFFLE(3, 1, 3, 1));
    const __m256 rzx = _mm256_shuffle_ps(z, x, _MM_SHUFFLE(3, 1, 2, 0));
    const __m256 r03 = _mm256_shuffle_ps(rxy, rzx, _MM_SHUFFLE(2, 0, 2, 0));
    const __m256 r14 = _mm256_shuffle_ps(ryz, rxy, _MM_SHUFFLE(3, 1, 2, 0));
    const __m256 r25 = _mm256_shuffle_ps(rzx, ryz, _MM_SHUFFLE(3, 1, 3, 1));
    _mm256_storeu_ps(d + 0, _mm256_permute2f128_ps(r03, r14, 0x20));
    _mm256_storeu_ps(d + 8, _mm256_permute2f128_ps(r25, r03, 0x30));
    _mm256_storeu_ps(d + 16, _mm256_permute2f128_ps(r14, r25, 0x31));
}

// Strided forms (any stride >= 12 bytes): per-lane scalar loads and stores.
SIMFFD_AVX2 inline void load_xyz8_strided(const float* base, std::size_t stride, std::size_t v,
                                          __m256& x, __m256& y, __m256& z) {
    alignas(32) float t[3][8];
    for (int i = 0; i < 8; ++i) {
        const float* q = reinterpret_cast<const float*>(reinterpret_cast<const unsigned char*>(base) +
                                                        (v + std::size_t(i)) * stride);
        t[0][i] = q[0];
        t[1][i] = q[1];
        t[2][i] = q[2];
    }
    x = _mm256_load_ps(t[0]);
    y = _mm256_load_ps(t[1]);
    z = _mm256_load_ps(t[2]);
}

SIMFFD_AVX2 inline void store_xyz8_strided(float* base, std::size_t stride, std::size_t v, __m256 x,
                                           __m256 y, __m256 z) {
    alignas(32) float t[3][8];
    _mm256_store_ps(t[0], x);
    _mm256_store_ps(t[1], y);
    _mm256_store_ps(t[2], z);
    for (int i = 0; i < 8; ++i) store(base, stride, v + std::size_t(i), {t[0][i], t[1][i], t[2][i]});
}

// Columns c..c+3 of 8 records (floats [c, c+4) of each) as 4 vectors (one per column).
SIMFFD_AVX2 inline void gather_columns4(const float* const rec[8], int c, __m256 col[4]) {
    __m256 r[4];
    for (int i = 0; i < 4; ++i)
        r[i] = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(rec[i] + c)), _mm_loadu_ps(rec[i + 4] + c), 1);
    const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
    const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
    col[0] = _mm256_shuffle_ps(t0, t2, 0x44);
    col[1] = _mm256_shuffle_ps(t0, t2, 0xEE);
    col[2] = _mm256_shuffle_ps(t1, t3, 0x44);
    col[3] = _mm256_shuffle_ps(t1, t3, 0xEE);
}

// glm::clamp(x, lo, hi) = min(max(x, lo), hi) with glm's max(a,b) = a < b ? b : a and
// min(a,b) = b < a ? b : a: exactly max_ps(lo, x) then min_ps(hi, ·), NaN and ±0 included.
SIMFFD_AVX2 inline __m256 clamp8(__m256 x, __m256 lo, __m256 hi) {
    return _mm256_min_ps(hi, _mm256_max_ps(lo, x));
}

SIMFFD_AVX2 inline __m256 select8(__m256 mask, __m256 if_true, __m256 if_false) {
    return _mm256_blendv_ps(if_false, if_true, mask);
}

SIMFFD_AVX2 void apply_avx2(const Lattice& l, const PreparedLattice& p, const MeshView& mesh,
                            const VertexOutput& out, bool normals, std::size_t begin, std::size_t end) {
    const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f), half = _mm256_set1_ps(0.5f);
    const __m256 ox = _mm256_set1_ps(p.origin.x), oy = _mm256_set1_ps(p.origin.y), oz = _mm256_set1_ps(p.origin.z);
    __m256 g[3][3];  // g[col][row] = world_to_grid[col][row]
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) g[c][r] = _mm256_set1_ps(p.world_to_grid[c][r]);
    const glm::ivec3 last = l.cells - 1;
    const __m256 fmax_x = _mm256_set1_ps(float(last.x)), fmax_y = _mm256_set1_ps(float(last.y)),
                 fmax_z = _mm256_set1_ps(float(last.z));
    const __m256i imax_x = _mm256_set1_epi32(last.x), imax_y = _mm256_set1_epi32(last.y),
                  imax_z = _mm256_set1_epi32(last.z), izero = _mm256_setzero_si256();
    const __m256i nx = _mm256_set1_epi32(l.cells.x), ny = _mm256_set1_epi32(l.cells.y);
    const __m256i ione = _mm256_set1_epi32(1), five = _mm256_set1_epi32(kTetsPerCell);
    const bool packed_in = mesh.position_stride == 12 && (!normals || mesh.normal_stride == 12);
    const bool packed_out = out.position_stride == 12 && (!normals || out.normal_stride == 12);
    const TetRecord* records = p.records.data();

    std::size_t v = begin;
    for (; v + 8 <= end; v += 8) {
        __m256 px, py, pz, qx, qy, qz;
        if (packed_in) {
            load_xyz8(mesh.positions + 3 * v, px, py, pz);
            if (normals) load_xyz8(mesh.normals + 3 * v, qx, qy, qz);
        } else {
            load_xyz8_strided(mesh.positions, mesh.position_stride, v, px, py, pz);
            if (normals) load_xyz8_strided(mesh.normals, mesh.normal_stride, v, qx, qy, qz);
        }
        // grid = world_to_grid · (p − origin), glm's mat3·vec3 order.
        const __m256 dx = _mm256_sub_ps(px, ox), dy = _mm256_sub_ps(py, oy), dz = _mm256_sub_ps(pz, oz);
        __m256 grid[3];
        for (int r = 0; r < 3; ++r)
            grid[r] = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(g[0][r], dx), _mm256_mul_ps(g[1][r], dy)),
                                    _mm256_mul_ps(g[2][r], dz));
        // simffd_cell_of: clamp in float, truncate; then the integer clamp of apply_scalar.
        __m256i cx = _mm256_cvttps_epi32(clamp8(grid[0], zero, fmax_x));
        __m256i cy = _mm256_cvttps_epi32(clamp8(grid[1], zero, fmax_y));
        __m256i cz = _mm256_cvttps_epi32(clamp8(grid[2], zero, fmax_z));
        cx = _mm256_min_epi32(_mm256_max_epi32(cx, izero), imax_x);
        cy = _mm256_min_epi32(_mm256_max_epi32(cy, izero), imax_y);
        cz = _mm256_min_epi32(_mm256_max_epi32(cz, izero), imax_z);
        const __m256 lx = _mm256_sub_ps(grid[0], _mm256_cvtepi32_ps(cx));
        const __m256 ly = _mm256_sub_ps(grid[1], _mm256_cvtepi32_ps(cy));
        const __m256 lz = _mm256_sub_ps(grid[2], _mm256_cvtepi32_ps(cz));
        const __m256i parity = _mm256_and_si256(_mm256_add_epi32(_mm256_add_epi32(cx, cy), cz), ione);
        const __m256 odd = _mm256_castsi256_ps(_mm256_cmpeq_epi32(parity, ione));

        // simffd_pick_tet, every branch computed, then selected in the branches' priority.
        const __m256 u = select8(odd, _mm256_sub_ps(one, lx), lx), w_v = ly, w_w = lz;
        const __m256 uc = clamp8(u, zero, one), vc = clamp8(w_v, zero, one), wc = clamp8(w_w, zero, one);
        const __m256 ucvc = _mm256_add_ps(uc, vc);
        const __m256 t0 = _mm256_cmp_ps(_mm256_add_ps(ucvc, wc), one, _CMP_LE_OQ);
        const __m256 t1 = _mm256_cmp_ps(_mm256_sub_ps(ucvc, wc), one, _CMP_GE_OQ);
        const __m256 t2 = _mm256_cmp_ps(_mm256_add_ps(_mm256_sub_ps(uc, vc), wc), one, _CMP_GE_OQ);
        const __m256 t3 = _mm256_cmp_ps(_mm256_sub_ps(_mm256_add_ps(vc, wc), uc), one, _CMP_GE_OQ);
        const __m256 one_u = _mm256_sub_ps(one, u), one_v = _mm256_sub_ps(one, w_v), one_w = _mm256_sub_ps(one, w_w);
        const __m256 uv = _mm256_add_ps(u, w_v);
        const __m256 l7 = _mm256_mul_ps(_mm256_sub_ps(_mm256_add_ps(uv, w_w), one), half);
        __m256 wt[4];
        wt[0] = _mm256_sub_ps(u, l7);
        wt[1] = _mm256_sub_ps(w_v, l7);
        wt[2] = _mm256_sub_ps(w_w, l7);
        wt[3] = l7;
        wt[0] = select8(t3, _mm256_sub_ps(_mm256_sub_ps(_mm256_add_ps(w_v, w_w), u), one), wt[0]);
        wt[1] = select8(t3, one_w, wt[1]);
        wt[2] = select8(t3, one_v, wt[2]);
        wt[3] = select8(t3, u, wt[3]);
        wt[0] = select8(t2, _mm256_sub_ps(_mm256_add_ps(_mm256_sub_ps(u, w_v), w_w), one), wt[0]);
        wt[1] = select8(t2, one_w, wt[1]);
        wt[2] = select8(t2, one_u, wt[2]);
        wt[3] = select8(t2, w_v, wt[3]);
        wt[0] = select8(t1, _mm256_sub_ps(_mm256_sub_ps(uv, w_w), one), wt[0]);
        wt[1] = select8(t1, one_v, wt[1]);
        wt[2] = select8(t1, one_u, wt[2]);
        wt[3] = select8(t1, w_w, wt[3]);
        wt[0] = select8(t0, _mm256_sub_ps(_mm256_sub_ps(one_u, w_v), w_w), wt[0]);
        wt[1] = select8(t0, u, wt[1]);
        wt[2] = select8(t0, w_v, wt[2]);
        wt[3] = select8(t0, w_w, wt[3]);
        __m256i tet = _mm256_set1_epi32(4);
        tet = _mm256_castps_si256(select8(t3, _mm256_castsi256_ps(_mm256_set1_epi32(3)), _mm256_castsi256_ps(tet)));
        tet = _mm256_castps_si256(select8(t2, _mm256_castsi256_ps(_mm256_set1_epi32(2)), _mm256_castsi256_ps(tet)));
        tet = _mm256_castps_si256(select8(t1, _mm256_castsi256_ps(_mm256_set1_epi32(1)), _mm256_castsi256_ps(tet)));
        tet = _mm256_castps_si256(select8(t0, _mm256_castsi256_ps(izero), _mm256_castsi256_ps(tet)));
        const __m256i cell = _mm256_add_epi32(cx, _mm256_mullo_epi32(nx, _mm256_add_epi32(cy, _mm256_mullo_epi32(ny, cz))));
        alignas(32) std::int32_t index[8];
        _mm256_store_si256(reinterpret_cast<__m256i*>(index), _mm256_add_epi32(_mm256_mullo_epi32(cell, five), tet));
        const float* rec[8];
        for (int i = 0; i < 8; ++i) rec[i] = records[index[i]].corners;

        // x = Σ_a corner_a · λ_a, starting from 0 as apply_scalar does.
        __m256 c[12];
        gather_columns4(rec, 0, c + 0);
        gather_columns4(rec, 4, c + 4);
        gather_columns4(rec, 8, c + 8);
        __m256 xs[3];
        for (int e = 0; e < 3; ++e) {
            __m256 s = _mm256_add_ps(zero, _mm256_mul_ps(c[e], wt[0]));
            s = _mm256_add_ps(s, _mm256_mul_ps(c[3 + e], wt[1]));
            s = _mm256_add_ps(s, _mm256_mul_ps(c[6 + e], wt[2]));
            xs[e] = _mm256_add_ps(s, _mm256_mul_ps(c[9 + e], wt[3]));
        }
        if (packed_out)
            store_xyz8(out.positions + 3 * v, xs[0], xs[1], xs[2]);
        else
            store_xyz8_strided(out.positions, out.position_stride, v, xs[0], xs[1], xs[2]);
        if (!normals) continue;

        // n = N·cof(F) · n_rest (glm's mat3·vec3 order), normalized as apply_scalar does.
        __m256 m[12];
        gather_columns4(rec, 12, m + 0);
        gather_columns4(rec, 16, m + 4);
        gather_columns4(rec, 20, m + 8);
        __m256 ns[3];
        for (int r = 0; r < 3; ++r)
            ns[r] = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(m[r], qx), _mm256_mul_ps(m[3 + r], qy)),
                                  _mm256_mul_ps(m[6 + r], qz));
        const __m256 len2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(ns[0], ns[0]), _mm256_mul_ps(ns[1], ns[1])),
                                          _mm256_mul_ps(ns[2], ns[2]));
        const __m256 positive = _mm256_cmp_ps(len2, zero, _CMP_GT_OQ);
        const __m256 inv = _mm256_div_ps(one, _mm256_sqrt_ps(len2));
        for (int r = 0; r < 3; ++r) ns[r] = _mm256_and_ps(positive, _mm256_mul_ps(ns[r], inv));
        if (packed_out)
            store_xyz8(out.normals + 3 * v, ns[0], ns[1], ns[2]);
        else
            store_xyz8_strided(out.normals, out.normal_stride, v, ns[0], ns[1], ns[2]);
    }
    apply_scalar(l, p, mesh, out, normals, v, end);
}

bool cpu_has_avx2() {
    static const bool has = [] {
        __builtin_cpu_init();
        return __builtin_cpu_supports("avx2") != 0;
    }();
    return has;
}
#endif

// Test and benchmark knob, and the SIMFFD_APPLY_SIMD=0 environment variable (CI runs the
// tests once with it, so both kernels pass the same suite).
std::atomic<int> g_simd_override{-1};  // -1: not set (environment / automatic)

bool simd_enabled() {
    const int o = g_simd_override.load(std::memory_order_relaxed);
    if (o >= 0) return o != 0;
    static const bool from_env = [] {
        const char* e = std::getenv("SIMFFD_APPLY_SIMD");
        return !(e && e[0] == '0');
    }();
    return from_env;
}

}  // namespace

const char* apply_kernel_name() {
#ifdef SIMFFD_APPLY_AVX2
    if (simd_enabled() && cpu_has_avx2()) return "avx2";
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
    simd = simd_enabled() && cpu_has_avx2() && use_records(l, mesh.vertex_count);
#endif
    const PreparedLattice p = prepare(l, deformed, object_to_world, normals, simd, threads);
    detail::parallel_for(mesh.vertex_count, threads, [&](std::size_t begin, std::size_t end) {
#ifdef SIMFFD_APPLY_AVX2
        if (simd) return apply_avx2(l, p, mesh, out, normals, begin, end);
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
