// Triangle → proxy-face binning and the per-face averaging stage (docs/design.md §3).
//
// Tolerances: areas and area-weighted means 1e-5 relative (float sums of a few hundred
// positive terms); the spec's rules are re-evaluated here in double precision, and
// triangles within 1e-3 (relative) of a rule's boundary (25° cap cone, the |x'|h_y = |y'|h_x
// diagonal, a cell boundary, the 0.5 rim limit) are not checked for their bin.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>

#include "test_util.hpp"

using namespace simffd;
using namespace simffd_test;

namespace {

const float kNaN = std::numeric_limits<float>::quiet_NaN();
const float kInf = std::numeric_limits<float>::infinity();

// face index of each triangle, −1 when not binned; fails on duplicates / malformed CSR.
std::vector<int> face_of_triangles(const FaceBins& b, std::size_t tri_count, std::size_t faces) {
    std::vector<int> f(tri_count, -1);
    EXPECT_EQ(b.offsets.size(), faces + 1);
    EXPECT_EQ(b.face_count(), faces);
    if (b.offsets.size() != faces + 1) return f;
    EXPECT_EQ(b.offsets.front(), 0u);
    EXPECT_EQ(b.offsets.back(), b.triangles.size());
    EXPECT_EQ(b.areas.size(), b.triangles.size());
    for (std::size_t face = 0; face < faces; ++face) {
        EXPECT_LE(b.offsets[face], b.offsets[face + 1]);
        for (std::uint32_t e = b.offsets[face]; e < b.offsets[face + 1]; ++e) {
            std::uint32_t t = b.triangles[e];
            EXPECT_LT(t, tri_count);
            if (t >= tri_count) continue;
            if (e > b.offsets[face]) {
                EXPECT_LT(b.triangles[e - 1], t) << "not ascending in face " << face;
            }
            EXPECT_EQ(f[t], -1) << "triangle " << t << " binned twice";
            f[t] = int(face);
        }
    }
    return f;
}

// A hand-built sheet scene: lattice 2×1×1 cells over [0,2]×[0,2]×[0,1].
struct SmallSheet {
    Lattice lattice = make_lattice(Frame{}, glm::vec3(2, 2, 1), glm::ivec3(2, 1, 1));
    Mesh mesh = make_mesh(
        {
            {0.1f, 0.1f, 0.5f}, {0.9f, 0.1f, 0.5f}, {0.1f, 1.9f, 0.5f},  // tri 0: top, cell 0, area 0.72
            {0.2f, 0.2f, 0.5f}, {0.5f, 0.2f, 0.5f}, {0.2f, 0.6f, 0.5f},  // tri 1: top, cell 0, area 0.06
            {1.2f, 0.2f, 0.5f}, {1.2f, 1.2f, 0.5f}, {1.8f, 0.2f, 0.5f},  // tri 2: bottom, cell 1, area 0.3
            {1.5f, 0.5f, 0.2f}, {1.7f, 0.5f, 0.2f}, {1.5f, 0.5f, 0.8f},  // tri 3: rim (normal ±y)
        },
        {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11});
    static constexpr double kArea0 = 0.72, kArea1 = 0.06, kArea2 = 0.3;
};

}  // namespace

// ---------------------------------------------------------------------------------------
// Binning

TEST(Binning, ProxyFaceCounts) {
    Lattice m = make_lattice(Frame{}, glm::vec3(1), glm::ivec3(1, 1, 17));
    EXPECT_EQ(proxy_face_count(m, Model::match), 4u * 17u);
    Lattice s = make_lattice(Frame{}, glm::vec3(1), glm::ivec3(5, 3, 1));
    EXPECT_EQ(proxy_face_count(s, Model::sheet), 2u * 15u);
}

TEST(Binning, MatchCylindricalMapFollowsSpec) {
    Mesh m = make_matchstick(2000);
    MeshView v = m.view();
    const int N = 20;
    Lattice l = fit_match_lattice(v, N);
    FaceBins b = bin_triangles(v, l, Model::match);
    const std::size_t T = v.triangle_count();
    std::vector<int> face = face_of_triangles(b, T, 4u * N);

    const double cos25 = std::cos(25.0 * M_PI / 180.0);
    const glm::dvec3 ex(l.frame.x), ey(l.frame.y), ez(l.frame.z), o(l.frame.origin);
    const double hx = 0.5 * l.extent.x, hy = 0.5 * l.extent.y;
    std::size_t caps = 0, mapped = 0, checked = 0;
    for (std::size_t t = 0; t < T; ++t) {
        glm::dvec3 n = glm::normalize(glm::dvec3(tri_normal_raw(v, t)));
        double c = std::abs(glm::dot(n, ez));
        bool cap = c > cos25;
        if (std::abs(c - cos25) < 1e-3) continue;  // too close to the cone to call
        if (cap) {
            ++caps;
            EXPECT_EQ(face[t], -1) << "end-cap triangle " << t << " was binned";
            continue;
        }
        ++mapped;
        ASSERT_GE(face[t], 0) << "side triangle " << t << " not binned";
        EXPECT_NEAR(b.areas[std::distance(b.triangles.begin(),
                                          std::find(b.triangles.begin(), b.triangles.end(), t))],
                    tri_area(v, t), 1e-5 * tri_area(v, t) + 1e-9);
        glm::dvec3 d = glm::dvec3(tri_centroid(v, t)) - o;
        double gz = glm::dot(d, ez) * N / l.extent.z;
        double xp = glm::dot(d, ex) - hx, yp = glm::dot(d, ey) - hy;
        double lhs = std::abs(xp) * hy, rhs = std::abs(yp) * hx;
        if (std::abs(gz - std::round(gz)) < 1e-3 || std::abs(lhs - rhs) < 1e-3 * (lhs + rhs)) continue;
        int k = std::clamp(int(std::floor(gz)), 0, N - 1);
        int side = lhs >= rhs ? (xp >= 0 ? kPlusX : kMinusX) : (yp >= 0 ? kPlusY : kMinusY);
        EXPECT_EQ(face[t], 4 * k + side) << "triangle " << t;
        ++checked;
    }
    EXPECT_GT(caps, 0u) << "the matchstick has end caps";
    EXPECT_GT(mapped, T / 2);
    EXPECT_GT(checked, mapped * 9 / 10);
    // Every side face of every cell receives triangles.
    for (int f = 0; f < 4 * N; ++f) EXPECT_GT(b.offsets[f + 1], b.offsets[f]) << "face " << f << " empty";
}

TEST(Binning, SheetOrthogonalMapFollowsSpec) {
    Mesh m = make_sheet(2000);
    MeshView v = m.view();
    const int NX = 8, NY = 6;
    Lattice l = fit_sheet_lattice(v, NX, NY);
    FaceBins b = bin_triangles(v, l, Model::sheet);
    const std::size_t T = v.triangle_count();
    std::vector<int> face = face_of_triangles(b, T, 2u * NX * NY);
    const glm::dvec3 ex(l.frame.x), ey(l.frame.y), ez(l.frame.z), o(l.frame.origin);
    std::size_t rims = 0, checked = 0;
    for (std::size_t t = 0; t < T; ++t) {
        glm::dvec3 n = glm::normalize(glm::dvec3(tri_normal_raw(v, t)));
        double c = glm::dot(n, ez);
        if (std::abs(std::abs(c) - 0.5) < 1e-3) continue;
        if (std::abs(c) < 0.5) {
            ++rims;
            EXPECT_EQ(face[t], -1) << "rim triangle " << t << " was binned";
            continue;
        }
        glm::dvec3 d = glm::dvec3(tri_centroid(v, t)) - o;
        double gx = glm::dot(d, ex) * NX / l.extent.x, gy = glm::dot(d, ey) * NY / l.extent.y;
        ASSERT_GE(face[t], 0) << "triangle " << t;
        if (std::abs(gx - std::round(gx)) < 1e-3 || std::abs(gy - std::round(gy)) < 1e-3) continue;
        int i = std::clamp(int(std::floor(gx)), 0, NX - 1), j = std::clamp(int(std::floor(gy)), 0, NY - 1);
        EXPECT_EQ(face[t], 2 * (i + NX * j) + (c > 0 ? kTop : kBottom)) << "triangle " << t;
        ++checked;
    }
    EXPECT_GT(rims, 0u);
    EXPECT_GT(checked, T / 2);
    for (int f = 0; f < 2 * NX * NY; ++f) EXPECT_GT(b.offsets[f + 1], b.offsets[f]) << "face " << f << " empty";
}

TEST(Binning, HandBuiltSheet) {
    SmallSheet s;
    FaceBins b = bin_triangles(s.mesh.view(), s.lattice, Model::sheet);
    std::vector<int> face = face_of_triangles(b, 4, 4);
    EXPECT_EQ(face[0], 0);   // cell 0 top
    EXPECT_EQ(face[1], 0);
    EXPECT_EQ(face[2], 3);   // cell 1 bottom
    EXPECT_EQ(face[3], -1);  // rim
}

// ---------------------------------------------------------------------------------------
// Averaging

TEST(Averaging, UniformFieldGivesThatValueOnEveryNonEmptyFace) {
    for (int which = 0; which < 2; ++which) {
        Mesh m = which == 0 ? make_matchstick(2000) : make_sheet(1500);
        MeshView v = m.view();
        Model model = which == 0 ? Model::match : Model::sheet;
        Lattice l = which == 0 ? fit_match_lattice(v, 20) : fit_sheet_lattice(v, 8, 6);
        FaceBins b = bin_triangles(v, l, model);
        const float T0 = 731.25f, P0 = 0.0137f;
        std::vector<float> T(v.vertex_count, T0), P(v.vertex_count, P0);
        FieldsView fv{T.data(), P.data(), T.size(), FieldDomain::per_vertex};
        std::vector<glm::vec4> fvals;
        average_faces(b, v, fv, fvals);
        ASSERT_EQ(fvals.size(), b.face_count());
        for (std::size_t f = 0; f < fvals.size(); ++f) {
            double area = 0.0;
            for (std::uint32_t e = b.offsets[f]; e < b.offsets[f + 1]; ++e) area += b.areas[e];
            ASSERT_TRUE(all_finite(fvals[f]));
            EXPECT_NEAR(fvals[f].z, area, 1e-5 * area) << "face " << f;
            if (area > 0) {
                EXPECT_NEAR(fvals[f].x, T0, 1e-5f * T0) << "face " << f;
                EXPECT_NEAR(fvals[f].y, P0, 1e-5f * P0) << "face " << f;
            } else {
                EXPECT_EQ(fvals[f], glm::vec4(0.0f));
            }
        }
    }
}

TEST(Averaging, AreaWeightedPerTriangle) {
    SmallSheet s;
    MeshView v = s.mesh.view();
    FaceBins b = bin_triangles(v, s.lattice, Model::sheet);
    std::vector<float> T = {100, 500, 300, 999}, P = {0.1f, 0.5f, 0.3f, 9.0f};
    std::vector<glm::vec4> f;
    average_faces(b, v, {T.data(), P.data(), 4, FieldDomain::per_triangle}, f);
    ASSERT_EQ(f.size(), 4u);
    const double a0 = SmallSheet::kArea0, a1 = SmallSheet::kArea1;
    EXPECT_NEAR(f[0].x, (a0 * 100 + a1 * 500) / (a0 + a1), 1e-3);
    EXPECT_NEAR(f[0].y, (a0 * 0.1 + a1 * 0.5) / (a0 + a1), 1e-6);
    EXPECT_NEAR(f[0].z, a0 + a1, 1e-6);
    // Not the plain mean (which would be 300).
    EXPECT_GT(std::abs(f[0].x - 300.0f), 50.0f);
    EXPECT_EQ(f[1], glm::vec4(0.0f)) << "cell 0 bottom is empty";
    EXPECT_EQ(f[2], glm::vec4(0.0f)) << "cell 1 top is empty (the rim triangle is not mapped)";
    EXPECT_NEAR(f[3].x, 300.0f, 1e-3f);
    EXPECT_NEAR(f[3].y, 0.3f, 1e-6f);
    EXPECT_NEAR(f[3].z, SmallSheet::kArea2, 1e-6f);
}

TEST(Averaging, PerVertexTriangleValueIsMeanOfItsVertices) {
    SmallSheet s;
    MeshView v = s.mesh.view();
    FaceBins b = bin_triangles(v, s.lattice, Model::sheet);
    std::vector<float> T = {100, 200, 600, 400, 500, 900, 10, 20, 30, 1e6f, 1e6f, 1e6f};
    std::vector<float> P(12);
    for (int i = 0; i < 12; ++i) P[i] = 0.01f * float(i + 1);
    std::vector<glm::vec4> f;
    average_faces(b, v, {T.data(), P.data(), 12, FieldDomain::per_vertex}, f);
    const double a0 = SmallSheet::kArea0, a1 = SmallSheet::kArea1;
    double t0 = 300, t1 = 600, p0 = 0.02, p1 = 0.05;
    EXPECT_NEAR(f[0].x, (a0 * t0 + a1 * t1) / (a0 + a1), 1e-3);
    EXPECT_NEAR(f[0].y, (a0 * p0 + a1 * p1) / (a0 + a1), 1e-6);
    EXPECT_NEAR(f[3].x, 20.0f, 1e-4f);
    EXPECT_NEAR(f[3].y, 0.08f, 1e-6f);
}

TEST(Averaging, NonFiniteValuesAreLeftOut) {
    SmallSheet s;
    MeshView v = s.mesh.view();
    FaceBins b = bin_triangles(v, s.lattice, Model::sheet);
    std::vector<glm::vec4> f;
    {   // NaN temperature on triangle 1: face 0 is triangle 0 alone (value and area).
        std::vector<float> T = {100, kNaN, 300, 999}, P = {0.1f, 0.5f, 0.3f, 9.0f};
        average_faces(b, v, {T.data(), P.data(), 4, FieldDomain::per_triangle}, f);
        EXPECT_NEAR(f[0].x, 100.0f, 1e-3f);
        EXPECT_NEAR(f[0].y, 0.1f, 1e-6f);
        EXPECT_NEAR(f[0].z, SmallSheet::kArea0, 1e-6f);
    }
    {   // Inf pyrolysis on triangle 0: triangle 1 alone.
        std::vector<float> T = {100, 500, 300, 999}, P = {kInf, 0.5f, 0.3f, 9.0f};
        average_faces(b, v, {T.data(), P.data(), 4, FieldDomain::per_triangle}, f);
        EXPECT_NEAR(f[0].x, 500.0f, 1e-3f);
        EXPECT_NEAR(f[0].y, 0.5f, 1e-6f);
        EXPECT_NEAR(f[0].z, SmallSheet::kArea1, 1e-6f);
    }
    {   // Everything in face 0 and face 3 is no-data: both empty, zeros, never NaN.
        std::vector<float> T = {kNaN, 500, -kInf, 999}, P = {0.1f, kNaN, 0.3f, kNaN};
        average_faces(b, v, {T.data(), P.data(), 4, FieldDomain::per_triangle}, f);
        for (auto& x : f) EXPECT_EQ(x, glm::vec4(0.0f));
    }
    {   // Per-vertex: a NaN at vertex 4 removes triangle 1 only.
        std::vector<float> T(12, 700.0f), P(12, 0.01f);
        T[0] = T[1] = T[2] = 100.0f;
        T[4] = kNaN;
        average_faces(b, v, {T.data(), P.data(), 12, FieldDomain::per_vertex}, f);
        EXPECT_NEAR(f[0].x, 100.0f, 1e-3f);
        EXPECT_NEAR(f[0].z, SmallSheet::kArea0, 1e-6f);
        EXPECT_NEAR(f[3].x, 700.0f, 1e-3f);
    }
}

TEST(Averaging, RandomNaNsOnMatchNeverReachOutput) {
    Mesh m = make_matchstick(2000);
    MeshView v = m.view();
    Lattice l = fit_match_lattice(v, 20);
    FaceBins b = bin_triangles(v, l, Model::match);
    Rng rng(40);
    std::vector<float> T(v.vertex_count), P(v.vertex_count);
    for (std::size_t i = 0; i < T.size(); ++i) {
        T[i] = rng.uni(300, 1200);
        P[i] = rng.uni(0, 0.05f);
        if (rng.uni() < 0.2f) T[i] = kNaN;
        if (rng.uni() < 0.1f) P[i] = rng.uni() < 0.5f ? kInf : -kInf;
    }
    std::vector<glm::vec4> f;
    average_faces(b, v, {T.data(), P.data(), T.size(), FieldDomain::per_vertex}, f);
    std::size_t nonempty = 0;
    for (auto& x : f) {
        ASSERT_TRUE(all_finite(x));
        if (x.z > 0) {
            ++nonempty;
            EXPECT_GE(x.x, 300.0f - 1e-2f);
            EXPECT_LE(x.x, 1200.0f + 1e-2f);
        } else {
            EXPECT_EQ(x, glm::vec4(0.0f));
        }
    }
    EXPECT_GT(nonempty, 0u);
}

TEST(Averaging, ValidateFields) {
    Mesh m = make_sheet(200);
    MeshView v = m.view();
    std::vector<float> T(v.vertex_count, 600.0f), P(v.vertex_count, 0.01f);
    EXPECT_NO_THROW(validate_fields({T.data(), P.data(), T.size(), FieldDomain::per_vertex}, v));
    error_message([&] { validate_fields({nullptr, P.data(), T.size(), FieldDomain::per_vertex}, v); });
    error_message([&] { validate_fields({T.data(), nullptr, T.size(), FieldDomain::per_vertex}, v); });
    error_message([&] { validate_fields({T.data(), P.data(), T.size() - 1, FieldDomain::per_vertex}, v); });
    std::vector<float> Tt(v.triangle_count(), 600.0f), Pt(v.triangle_count(), 0.01f);
    EXPECT_NO_THROW(validate_fields({Tt.data(), Pt.data(), Tt.size(), FieldDomain::per_triangle}, v));
    error_message([&] { validate_fields({T.data(), P.data(), T.size(), FieldDomain::per_triangle}, v); });
}

// ---------------------------------------------------------------------------------------
// The fixed reduction order (FaceBins' blocks, binding.hpp)

namespace {

// Per face, the area-weighted means in double precision, straight from the spec.
std::vector<glm::dvec3> reference_means(const FaceBins& b, const MeshView& v, const std::vector<float>& T,
                                        const std::vector<float>& P) {
    std::vector<glm::dvec3> out(b.face_count(), glm::dvec3(0.0));
    for (std::size_t f = 0; f < b.face_count(); ++f) {
        glm::dvec3 sum(0.0);
        for (std::uint32_t e = b.offsets[f]; e < b.offsets[f + 1]; ++e) {
            const std::uint32_t* tri = v.indices + 3 * std::size_t(b.triangles[e]);
            const double t = (double(T[tri[0]]) + T[tri[1]] + T[tri[2]]) / 3.0;
            const double p = (double(P[tri[0]]) + P[tri[1]] + P[tri[2]]) / 3.0;
            if (!std::isfinite(t) || !std::isfinite(p)) continue;
            sum += glm::dvec3(b.areas[e] * t, b.areas[e] * p, b.areas[e]);
        }
        out[f] = sum.z > 0 ? glm::dvec3(sum.x / sum.z, sum.y / sum.z, sum.z) : glm::dvec3(0.0);
    }
    return out;
}

}  // namespace

TEST(AveragingOrder, BlocksCutAtFacesAndMultiplesOfTheBlockSize) {
    Mesh m = make_matchstick(60000);
    MeshView v = m.view();
    FaceBins b = bin_triangles(v, fit_match_lattice(v, 20), Model::match);
    ASSERT_EQ(b.block_offsets.size(), b.face_count() + 1);
    ASSERT_EQ(b.block_starts.back(), b.triangles.size());
    ASSERT_EQ(b.corners.size(), b.triangles.size());
    std::uint32_t longest = 0;
    for (std::size_t f = 0; f < b.face_count(); ++f) {
        const std::uint32_t first = b.block_offsets[f], last = b.block_offsets[f + 1];
        if (b.offsets[f] == b.offsets[f + 1]) {
            EXPECT_EQ(first, last) << "empty face " << f << " has blocks";
            continue;
        }
        ASSERT_LT(first, last);
        EXPECT_EQ(b.block_starts[first], b.offsets[f]);
        EXPECT_EQ(b.block_starts[last], b.offsets[f + 1]);
        for (std::uint32_t k = first; k < last; ++k) {
            const std::uint32_t begin = b.block_starts[k], end = b.block_starts[k + 1];
            ASSERT_LT(begin, end);
            longest = std::max(longest, end - begin);
            // No block crosses a multiple of kAverageBlock (bin chunks start at such
            // multiples, so a block never spans two GPU dispatches).
            EXPECT_EQ(begin / kAverageBlock, (end - 1) / kAverageBlock);
        }
    }
    // The serial bound of the GPU kernels: a lane loops over at most 4 entries per block
    // and over ceil(blocks / lanes) block sums per face.
    EXPECT_LE(longest, kAverageBlock);
    EXPECT_LE((longest + kAverageLanes - 1) / kAverageLanes, 4u);
    EXPECT_GT(b.max_face_blocks(), 1u);
    EXPECT_LE((b.max_face_blocks() + kAverageLanes - 1) / kAverageLanes, 1024u);
}

TEST(AveragingOrder, AgreesWithDoublePrecisionOnALargeMeshWithNoData) {
    Mesh m = make_matchstick(200000);
    MeshView v = m.view();
    FaceBins b = bin_triangles(v, fit_match_lattice(v, 20), Model::match);
    // No data nowhere (every block in the per-vertex form), rarely (a few blocks summed per
    // triangle) and often (most blocks).
    for (float rate : {0.0f, 1e-4f, 0.01f}) {
    SCOPED_TRACE("no-data rate " + std::to_string(rate));
    Rng rng(11);
    std::vector<float> T(v.vertex_count), P(v.vertex_count);
    for (std::size_t i = 0; i < T.size(); ++i) {
        T[i] = rng.uni(300, 1200);
        P[i] = rng.uni(0, 0.05f);
        if (rng.uni() < rate) T[i] = kNaN;
        if (rng.uni() < rate) P[i] = kInf;
    }
    std::vector<glm::vec4> f;
    average_faces(b, v, {T.data(), P.data(), T.size(), FieldDomain::per_vertex}, f);
    const std::vector<glm::dvec3> want = reference_means(b, v, T, P);
    for (std::size_t i = 0; i < f.size(); ++i) {
        // Pairwise sums of ~10^4 positive terms: well within 1e-6 relative.
        EXPECT_NEAR(f[i].x, want[i].x, 1e-6 * std::abs(want[i].x) + 1e-6) << "face " << i;
        EXPECT_NEAR(f[i].y, want[i].y, 1e-6 * std::abs(want[i].y) + 1e-12) << "face " << i;
        EXPECT_NEAR(f[i].z, want[i].z, 1e-6 * want[i].z) << "face " << i;
    }
    }
}

TEST(AveragingOrder, EmptyFacesAndAllNoDataFacesAreEmpty) {
    Mesh m = make_sheet(20000);
    MeshView v = m.view();
    FaceBins b = bin_triangles(v, fit_sheet_lattice(v, 8, 8), Model::sheet);
    std::vector<float> T(v.vertex_count, 800.0f), P(v.vertex_count, 0.01f);
    // Every vertex of face 0's triangles is no data: the face is left empty.
    ASSERT_LT(b.offsets[0], b.offsets[1]) << "premise: face 0 has triangles";
    for (std::uint32_t e = b.offsets[0]; e < b.offsets[1]; ++e)
        for (int c = 0; c < 3; ++c) T[b.corners[e][c]] = kNaN;
    std::vector<glm::vec4> f;
    average_faces(b, v, {T.data(), P.data(), T.size(), FieldDomain::per_vertex}, f);
    EXPECT_EQ(f[0], glm::vec4(0.0f));
    // The other faces keep their data (a fully covered sheet: none is empty).
    for (std::size_t i = 1; i < f.size(); ++i) {
        ASSERT_LT(b.offsets[i], b.offsets[i + 1]) << "face " << i;
        EXPECT_NEAR(f[i].x, 800.0f, 1e-3f) << "face " << i;
    }
    // A bin list without triangles on the way (an extra empty face in the middle).
    FaceBins gap = b;
    gap.offsets.insert(gap.offsets.begin() + 2, gap.offsets[2]);
    build_average_blocks(gap);
    EXPECT_EQ(gap.block_offsets[2], gap.block_offsets[3]);
}

TEST(AveragingOrder, ThreadCountDoesNotChangeABit) {
    Mesh m = make_matchstick(100000);
    MeshView v = m.view();
    FaceBins b = bin_triangles(v, fit_match_lattice(v, 20), Model::match);
    Rng rng(5);
    std::vector<float> T(v.vertex_count), P(v.vertex_count);
    for (std::size_t i = 0; i < T.size(); ++i) {
        T[i] = rng.uni(300, 1200);
        P[i] = rng.uni(0, 0.05f);
        if (rng.uni() < 0.02f) T[i] = kNaN;
    }
    std::vector<glm::vec4> one, two, seven;
    const FieldsView fv{T.data(), P.data(), T.size(), FieldDomain::per_vertex};
    average_faces(b, v, fv, one, 1);
    average_faces(b, v, fv, two, 2);
    average_faces(b, v, fv, seven, 7);
    ASSERT_EQ(one.size(), two.size());
    EXPECT_EQ(0, std::memcmp(one.data(), two.data(), one.size() * sizeof(glm::vec4)));
    EXPECT_EQ(0, std::memcmp(one.data(), seven.data(), one.size() * sizeof(glm::vec4)));
}
