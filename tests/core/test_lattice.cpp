// Lattice indexing, fitting (docs/design.md §1), mesh and lattice validation, procedural meshes.
//
// Tolerances: positions are compared to 1e-5 × the object size (float rounding of a few
// operations on coordinates of magnitude ~size); frame axes to 1e-5 absolute (unit vectors).
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

#include "test_util.hpp"

using namespace simffd;
using namespace simffd_test;

namespace {

struct Box {
    glm::vec3 lo{INFINITY}, hi{-INFINITY};
};
Box bbox_in_frame(const MeshView& m, const Frame& f) {
    Box b;
    for (std::size_t v = 0; v < m.vertex_count; ++v) {
        glm::vec3 d = m.position(v) - f.origin;
        glm::vec3 c(glm::dot(d, f.x), glm::dot(d, f.y), glm::dot(d, f.z));
        b.lo = glm::min(b.lo, c);
        b.hi = glm::max(b.hi, c);
    }
    return b;
}

void expect_frame_orthonormal_right_handed(const Frame& f) {
    const float tol = 1e-5f;
    EXPECT_NEAR(glm::length(f.x), 1.0f, tol);
    EXPECT_NEAR(glm::length(f.y), 1.0f, tol);
    EXPECT_NEAR(glm::length(f.z), 1.0f, tol);
    EXPECT_NEAR(glm::dot(f.x, f.y), 0.0f, tol);
    EXPECT_NEAR(glm::dot(f.y, f.z), 0.0f, tol);
    EXPECT_NEAR(glm::dot(f.z, f.x), 0.0f, tol);
    EXPECT_GT(glm::dot(glm::cross(f.x, f.y), f.z), 1.0f - tol) << "frame is left-handed";
}

// Every vertex strictly inside: grid coordinates in the open box (0, n).
void expect_strictly_inside(const Lattice& l, const MeshView& m) {
    std::size_t bad = 0;
    for (std::size_t v = 0; v < m.vertex_count; ++v) {
        glm::vec3 g = l.to_grid(m.position(v));
        for (int a = 0; a < 3; ++a)
            if (!(g[a] > 0.0f && g[a] < float(l.cells[a]))) ++bad;
    }
    EXPECT_EQ(bad, 0u) << "mesh vertices on or outside the fitted lattice";
}

void expect_vec_near(glm::vec3 a, glm::vec3 b, float tol, const char* what = "") {
    EXPECT_NEAR(a.x, b.x, tol) << what;
    EXPECT_NEAR(a.y, b.y, tol) << what;
    EXPECT_NEAR(a.z, b.z, tol) << what;
}

// Closed 2-manifold check: every undirected edge used by exactly two triangles, once in
// each direction (consistent winding).
void expect_closed_consistent(const Mesh& m) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
    for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3)
        for (int e = 0; e < 3; ++e) {
            std::uint32_t a = m.indices[t + e], b = m.indices[t + (e + 1) % 3];
            directed[{a, b}]++;
        }
    std::size_t bad = 0;
    for (auto& [e, n] : directed) {
        auto it = directed.find({e.second, e.first});
        if (n != 1 || it == directed.end() || it->second != 1) ++bad;
    }
    EXPECT_EQ(bad, 0u) << "mesh is not closed with consistent winding";
}

// Signed volume by the divergence theorem (positive for outward winding).
double signed_volume(const Mesh& m) {
    double v = 0.0;
    for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
        glm::dvec3 a(m.positions[m.indices[t]]), b(m.positions[m.indices[t + 1]]),
            c(m.positions[m.indices[t + 2]]);
        v += glm::dot(a, glm::cross(b, c)) / 6.0;
    }
    return v;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Lattice indexing (docs/design.md §1)

TEST(Lattice, RestVertexFormulaAndIndexing) {
    Rng rng(1);
    for (int trial = 0; trial < 20; ++trial) {
        Lattice l = random_lattice(rng, 5);
        const float tol = 1e-5f * lattice_size(l) + 1e-5f * glm::length(l.frame.origin);
        auto rest = l.rest_vertices();
        ASSERT_EQ(rest.size(), l.vertex_count());
        ASSERT_EQ(l.vertex_count(), std::size_t(l.cells.x + 1) * (l.cells.y + 1) * (l.cells.z + 1));
        glm::vec3 h = l.extent / glm::vec3(l.cells);
        std::size_t expect_index = 0;
        for (int k = 0; k <= l.cells.z; ++k)
            for (int j = 0; j <= l.cells.y; ++j)
                for (int i = 0; i <= l.cells.x; ++i, ++expect_index) {
                    ASSERT_EQ(l.vertex_index(i, j, k), expect_index);
                    glm::vec3 p = l.frame.origin + float(i) * h.x * l.frame.x +
                                  float(j) * h.y * l.frame.y + float(k) * h.z * l.frame.z;
                    expect_vec_near(l.rest_vertex(i, j, k), p, tol, "rest_vertex");
                    expect_vec_near(rest[expect_index], p, tol, "rest_vertices");
                    glm::vec3 g = l.to_grid(p);
                    expect_vec_near(g, glm::vec3(i, j, k), 1e-4f, "to_grid");
                }
        for (int k = 0; k < l.cells.z; ++k)
            for (int j = 0; j < l.cells.y; ++j)
                for (int i = 0; i < l.cells.x; ++i) {
                    glm::vec3 c = l.cell_center(i, j, k);
                    expect_vec_near(l.to_grid(c), glm::vec3(i, j, k) + 0.5f, 1e-4f, "cell_center");
                }
    }
}

// ---------------------------------------------------------------------------------------
// Fitting (docs/design.md §1)

TEST(Fit, ExplicitFrameBoundingBoxWithPadding) {
    Rng rng(2);
    Mesh m = make_matchstick(400);
    MeshView v = m.view();
    for (int trial = 0; trial < 5; ++trial) {
        Frame f = random_frame(rng);
        for (float pad : {0.01f, 0.05f}) {
            Lattice l = fit_lattice(v, f, glm::ivec3(3, 2, 5), pad);
            EXPECT_EQ(l.cells, glm::ivec3(3, 2, 5));
            // The frame's axes are kept.
            expect_vec_near(l.frame.x, f.x, 1e-6f);
            expect_vec_near(l.frame.y, f.y, 1e-6f);
            expect_vec_near(l.frame.z, f.z, 1e-6f);
            Box b = bbox_in_frame(v, f);
            glm::vec3 size = b.hi - b.lo;
            float grow = pad * std::max({size.x, size.y, size.z});
            const float tol = 1e-5f * 6.0f;  // object size ~5: relative 1e-5 (+ frame offset)
            expect_vec_near(l.extent, size + 2.0f * grow, tol, "extent = bbox + 2·padding·max");
            // Lattice min corner = bbox min corner − padding, in frame coordinates.
            glm::vec3 d = l.frame.origin - f.origin;
            glm::vec3 o(glm::dot(d, f.x), glm::dot(d, f.y), glm::dot(d, f.z));
            expect_vec_near(o, b.lo - grow, 1e-4f, "origin");
            expect_strictly_inside(l, v);
        }
    }
}

TEST(Fit, MatchAxisAlongLongestSideOfMatchstick) {
    Mesh m = make_matchstick(1000);
    Lattice l = fit_match_lattice(m.view(), 20);
    EXPECT_EQ(l.cells, glm::ivec3(1, 1, 20));
    expect_frame_orthonormal_right_handed(l.frame);
    // Header contract: a match along world x gets e_z = x, and e_x, e_y in cyclic order
    // (e_x = world y, e_y = world z, "up").
    expect_vec_near(l.frame.z, {1, 0, 0}, 1e-5f, "e_z");
    expect_vec_near(l.frame.x, {0, 1, 0}, 1e-5f, "e_x");
    expect_vec_near(l.frame.y, {0, 0, 1}, 1e-5f, "e_y");
    expect_strictly_inside(l, m.view());
    // The match's length dominates the lattice extent.
    EXPECT_GT(l.extent.z, 5.0f);
    EXPECT_LT(l.extent.x, 1.0f);
}

TEST(Fit, MatchAxisAlongLongestSideOfBoxesLongInEachAxis) {
    // Box long in y (and, for completeness, in x and z): e_z must follow the long side,
    // e_x / e_y the other two in cyclic order.
    const glm::vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int a = 0; a < 3; ++a) {
        glm::vec3 hi(0.3f, 0.5f, 0.4f);
        hi[a] = 7.0f;
        Mesh m = make_box(glm::vec3(-0.2f, 0.1f, -1.0f), hi);
        Lattice l = fit_match_lattice(m.view(), 8);
        SCOPED_TRACE("long axis " + std::to_string(a));
        EXPECT_EQ(l.cells, glm::ivec3(1, 1, 8));
        expect_frame_orthonormal_right_handed(l.frame);
        expect_vec_near(l.frame.z, axes[a], 1e-5f, "e_z");
        expect_vec_near(l.frame.x, axes[(a + 1) % 3], 1e-5f, "e_x (cyclic)");
        expect_vec_near(l.frame.y, axes[(a + 2) % 3], 1e-5f, "e_y (cyclic)");
        expect_strictly_inside(l, m.view());
    }
}

TEST(Fit, SheetNormalAlongShortestSide) {
    Mesh s = make_sheet(500);
    Lattice l = fit_sheet_lattice(s.view(), 8, 6);
    EXPECT_EQ(l.cells, glm::ivec3(8, 6, 1));
    expect_frame_orthonormal_right_handed(l.frame);
    EXPECT_NEAR(std::abs(l.frame.z.z), 1.0f, 1e-5f) << "sheet e_z must be the thin axis (world z)";
    expect_strictly_inside(l, s.view());
    EXPECT_GT(l.extent.z, 0.02f);

    // Thin in x or in y: e_z follows the thin side.
    const glm::vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int a = 0; a < 3; ++a) {
        glm::vec3 hi(4.0f, 5.0f, 3.0f);
        hi[a] = 0.05f;
        Mesh m = make_box(glm::vec3(0.0f), hi);
        Lattice lb = fit_sheet_lattice(m.view(), 4, 3);
        SCOPED_TRACE("thin axis " + std::to_string(a));
        EXPECT_EQ(lb.cells, glm::ivec3(4, 3, 1));
        expect_frame_orthonormal_right_handed(lb.frame);
        EXPECT_NEAR(std::abs(glm::dot(lb.frame.z, axes[a])), 1.0f, 1e-5f);
        expect_strictly_inside(lb, m.view());
    }
}

TEST(Fit, FlatMeshGetsPositiveThickness) {
    // A single-layer grid at z = 0 (two triangles per quad).
    std::vector<glm::vec3> p;
    std::vector<std::uint32_t> idx;
    const int n = 5;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) p.push_back({float(i) * 0.8f, float(j) * 0.6f, 0.0f});
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            std::uint32_t a = std::uint32_t(i + (n + 1) * j), b = a + 1, c = a + (n + 1), d = c + 1;
            idx.insert(idx.end(), {a, b, d, a, d, c});
        }
    Mesh m = make_mesh(p, idx);
    MeshView v = m.view();
    ASSERT_NO_THROW(validate_mesh(v));

    Lattice ls = fit_sheet_lattice(v, 4, 4);
    EXPECT_GT(ls.extent.z, 0.0f);
    EXPECT_NEAR(ls.extent.z, 2.0f * 0.01f * 4.0f, 1e-5f) << "thickness = 2 × padding × largest extent";
    expect_strictly_inside(ls, v);
    for (int a = 0; a < 3; ++a) EXPECT_TRUE(std::isfinite(ls.extent[a]));

    Lattice lm = fit_match_lattice(v, 6);
    for (int a = 0; a < 3; ++a) EXPECT_GT(lm.extent[a], 0.0f);
    expect_strictly_inside(lm, v);

    Lattice lf = fit_lattice(v, Frame{}, glm::ivec3(2, 2, 1));
    EXPECT_GT(lf.extent.z, 0.0f);
    expect_strictly_inside(lf, v);
}

TEST(Fit, InterleavedStrideGivesSameLattice) {
    Mesh m = make_matchstick(300);
    // Interleave position + normal + 2 pad floats: stride 32 bytes.
    std::vector<float> buf(m.positions.size() * 8, -777.0f);
    for (std::size_t v = 0; v < m.positions.size(); ++v)
        for (int a = 0; a < 3; ++a) buf[8 * v + a] = m.positions[v][a];
    MeshView iv;
    iv.positions = buf.data();
    iv.vertex_count = m.positions.size();
    iv.position_stride = 32;
    iv.indices = m.indices.data();
    iv.index_count = m.indices.size();
    ASSERT_NO_THROW(validate_mesh(iv));
    Lattice a = fit_match_lattice(m.view(), 10), b = fit_match_lattice(iv, 10);
    EXPECT_TRUE(bit_equal(a.extent, b.extent));
    EXPECT_TRUE(bit_equal(a.frame.origin, b.frame.origin));
}

// ---------------------------------------------------------------------------------------
// Procedural meshes (mesh.hpp contract)

TEST(ProceduralMesh, MatchstickIsClosedOutwardAndSized) {
    Mesh m = make_matchstick(2000);
    ASSERT_NO_THROW(validate_mesh(m.view()));
    EXPECT_GT(m.positions.size(), 1000u);
    EXPECT_LT(m.positions.size(), 4000u);
    expect_closed_consistent(m);
    glm::vec3 lo(INFINITY), hi(-INFINITY);
    for (auto p : m.positions) lo = glm::min(lo, p), hi = glm::max(hi, p);
    EXPECT_NEAR(hi.x - lo.x, 5.0f, 0.05f) << "match lies along x, 5 cm long";
    EXPECT_GE(hi.y - lo.y, 0.22f - 1e-4f);
    EXPECT_GE(hi.z - lo.z, 0.22f - 1e-4f);
    EXPECT_LT(hi.y - lo.y, 1.0f);
    double vol = signed_volume(m);
    EXPECT_GT(vol, 0.9 * 5.0 * 0.22 * 0.22) << "outward winding, ~box volume plus head";
    EXPECT_LT(vol, 2.0 * 5.0 * 0.22 * 0.22);
    if (!m.normals.empty()) {
        ASSERT_EQ(m.normals.size(), m.positions.size());
        for (auto n : m.normals) ASSERT_NEAR(glm::length(n), 1.0f, 1e-4f);
    }
}

TEST(ProceduralMesh, SheetIsClosedOutwardAndSized) {
    Mesh m = make_sheet(600);
    ASSERT_NO_THROW(validate_mesh(m.view()));
    EXPECT_GT(m.positions.size(), 300u);
    EXPECT_LT(m.positions.size(), 1200u);
    expect_closed_consistent(m);
    glm::vec3 lo(INFINITY), hi(-INFINITY);
    for (auto p : m.positions) lo = glm::min(lo, p), hi = glm::max(hi, p);
    EXPECT_NEAR(hi.x - lo.x, 8.0f, 1e-3f);
    EXPECT_NEAR(hi.y - lo.y, 6.0f, 1e-3f);
    EXPECT_NEAR(hi.z - lo.z, 0.02f, 1e-4f);
    double vol = signed_volume(m);
    EXPECT_NEAR(vol, 8.0 * 6.0 * 0.02, 0.02 * 8.0 * 6.0 * 0.02) << "outward winding";
}

TEST(ProceduralMesh, ComputeVertexNormalsOfBoxPointOutward) {
    Mesh m = make_box(glm::vec3(-1.0f), glm::vec3(1.0f));
    compute_vertex_normals(m);
    ASSERT_EQ(m.normals.size(), m.positions.size());
    for (std::size_t v = 0; v < m.positions.size(); ++v) {
        EXPECT_NEAR(glm::length(m.normals[v]), 1.0f, 1e-5f);
        EXPECT_GT(glm::dot(m.normals[v], m.positions[v]), 0.0f);
    }
}

// ---------------------------------------------------------------------------------------
// validate_mesh: bad meshes throw simffd::Error naming the offending index

namespace {
struct OwnedMesh {
    Mesh m;
    MeshView v;
    explicit OwnedMesh(std::size_t n = 600) : m(make_sheet(n)) { v = m.view(); }
};
}  // namespace

TEST(ValidateMesh, AcceptsProceduralMeshes) {
    EXPECT_NO_THROW(validate_mesh(make_matchstick(200).view()));
    EXPECT_NO_THROW(validate_mesh(make_sheet(100).view()));
}

TEST(ValidateMesh, RejectsEmptyAndNull) {
    OwnedMesh o;
    MeshView v = o.v;
    v.vertex_count = 0;
    error_message([&] { validate_mesh(v); });
    v = o.v;
    v.index_count = 0;
    error_message([&] { validate_mesh(v); });
    v = o.v;
    v.positions = nullptr;
    error_message([&] { validate_mesh(v); });
    v = o.v;
    v.indices = nullptr;
    error_message([&] { validate_mesh(v); });
    error_message([&] { validate_mesh(MeshView{}); });
}

TEST(ValidateMesh, RejectsIndexOutOfRangeNamingIt) {
    OwnedMesh o;
    std::vector<std::uint32_t> idx = o.m.indices;
    ASSERT_GT(idx.size(), 200u);
    const std::size_t bad_pos = 157;  // position in the index buffer (triangle 52, corner 1)
    const std::uint32_t bad_value = std::uint32_t(o.m.positions.size()) + 4321u;
    idx[bad_pos] = bad_value;
    idx[bad_pos + 40] = bad_value + 1;  // a later one must not be the one reported
    MeshView v = o.v;
    v.indices = idx.data();
    std::string msg = error_message([&] { validate_mesh(v); });
    // "names the first offending index": accept the index-buffer position, the triangle
    // number or the bad value, but it must be the first offender's.
    EXPECT_TRUE(contains_number(msg, long(bad_pos)) || contains_number(msg, long(bad_pos / 3)) ||
                contains_number(msg, long(bad_value)))
        << msg;
    EXPECT_FALSE(contains_number(msg, long(bad_pos + 40)) || contains_number(msg, long(bad_value + 1)))
        << "reported a later offender: " << msg;

    // Exactly vertex_count is out of range too (off-by-one).
    idx = o.m.indices;
    idx[bad_pos] = std::uint32_t(o.m.positions.size());
    v.indices = idx.data();
    error_message([&] { validate_mesh(v); });
}

TEST(ValidateMesh, RejectsNonFinitePositionNamingVertex) {
    OwnedMesh o;
    const float bads[] = {std::numeric_limits<float>::quiet_NaN(),
                          std::numeric_limits<float>::infinity(),
                          -std::numeric_limits<float>::infinity()};
    for (float bad : bads) {
        Mesh m = o.m;
        const std::size_t bad_vertex = 213;
        ASSERT_LT(bad_vertex, m.positions.size());
        m.positions[bad_vertex].y = bad;
        std::string msg = error_message([&] { validate_mesh(m.view()); });
        EXPECT_TRUE(contains_number(msg, long(bad_vertex))) << msg;
    }
}

TEST(ValidateMesh, RejectsNonFiniteNormalNamingVertex) {
    Mesh m = make_sheet(600);
    compute_vertex_normals(m);
    const std::size_t bad_vertex = 101;
    m.normals[bad_vertex].z = std::numeric_limits<float>::quiet_NaN();
    std::string msg = error_message([&] { validate_mesh(m.view()); });
    EXPECT_TRUE(contains_number(msg, long(bad_vertex))) << msg;
}

TEST(ValidateMesh, RejectsBadStridesAndIndexCount) {
    OwnedMesh o;
    MeshView v = o.v;
    v.position_stride = 8;  // fewer than 3 floats
    error_message([&] { validate_mesh(v); });
    v.position_stride = 0;
    error_message([&] { validate_mesh(v); });
    v.position_stride = 14;  // not a multiple of 4
    error_message([&] { validate_mesh(v); });

    Mesh mn = o.m;
    compute_vertex_normals(mn);
    v = mn.view();
    ASSERT_NO_THROW(validate_mesh(v));
    v.normal_stride = 4;
    error_message([&] { validate_mesh(v); });

    v = o.v;
    v.index_count -= 1;  // not a multiple of 3
    error_message([&] { validate_mesh(v); });
}

TEST(ValidateMesh, RejectsAllDegenerateTriangles) {
    Mesh m = make_mesh({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {0, 0, 0}},
                       {0, 1, 2, 0, 3, 1, 1, 1, 2});
    error_message([&] { validate_mesh(m.view()); });
    // One good triangle among degenerate ones is enough.
    m.positions.push_back({0, 1, 0});
    m.indices.insert(m.indices.end(), {0, 1, 4});
    EXPECT_NO_THROW(validate_mesh(m.view()));
}

// ---------------------------------------------------------------------------------------
// validate_lattice

TEST(ValidateLattice, AcceptsFittedAndRejectsBad) {
    Rng rng(3);
    Lattice good = random_lattice(rng);
    EXPECT_NO_THROW(validate_lattice(good));
    EXPECT_NO_THROW(validate_lattice(fit_match_lattice(make_matchstick(200).view(), 20)));

    Lattice l = good;
    l.frame.x *= 1.5f;  // not unit
    error_message([&] { validate_lattice(l); });
    l = good;
    l.frame.y = glm::normalize(l.frame.y + 0.3f * l.frame.x);  // not orthogonal
    error_message([&] { validate_lattice(l); });
    l = good;
    l.frame.z = -l.frame.z;  // left-handed
    error_message([&] { validate_lattice(l); });
    l = good;
    l.extent.y = 0.0f;
    error_message([&] { validate_lattice(l); });
    l = good;
    l.extent.z = -1.0f;
    error_message([&] { validate_lattice(l); });
    l = good;
    l.extent.x = std::numeric_limits<float>::infinity();
    error_message([&] { validate_lattice(l); });
    l = good;
    l.cells.x = 0;
    error_message([&] { validate_lattice(l); });
    l = good;
    l.cells.y = kMaxCellsPerAxis + 1;
    error_message([&] { validate_lattice(l); });
    l = good;
    l.cells = glm::ivec3(kMaxCellsPerAxis, kMaxCellsPerAxis, 2);  // > kMaxCells in total
    error_message([&] { validate_lattice(l); });
    l = good;
    l.cells = glm::ivec3(kMaxCellsPerAxis, 1, 1);
    EXPECT_NO_THROW(validate_lattice(l));
}

// A non-finite origin is not an orthonormal frame anywhere; it would turn every deformed
// point into NaN downstream. (Header: "Throws unless the frame is orthonormal ...".)
TEST(ValidateLattice, RejectsNonFiniteOrigin) {
    Lattice l = make_lattice(Frame{}, glm::vec3(1.0f), glm::ivec3(2));
    l.frame.origin.x = std::numeric_limits<float>::quiet_NaN();
    error_message([&] { validate_lattice(l); });
    l.frame.origin.x = std::numeric_limits<float>::infinity();
    error_message([&] { validate_lattice(l); });
}
