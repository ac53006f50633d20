// The tetrahedral FFD (docs/design.md §2): identity, affine reproduction (points, far-outside
// points, normals), C0 continuity across cell faces of both parities, the 5-tet tiling,
// point location, inverted-tet counting, and the apply stage (strides, object_to_world,
// binding, thread-count independence).
//
// Tolerances, relative to the object size S (lattice extent diagonal): positions 1e-5·S
// inside the lattice (a handful of float operations on ~S-sized values); far outside
// points 1e-5·(S + |p|) scaled by the extrapolation factor; unit normals 1e-4 absolute
// (cofactor of float edge matrices); volumes 1e-4 relative.
#include <algorithm>
#include <array>
#include <cmath>
#include <set>

#include <simffd/detail/shared_math.hpp>

#include "test_util.hpp"

using namespace simffd;
using namespace simffd_test;

namespace {

glm::vec3 cof_times(const glm::mat3& A, glm::vec3 n) {
    return glm::determinant(A) * glm::transpose(glm::inverse(A)) * n;
}

// Spec table (docs/design.md §2) as cube-corner sets.
const std::array<std::array<int, 4>, 5> kEvenTets = {{{0, 1, 2, 4}, {3, 1, 2, 7}, {5, 1, 4, 7},
                                                      {6, 2, 4, 7}, {1, 2, 4, 7}}};

std::uint32_t corner_vertex(const Lattice& l, glm::ivec3 cell, int corner) {
    return l.vertex_index(cell.x + (corner & 1), cell.y + ((corner >> 1) & 1),
                          cell.z + ((corner >> 2) & 1));
}

double signed_vol(glm::vec3 a, glm::vec3 b, glm::vec3 c, glm::vec3 d) {
    glm::dvec3 e1 = glm::dvec3(b) - glm::dvec3(a), e2 = glm::dvec3(c) - glm::dvec3(a),
               e3 = glm::dvec3(d) - glm::dvec3(a);
    return glm::dot(e1, glm::cross(e2, e3)) / 6.0;
}

std::vector<glm::vec3> perturbed(const Lattice& l, Rng& rng, float amount_cells) {
    auto p = l.rest_vertices();
    glm::vec3 h = l.cell_size();
    float s = amount_cells * std::min({h.x, h.y, h.z});
    for (auto& v : p) v += rng.vec(-s, s);
    return p;
}

}  // namespace

// ---------------------------------------------------------------------------------------

TEST(Tets, TetVerticesMatchSpecTableForBothParities) {
    Lattice l = make_lattice(Frame{}, glm::vec3(3, 2, 2), glm::ivec3(3, 2, 2));
    for (int k = 0; k < 2; ++k)
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 3; ++i) {
                glm::ivec3 cell(i, j, k);
                int parity = (i + j + k) & 1;
                std::set<std::uint32_t> all;
                for (int t = 0; t < kTetsPerCell; ++t) {
                    glm::uvec4 tv = tet_vertices(l, cell, t);
                    std::set<std::uint32_t> got{tv.x, tv.y, tv.z, tv.w};
                    std::set<std::uint32_t> want;
                    for (int c : kEvenTets[t]) want.insert(corner_vertex(l, cell, parity ? (c ^ 1) : c));
                    EXPECT_EQ(got, want) << "cell " << i << j << k << " tet " << t;
                    all.insert(got.begin(), got.end());
                }
                EXPECT_EQ(all.size(), 8u) << "the 5 tets must use all 8 corners";
            }
}

TEST(Tets, UndeformedLatticeIsIdentityForRandomPoints) {
    Rng rng(10);
    for (int trial = 0; trial < 20; ++trial) {
        Lattice l = random_lattice(rng);
        auto rest = l.rest_vertices();
        const float S = lattice_size(l) + glm::length(l.frame.origin);
        for (int n = 0; n < 200; ++n) {
            glm::vec3 g(rng.uni(0, float(l.cells.x)), rng.uni(0, float(l.cells.y)),
                        rng.uni(0, float(l.cells.z)));
            glm::vec3 p = grid_to_rest(l, g);
            glm::vec3 q = deform_point(l, rest, p);
            ASSERT_LE(glm::length(q - p), 1e-5f * S) << "trial " << trial;
            glm::vec3 nrm = rng.unit();
            glm::vec3 dn = deform_normal(l, rest, p, nrm);
            ASSERT_LE(glm::length(dn - nrm), 1e-4f);
        }
    }
}

TEST(Tets, UndeformedLatticeIsIdentityOnProceduralMeshes) {
    for (int which = 0; which < 2; ++which) {
        Mesh m = which == 0 ? make_matchstick(3000) : make_sheet(2000);
        compute_vertex_normals(m);
        Lattice l = which == 0 ? fit_match_lattice(m.view(), 20) : fit_sheet_lattice(m.view(), 16, 12);
        auto rest = l.rest_vertices();
        std::vector<glm::vec3> pos(m.positions.size()), nrm(m.positions.size());
        VertexOutput out{&pos[0].x, sizeof(glm::vec3), &nrm[0].x, sizeof(glm::vec3)};
        apply_deformation(l, rest, m.view(), out, glm::mat4(1.0f), 1);
        const float S = bbox_diag(m.positions);
        EXPECT_LE(max_dist(pos, m.positions), 1e-5f * S) << (which ? "sheet" : "match");
        EXPECT_LE(max_dist(nrm, m.normals), 1e-4f) << (which ? "sheet" : "match");
    }
}

TEST(Tets, AffineLatticeMovesPointsAndNormalsAffinely) {
    Rng rng(11);
    for (int trial = 0; trial < 20; ++trial) {
        Lattice l = random_lattice(rng);
        Affine A = random_affine(rng);
        auto rest = l.rest_vertices();
        auto def = map_points(rest, A);
        const float S = lattice_size(l) + glm::length(l.frame.origin) + glm::length(A.t);
        for (int n = 0; n < 200; ++n) {
            glm::vec3 g(rng.uni(0, float(l.cells.x)), rng.uni(0, float(l.cells.y)),
                        rng.uni(0, float(l.cells.z)));
            glm::vec3 p = grid_to_rest(l, g);
            ASSERT_LE(glm::length(deform_point(l, def, p) - A(p)), 2e-5f * S) << "trial " << trial;
            glm::vec3 nrm = rng.unit();
            glm::vec3 want = glm::normalize(cof_times(A.A, nrm));
            glm::vec3 got = deform_normal(l, def, p, nrm);
            ASSERT_LE(glm::length(got - want), 1e-4f) << "trial " << trial;
        }
    }
}

TEST(Tets, FarOutsidePointsExtrapolateAffinely) {
    Rng rng(12);
    for (int trial = 0; trial < 20; ++trial) {
        Lattice l = random_lattice(rng);
        Affine A = random_affine(rng);
        auto def = map_points(l.rest_vertices(), A);
        for (int n = 0; n < 100; ++n) {
            // Grid coordinates from −3n to +4n on each axis: mostly outside.
            glm::vec3 g;
            for (int a = 0; a < 3; ++a) g[a] = rng.uni(-3.0f, 4.0f) * float(l.cells[a]);
            glm::vec3 p = grid_to_rest(l, g);
            float S = lattice_size(l) + glm::length(p) + glm::length(l.frame.origin) + glm::length(A.t);
            ASSERT_LE(glm::length(deform_point(l, def, p) - A(p)), 1e-4f * S)
                << "trial " << trial << " grid " << g.x << "," << g.y << "," << g.z;
        }
    }
}

TEST(Tets, SharedFacesMapIdenticallyFromBothCells) {
    // Random deformation; points on faces shared by an even and an odd cell, nudged ±1e-6
    // grid units into either cell. A continuous map gives differences of order
    // |F|·2e-6 cells; a parity mismatch would give ~the perturbation size (0.25 cell).
    Rng rng(13);
    std::size_t crossed = 0, total = 0;
    for (int trial = 0; trial < 10; ++trial) {
        Frame f = random_frame(rng, 0.0f);
        Lattice l = make_lattice(f, glm::vec3(rng.uni(1, 3), rng.uni(1, 3), rng.uni(1, 3)),
                                 glm::ivec3(3, 3, 3));
        auto def = perturbed(l, rng, 0.25f);
        const float S = lattice_size(l);
        for (int axis = 0; axis < 3; ++axis)
            for (int n = 0; n < 100; ++n) {
                glm::vec3 g(rng.uni(0, 3), rng.uni(0, 3), rng.uni(0, 3));
                g[axis] = float(rng.uint_in(1, 2));  // an interior face plane
                glm::vec3 ga = g, gb = g;
                ga[axis] -= 1e-6f;
                gb[axis] += 1e-6f;
                glm::vec3 pa = grid_to_rest(l, ga), pb = grid_to_rest(l, gb);
                PointLocation la = locate_point(l, pa), lb = locate_point(l, pb);
                ++total;
                if (la.cell != lb.cell) ++crossed;
                glm::vec3 qa = deform_point(l, def, pa), qb = deform_point(l, def, pb);
                ASSERT_LE(glm::length(qa - qb), 2e-5f * S)
                    << "axis " << axis << " cells " << la.cell.x << la.cell.y << la.cell.z << " vs "
                    << lb.cell.x << lb.cell.y << lb.cell.z;
            }
    }
    // The nudge must actually have put the two points in different cells most of the time.
    EXPECT_GT(crossed, total * 3 / 4) << crossed << " of " << total;
}

TEST(Tets, SharedFacesExactFromBothCellsViaSharedMath) {
    // The same property evaluated exactly on the face: cell A with local coordinate 1 and
    // cell B with local 0 along the face normal, through simffd_pick_tet of each parity.
    Rng rng(14);
    Lattice l = make_lattice(Frame{}, glm::vec3(3), glm::ivec3(3, 3, 3));
    for (int trial = 0; trial < 10; ++trial) {
        auto def = perturbed(l, rng, 0.3f);
        auto eval = [&](glm::ivec3 cell, glm::vec3 local) {
            int parity = (cell.x + cell.y + cell.z) & 1;
            shared::TetPick t = shared::simffd_pick_tet(local, parity);
            glm::vec3 s(0.0f);
            for (int c = 0; c < 4; ++c) s += t.weights[c] * def[corner_vertex(l, cell, t.corners[c])];
            return s;
        };
        for (int axis = 0; axis < 3; ++axis)
            for (int n = 0; n < 200; ++n) {
                glm::ivec3 ca(rng.uint_in(0, 2), rng.uint_in(0, 2), rng.uint_in(0, 2));
                ca[axis] = rng.uint_in(0, 1);
                glm::ivec3 cb = ca;
                cb[axis] += 1;
                glm::vec3 la(rng.uni(), rng.uni(), rng.uni()), lb = la;
                la[axis] = 1.0f;
                lb[axis] = 0.0f;
                ASSERT_LE(glm::length(eval(ca, la) - eval(cb, lb)), 1e-5f * lattice_size(l))
                    << "axis " << axis;
            }
    }
}

TEST(Tets, FiveTetsTileEachCell) {
    Rng rng(15);
    for (int trial = 0; trial < 10; ++trial) {
        Lattice l = random_lattice(rng);
        auto rest = l.rest_vertices();
        auto vol = tet_volumes(l, rest);
        ASSERT_EQ(vol.size(), kTetsPerCell * l.cell_count());
        glm::vec3 h = l.cell_size();
        const double cell_vol = double(h.x) * h.y * h.z;
        for (std::size_t c = 0; c < l.cell_count(); ++c) {
            double sum = 0.0;
            for (int t = 0; t < kTetsPerCell; ++t) {
                float v = vol[kTetsPerCell * c + t];
                EXPECT_GT(v, 0.0f);
                sum += v;
                // Corner tets are 1/6 of the cell, the central one 1/3.
                EXPECT_NEAR(v, (t == 4 ? 1.0 / 3.0 : 1.0 / 6.0) * cell_vol, 1e-4 * cell_vol);
            }
            EXPECT_NEAR(sum, cell_vol, 1e-4 * cell_vol);
        }
    }
}

TEST(Tets, TetVolumesAreCellMajorAndScaleByDetUnderAffine) {
    Rng rng(16);
    for (int trial = 0; trial < 10; ++trial) {
        Lattice l = random_lattice(rng);
        auto rest = l.rest_vertices();
        Affine A = random_affine(rng);
        auto def = map_points(rest, A);
        auto vr = tet_volumes(l, rest), vd = tet_volumes(l, def);
        double det = glm::determinant(A.A);
        auto pert = perturbed(l, rng, 0.2f);
        auto vp = tet_volumes(l, pert);
        for (int k = 0; k < l.cells.z; ++k)
            for (int j = 0; j < l.cells.y; ++j)
                for (int i = 0; i < l.cells.x; ++i) {
                    std::size_t c = l.cell_index(i, j, k);
                    for (int t = 0; t < kTetsPerCell; ++t) {
                        std::size_t e = kTetsPerCell * c + t;
                        EXPECT_NEAR(vd[e], det * vr[e], 1e-4 * std::abs(det * vr[e]));
                        // Cell-major layout: entry e is tet t of cell c, oriented so that the
                        // rest volume is positive.
                        glm::uvec4 tv = tet_vertices(l, {i, j, k}, t);
                        double sr = signed_vol(rest[tv.x], rest[tv.y], rest[tv.z], rest[tv.w]);
                        double sp = signed_vol(pert[tv.x], pert[tv.y], pert[tv.z], pert[tv.w]);
                        double want = sr > 0 ? sp : -sp;
                        EXPECT_NEAR(vp[e], want, 1e-4 * std::abs(sr)) << "cell " << c << " tet " << t;
                    }
                }
    }
}

TEST(Tets, LocatePointInsideCell) {
    Rng rng(17);
    for (int trial = 0; trial < 10; ++trial) {
        Lattice l = random_lattice(rng);
        auto rest = l.rest_vertices();
        const float S = lattice_size(l) + glm::length(l.frame.origin);
        for (int n = 0; n < 300; ++n) {
            glm::ivec3 cell(rng.uint_in(0, l.cells.x - 1), rng.uint_in(0, l.cells.y - 1),
                            rng.uint_in(0, l.cells.z - 1));
            // Stay 1e-3 away from the cell's faces so the cell is unambiguous.
            glm::vec3 g = glm::vec3(cell) + glm::vec3(rng.uni(1e-3f, 1 - 1e-3f),
                                                      rng.uni(1e-3f, 1 - 1e-3f),
                                                      rng.uni(1e-3f, 1 - 1e-3f));
            glm::vec3 p = grid_to_rest(l, g);
            PointLocation loc = locate_point(l, p);
            ASSERT_EQ(loc.cell, cell);
            ASSERT_GE(loc.tet, 0);
            ASSERT_LT(loc.tet, kTetsPerCell);
            glm::uvec4 tv = tet_vertices(l, cell, loc.tet);
            EXPECT_EQ(loc.vertices, tv);
            const float eps = 1e-5f;
            float sum = 0.0f;
            glm::vec3 q(0.0f);
            for (int c = 0; c < 4; ++c) {
                EXPECT_GE(loc.weights[c], -eps);
                EXPECT_LE(loc.weights[c], 1.0f + eps);
                sum += loc.weights[c];
                q += loc.weights[c] * rest[loc.vertices[c]];
            }
            EXPECT_NEAR(sum, 1.0f, 1e-5f);
            EXPECT_LE(glm::length(q - p), 1e-5f * S);
        }
    }
}

TEST(Tets, LocatePointOutsideClampsCellAndExtrapolates) {
    Rng rng(18);
    Lattice l = random_lattice(rng);
    auto rest = l.rest_vertices();
    for (int n = 0; n < 300; ++n) {
        glm::vec3 g;
        for (int a = 0; a < 3; ++a) g[a] = rng.uni(-2.0f, 3.0f) * float(l.cells[a]);
        glm::vec3 p = grid_to_rest(l, g);
        PointLocation loc = locate_point(l, p);
        for (int a = 0; a < 3; ++a) {
            ASSERT_GE(loc.cell[a], 0);
            ASSERT_LT(loc.cell[a], l.cells[a]);
            int want = std::clamp(int(std::floor(g[a])), 0, l.cells[a] - 1);
            // Away from cell boundaries the clamped cell is unambiguous.
            if (std::abs(g[a] - std::round(g[a])) > 1e-3f) {
                EXPECT_EQ(loc.cell[a], want);
            }
        }
        EXPECT_EQ(loc.vertices, tet_vertices(l, loc.cell, loc.tet));
        float sum = loc.weights.x + loc.weights.y + loc.weights.z + loc.weights.w;
        EXPECT_NEAR(sum, 1.0f, 1e-4f);
        glm::vec3 q(0.0f);
        for (int c = 0; c < 4; ++c) q += loc.weights[c] * rest[loc.vertices[c]];
        EXPECT_LE(glm::length(q - p), 1e-4f * (lattice_size(l) + glm::length(p)));
    }
}

TEST(Tets, InvertedTetsAreCounted) {
    Lattice l = make_lattice(Frame{}, glm::vec3(2, 2, 2), glm::ivec3(2, 2, 2));
    auto rest = l.rest_vertices();
    EXPECT_EQ(count_inverted_tets(l, rest), 0u);

    Rng rng(19);
    Affine A = random_affine(rng);
    EXPECT_EQ(count_inverted_tets(l, map_points(rest, A)), 0u);

    // Flip vertex (0,0,0) through its cell: to grid (1.4,1.4,1.4), beyond the cell's
    // opposite corner.
    auto flipped = rest;
    flipped[l.vertex_index(0, 0, 0)] = grid_to_rest(l, glm::vec3(1.4f));
    EXPECT_GT(count_inverted_tets(l, flipped), 0u);
    // An interior vertex pushed through a neighbour cell.
    auto flipped2 = rest;
    flipped2[l.vertex_index(1, 1, 1)] = grid_to_rest(l, glm::vec3(1.0f, 1.0f, 2.6f));
    EXPECT_GT(count_inverted_tets(l, flipped2), 0u);

    // A mirror inverts every tet; a flattened lattice has det F = 0 everywhere: counted.
    auto mirrored = rest;
    for (auto& p : mirrored) p.x = -p.x;
    EXPECT_EQ(count_inverted_tets(l, mirrored), kTetsPerCell * l.cell_count());
    auto flat = rest;
    for (auto& p : flat) p.z = 0.0f;
    EXPECT_EQ(count_inverted_tets(l, flat), kTetsPerCell * l.cell_count());
}

// ---------------------------------------------------------------------------------------
// The apply stage

TEST(Apply, StridedOutputAndObjectToWorld) {
    Mesh m = make_matchstick(800);
    compute_vertex_normals(m);
    Lattice l = fit_match_lattice(m.view(), 10);
    Rng rng(20);
    auto def = perturbed(l, rng, 0.1f);

    // Reference: deform_point / deform_normal per vertex, then the object transform.
    glm::mat4 M(1.0f);
    M = glm::translate(M, glm::vec3(1.0f, -2.0f, 0.5f));
    M = glm::rotate(M, 0.7f, glm::normalize(glm::vec3(1, 2, 3)));
    M = glm::scale(M, glm::vec3(1.5f, 0.5f, 2.0f));
    glm::mat3 Nm = glm::transpose(glm::inverse(glm::mat3(M)));

    const std::size_t n = m.positions.size();
    const float sentinel = -12345.0f;
    std::vector<float> pbuf(n * 5, sentinel), nbuf(n * 4, sentinel);
    VertexOutput out{pbuf.data(), 5 * sizeof(float), nbuf.data(), 4 * sizeof(float)};
    apply_deformation(l, def, m.view(), out, M, 1);

    const float S = bbox_diag(m.positions) * 2.0f + 3.0f;  // world-space size
    for (std::size_t v = 0; v < n; ++v) {
        glm::vec3 q = deform_point(l, def, m.positions[v]);
        glm::vec3 wp = glm::vec3(M * glm::vec4(q, 1.0f));
        glm::vec3 dn = deform_normal(l, def, m.positions[v], m.normals[v]);
        glm::vec3 wn = glm::normalize(Nm * dn);
        glm::vec3 gp(pbuf[5 * v], pbuf[5 * v + 1], pbuf[5 * v + 2]);
        glm::vec3 gn(nbuf[4 * v], nbuf[4 * v + 1], nbuf[4 * v + 2]);
        ASSERT_LE(glm::length(gp - wp), 1e-5f * S) << "vertex " << v;
        ASSERT_LE(glm::length(gn - wn), 1e-4f) << "vertex " << v;
        ASSERT_EQ(pbuf[5 * v + 3], sentinel) << "wrote past 3 floats";
        ASSERT_EQ(pbuf[5 * v + 4], sentinel);
        ASSERT_EQ(nbuf[4 * v + 3], sentinel);
    }

    // Null normal output: positions identical, nothing else needed.
    std::vector<float> pbuf2(n * 5, sentinel);
    VertexOutput out2{pbuf2.data(), 5 * sizeof(float), nullptr, 12};
    apply_deformation(l, def, m.view(), out2, M, 1);
    EXPECT_TRUE(bit_equal_vec(pbuf, pbuf2));
}

TEST(Apply, ResultIndependentOfThreadCount) {
    Mesh m = make_matchstick(20000);  // > 2 × 4096 vertices, so 2 threads really split
    compute_vertex_normals(m);
    Lattice l = fit_match_lattice(m.view(), 20);
    Rng rng(21);
    auto def = perturbed(l, rng, 0.2f);
    const std::size_t n = m.positions.size();
    ASSERT_GT(n, 8192u);
    std::vector<std::vector<glm::vec3>> P, N;
    for (int threads : {1, 2, 3, 0}) {
        std::vector<glm::vec3> p(n), q(n);
        apply_deformation(l, def, m.view(), {&p[0].x, 12, &q[0].x, 12}, glm::mat4(1.0f), threads);
        P.push_back(p);
        N.push_back(q);
    }
    for (std::size_t t = 1; t < P.size(); ++t) {
        EXPECT_TRUE(bit_equal_vec(P[0], P[t])) << "positions differ, run " << t;
        EXPECT_TRUE(bit_equal_vec(N[0], N[t])) << "normals differ, run " << t;
    }
}

TEST(Apply, BoundMatchesUnbound) {
    Mesh m = make_sheet(3000);
    compute_vertex_normals(m);
    Lattice l = fit_sheet_lattice(m.view(), 12, 9);
    Rng rng(22);
    auto def = perturbed(l, rng, 0.2f);
    VertexBinding b = bind_vertices(l, m.view());
    const std::size_t n = m.positions.size();
    ASSERT_EQ(b.vertices.size(), n);
    ASSERT_EQ(b.weights.size(), n);
    ASSERT_EQ(b.tets.size(), n);
    ASSERT_EQ(b.cells.size(), n);
    for (std::size_t v = 0; v < n; ++v) {
        PointLocation loc = locate_point(l, m.positions[v]);
        ASSERT_EQ(b.vertices[v], loc.vertices);
        ASSERT_EQ(int(b.tets[v]), loc.tet);
        ASSERT_EQ(b.cells[v], l.cell_index(loc.cell.x, loc.cell.y, loc.cell.z));
        ASSERT_LE(glm::length(b.weights[v] - loc.weights), 1e-6f);
    }
    std::vector<glm::vec3> p1(n), n1(n), p2(n), n2(n);
    apply_deformation(l, def, m.view(), {&p1[0].x, 12, &n1[0].x, 12}, glm::mat4(1.0f), 1);
    apply_deformation_bound(l, b, def, m.view(), {&p2[0].x, 12, &n2[0].x, 12}, 2);
    EXPECT_LE(max_dist(p1, p2), 1e-6f * bbox_diag(m.positions));
    EXPECT_LE(max_dist(n1, n2), 1e-5f);
}
