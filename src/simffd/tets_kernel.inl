// The SIMD apply kernel (docs/design.md §2), included by tets.cpp once per instruction set under
// `#pragma GCC target`, inside a namespace named after it: 8 vertices at a time in 256-bit
// registers, the scalar kernel's operations in the same order on the same values, so every
// output bit equals apply_scalar's (no FMA: simffd_core builds with -ffp-contract=off).
// Compiled with AVX-512VL the same code gets 32 vector registers and mask blends.
// Needs, from the including file: PreparedLattice, TetRecord, apply_scalar, store.

namespace SIMFFD_KERNEL_NS {

// 8 packed xyz triples (24 floats) → x, y, z vectors.
inline void load_xyz8(const float* s, __m256& x, __m256& y, __m256& z) {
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
template <bool Stream = false>
inline void store_xyz8(float* d, __m256 x, __m256 y, __m256 z) {
    const __m256 rxy = _mm256_shuffle_ps(x, y, _MM_SHUFFLE(2, 0, 2, 0));
    const __m256 ryz = _mm256_shuffle_ps(y, z, _MM_SHUFFLE(3, 1, 3, 1));
    const __m256 rzx = _mm256_shuffle_ps(z, x, _MM_SHUFFLE(3, 1, 2, 0));
    const __m256 r03 = _mm256_shuffle_ps(rxy, rzx, _MM_SHUFFLE(2, 0, 2, 0));
    const __m256 r14 = _mm256_shuffle_ps(ryz, rxy, _MM_SHUFFLE(3, 1, 2, 0));
    const __m256 r25 = _mm256_shuffle_ps(rzx, ryz, _MM_SHUFFLE(3, 1, 3, 1));
    if constexpr (Stream) {  // d is 32-byte aligned
        _mm256_stream_ps(d + 0, _mm256_permute2f128_ps(r03, r14, 0x20));
        _mm256_stream_ps(d + 8, _mm256_permute2f128_ps(r25, r03, 0x30));
        _mm256_stream_ps(d + 16, _mm256_permute2f128_ps(r14, r25, 0x31));
    } else {
        _mm256_storeu_ps(d + 0, _mm256_permute2f128_ps(r03, r14, 0x20));
        _mm256_storeu_ps(d + 8, _mm256_permute2f128_ps(r25, r03, 0x30));
        _mm256_storeu_ps(d + 16, _mm256_permute2f128_ps(r14, r25, 0x31));
    }
}

// Strided forms (any stride >= 12 bytes): per-lane scalar loads and stores.
inline void load_xyz8_strided(const float* base, std::size_t stride, std::size_t v,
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

inline void store_xyz8_strided(float* base, std::size_t stride, std::size_t v, __m256 x,
                                           __m256 y, __m256 z) {
    alignas(32) float t[3][8];
    _mm256_store_ps(t[0], x);
    _mm256_store_ps(t[1], y);
    _mm256_store_ps(t[2], z);
    for (int i = 0; i < 8; ++i) store(base, stride, v + std::size_t(i), {t[0][i], t[1][i], t[2][i]});
}

// Columns c..c+3 of 8 records (floats [c, c+4) of each) as 4 vectors (one per column).
inline void gather_columns4(const float* const rec[8], int c, __m256 col[4]) {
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
inline __m256 clamp8(__m256 x, __m256 lo, __m256 hi) {
    return _mm256_min_ps(hi, _mm256_max_ps(lo, x));
}

inline __m256 select8(__m256 mask, __m256 if_true, __m256 if_false) {
    return _mm256_blendv_ps(if_false, if_true, mask);
}

void apply(const Lattice& l, const PreparedLattice& p, const MeshView& mesh, const VertexOutput& out,
           bool normals, std::size_t begin, std::size_t end) {
    const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f), half = _mm256_set1_ps(0.5f);
    const __m256 ox = _mm256_set1_ps(p.origin.x), oy = _mm256_set1_ps(p.origin.y), oz = _mm256_set1_ps(p.origin.z);
    __m256 g[3][4];  // g[a] = Lattice::grid_axis(a): e_a, 1/h_a
    for (int a = 0; a < 3; ++a)
        for (int c = 0; c < 4; ++c) g[a][c] = _mm256_set1_ps(p.axes[a][c]);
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

    // Large packed outputs are written with non-temporal stores: they will not be read back
    // by this thread soon, and streaming saves the read-for-ownership of every output line.
    // That needs 32-byte aligned blocks: peel scalar vertices until the positions are.
    std::size_t v = begin;
    bool stream_p = false, stream_n = false;
    const auto aligned = [](const float* base, std::size_t vertex) {
        return (reinterpret_cast<std::uintptr_t>(base + 3 * vertex) & 31) == 0;
    };
    if (packed_out && mesh.vertex_count * 24 >= kStreamBytes) {
        std::size_t v0 = v;
        while (v0 < end && v0 < v + 8 && !aligned(out.positions, v0)) ++v0;
        if (v0 < end && aligned(out.positions, v0)) {
            apply_scalar(l, p, mesh, out, normals, v, v0);
            v = v0;
            stream_p = true;
            stream_n = normals && aligned(out.normals, v0);
        }
    }
    for (; v + 8 <= end; v += 8) {
        __m256 px, py, pz, qx, qy, qz;
        if (packed_in) {
            load_xyz8(mesh.positions + 3 * v, px, py, pz);
            if (normals) load_xyz8(mesh.normals + 3 * v, qx, qy, qz);
        } else {
            load_xyz8_strided(mesh.positions, mesh.position_stride, v, px, py, pz);
            if (normals) load_xyz8_strided(mesh.normals, mesh.normal_stride, v, qx, qy, qz);
        }
        // simffd_to_grid: ((d.x·e.x + d.y·e.y) + d.z·e.z) · (1/h), per axis.
        const __m256 dx = _mm256_sub_ps(px, ox), dy = _mm256_sub_ps(py, oy), dz = _mm256_sub_ps(pz, oz);
        __m256 grid[3];
        for (int a = 0; a < 3; ++a)
            grid[a] = _mm256_mul_ps(_mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, g[a][0]), _mm256_mul_ps(dy, g[a][1])),
                                                  _mm256_mul_ps(dz, g[a][2])),
                                    g[a][3]);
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
        if (stream_p)
            store_xyz8<true>(out.positions + 3 * v, xs[0], xs[1], xs[2]);
        else if (packed_out)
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
        if (stream_n)
            store_xyz8<true>(out.normals + 3 * v, ns[0], ns[1], ns[2]);
        else if (packed_out)
            store_xyz8(out.normals + 3 * v, ns[0], ns[1], ns[2]);
        else
            store_xyz8_strided(out.normals, out.normal_stride, v, ns[0], ns[1], ns[2]);
    }
    if (stream_p) _mm_sfence();  // order the streamed lines before the join
    apply_scalar(l, p, mesh, out, normals, v, end);
}

}  // namespace SIMFFD_KERNEL_NS
