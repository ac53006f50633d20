// Smooth normals (normals.hpp, docs/design.md §2): they follow the deformed surface, keep the side
// the caller's normals give, survive mirroring transforms, and do not depend on threads.
#include <algorithm>
#include <cmath>

#include "test_util.hpp"

using namespace simffd;
using namespace simffd_test;

namespace {

// A sheet crumpled by a hot top blob with random fold axes (cof(F) normals show stripes).
DeformerSettings crumple_settings(NormalMode mode) {
    DeformerSettings s;
    s.model = Model::sheet;
    s.sheet.cells_x = 12;
    s.sheet.cells_y = 10;
    s.sheet.alpha = 3e-3f;
    s.sheet.axis_policy = FoldAxisPolicy::random;
    s.normals = mode;
    return s;
}

std::vector<float> hot_blob(const Mesh& m) {
    std::vector<float> t(m.positions.size());
    for (std::size_t v = 0; v < t.size(); ++v) {
        const glm::vec3 p = m.positions[v];
        t[v] = 600.0f + (p.z > 0.0f ? 250.0f : -50.0f) * std::exp(-0.1f * ((p.x - 2.0f) * (p.x - 2.0f) + (p.y - 1.0f) * (p.y - 1.0f)));
    }
    return t;
}

StageData crumple(const Mesh& m, const DeformerSettings& s, int steps = 6) {
    CpuDeformer d(m.view(), s);
    const std::vector<float> t = hot_blob(m), r(m.positions.size(), 0.01f);
    for (int i = 0; i < steps; ++i) d.step({t.data(), r.data(), t.size()}, 0.5f);
    return d.stages();
}

// Degrees between each output normal and the deformed surface's own normal there,
// recomputed independently in double precision (area-weighted over the vertex's triangles).
std::vector<double> surface_angles(const Mesh& m, const StageData& st) {
    std::vector<glm::dvec3> ref(m.positions.size(), glm::dvec3(0.0));
    for (std::size_t t = 0; t < m.indices.size() / 3; ++t) {
        const glm::dvec3 a(st.positions[m.indices[3 * t]]), b(st.positions[m.indices[3 * t + 1]]),
            c(st.positions[m.indices[3 * t + 2]]);
        const glm::dvec3 n = glm::cross(b - a, c - a);
        for (int k = 0; k < 3; ++k) ref[m.indices[3 * t + k]] += n;
    }
    std::vector<double> deg;
    for (std::size_t v = 0; v < ref.size(); ++v) {
        const double c = glm::dot(glm::normalize(ref[v]), glm::dvec3(st.normals[v]));
        deg.push_back(std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / 3.14159265358979);
    }
    std::sort(deg.begin(), deg.end());
    return deg;
}

double percentile(const std::vector<double>& sorted, double q) {
    return sorted[std::size_t(q * double(sorted.size() - 1))];
}

}  // namespace

TEST(SmoothNormals, FollowTheDeformedSurfaceWhereTetNormalsStripe) {
    const Mesh m = make_sheet(6000);
    const std::vector<double> smooth = surface_angles(m, crumple(m, crumple_settings(NormalMode::smooth)));
    const std::vector<double> tet = surface_angles(m, crumple(m, crumple_settings(NormalMode::tet)));
    std::printf("angle to the surface normal, p99/max: smooth %.3f/%.3f deg, tet %.2f/%.2f deg\n",
                percentile(smooth, 0.99), smooth.back(), percentile(tet, 0.99), tet.back());
    EXPECT_LE(percentile(smooth, 0.99), 0.05);
    EXPECT_LE(smooth.back(), 0.5);
    EXPECT_GT(percentile(tet, 0.99), 2.0) << "the scenario must be crumpled enough to tell them apart";
}

TEST(SmoothNormals, TheCallersNormalsDecideTheSide) {
    const Mesh m = make_matchstick(3000);
    Mesh reversed = m;  // wound the other way, same normals
    for (std::size_t t = 0; t < reversed.indices.size(); t += 3) std::swap(reversed.indices[t + 1], reversed.indices[t + 2]);
    const DeformerSettings s;  // smooth normals; the rest shape (the binning reads the winding)
    const CpuDeformer a(m.view(), s), b(reversed.view(), s);
    EXPECT_TRUE(bit_equal_vec(a.stages().normals, b.stages().normals));
    for (std::size_t v = 0; v < m.positions.size(); ++v)
        ASSERT_GT(glm::dot(b.stages().normals[v], m.normals[v]), 0.5f) << "vertex " << v;
}

TEST(SmoothNormals, MirroringTransformKeepsThemOutside) {
    const Mesh m = make_matchstick(4000);
    DeformerSettings s;
    s.object_to_world = glm::scale(glm::mat4(1.0f), glm::vec3(-1.0f, 1.0f, 2.0f));
    CpuDeformer smooth(m.view(), s);
    s.normals = NormalMode::tet;
    CpuDeformer tet(m.view(), s);
    // At rest both are the rest normals mapped by the inverse transpose; smooth ones from the
    // (mirrored) triangles must point the same way.
    std::size_t against = 0;
    for (std::size_t v = 0; v < m.positions.size(); ++v)
        if (glm::dot(smooth.stages().normals[v], tet.stages().normals[v]) < 0.5f) ++against;
    EXPECT_EQ(against, 0u);
}

TEST(SmoothNormals, ThreadCountDoesNotChangeABit) {
    const Mesh m = make_sheet(20000);
    DeformerSettings s = crumple_settings(NormalMode::smooth);
    s.threads = 1;
    const StageData a = crumple(m, s, 3);
    s.threads = 2;
    const StageData b = crumple(m, s, 3);
    EXPECT_TRUE(bit_equal_vec(a.normals, b.normals));
}

TEST(SmoothNormals, VertexCornerTableListsEachCornerOnce) {
    const Mesh m = make_box(glm::vec3(0.0f), glm::vec3(1.0f, 2.0f, 3.0f));
    const VertexCorners c = build_vertex_corners(m.view());
    ASSERT_EQ(c.vertex_count(), m.positions.size());
    EXPECT_EQ(c.corners.size(), m.indices.size());
    for (std::size_t v = 0; v < c.vertex_count(); ++v) {
        std::size_t uses = 0;
        for (std::uint32_t i : m.indices) uses += i == v;
        EXPECT_EQ(c.offsets[v + 1] - c.offsets[v], uses) << "vertex " << v;
        for (std::uint32_t e = c.offsets[v]; e < c.offsets[v + 1]; ++e) {
            EXPECT_NE(c.corners[e].x, v);
            EXPECT_NE(c.corners[e].y, v);
        }
    }
}
