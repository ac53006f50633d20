// Model::lattice (issue 14.5): the caller's lattice applied to the mesh, no simulation.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "test_util.hpp"

namespace {

using namespace simffd;

DeformerSettings lattice_settings(glm::ivec3 cells, NormalMode normals = NormalMode::tet) {
    DeformerSettings s;
    s.model = Model::lattice;
    s.lattice_cells = cells;
    s.normals = normals;
    return s;
}

float size_of(const Binding& b) {
    return std::max({b.lattice.extent.x, b.lattice.extent.y, b.lattice.extent.z});
}

// The message of the Error `f` throws ("" and a test failure when it throws none).
template <class F>
std::string error_of(F&& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    ADD_FAILURE() << "no simffd::Error thrown";
    return "";
}

TEST(LatticeModel, FitsTheRequestedResolutionAxisAligned) {
    const Mesh mesh = make_matchstick(2000);
    CpuDeformer d(mesh.view(), lattice_settings({3, 2, 5}));
    const Lattice& l = d.binding().lattice;
    EXPECT_EQ(l.cells, glm::ivec3(3, 2, 5));
    EXPECT_EQ(l.frame.x, glm::vec3(1, 0, 0));
    EXPECT_EQ(l.frame.z, glm::vec3(0, 0, 1));
    EXPECT_EQ(d.binding().rest_lattice.size(), 4u * 3u * 6u);
    EXPECT_EQ(d.binding().faces.face_count(), 0u);  // nothing is averaged
}

TEST(LatticeModel, IdentityLatticeIsIdentity) {
    const Mesh mesh = make_matchstick(3000);
    CpuDeformer d(mesh.view(), lattice_settings({4, 3, 5}));
    d.set_lattice(d.binding().rest_lattice);
    const float tol = 1e-6f * size_of(d.binding());
    for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
        ASSERT_NEAR(glm::length(d.stages().positions[v] - mesh.positions[v]), 0.0f, tol) << "vertex " << v;
        ASSERT_NEAR(glm::length(d.stages().normals[v] - glm::normalize(mesh.normals[v])), 0.0f, 1e-5f)
            << "vertex " << v;
    }
    d.step({}, 1.0f / 30.0f);  // no fields needed
    EXPECT_NEAR(glm::length(d.stages().positions[7] - mesh.positions[7]), 0.0f, tol);
    EXPECT_EQ(d.stats().inverted_tets, 0u);
    EXPECT_NEAR(d.stats().max_stretch_after, 1.0f, 1e-6f);
}

TEST(LatticeModel, AffineLatticeReproducesTheAffineMap) {
    const Mesh mesh = make_sheet(3000);
    CpuDeformer d(mesh.view(), lattice_settings({5, 4, 2}));
    const glm::mat3 A(glm::vec3(1.2f, 0.3f, -0.1f), glm::vec3(-0.2f, 0.9f, 0.4f),
                      glm::vec3(0.1f, -0.3f, 1.4f));
    const glm::vec3 t(0.5f, -2.0f, 3.0f);
    std::vector<glm::vec3> points = d.binding().rest_lattice;
    for (glm::vec3& p : points) p = A * p + t;
    d.set_lattice(points);
    const glm::mat3 N = glm::transpose(glm::inverse(A));
    const float tol = 1e-5f * size_of(d.binding());
    for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
        const glm::vec3 want = A * mesh.positions[v] + t;
        ASSERT_NEAR(glm::length(d.stages().positions[v] - want), 0.0f, tol) << "vertex " << v;
        const glm::vec3 n = glm::normalize(N * mesh.normals[v]);
        ASSERT_NEAR(glm::length(d.stages().normals[v] - n), 0.0f, 1e-5f) << "vertex " << v;
    }
    // The step keeps the caller's lattice as given: no relaxation moves it.
    d.step({}, 0.1f);
    EXPECT_EQ(d.stages().lattice_relaxed, points);
    EXPECT_EQ(d.stats().max_stretch_before, d.stats().max_stretch_after);
    EXPECT_GT(d.stats().max_stretch_after, 1.0f);  // A stretches some springs
    d.reset();  // back to the rest lattice
    EXPECT_EQ(d.stages().lattice_relaxed, d.binding().rest_lattice);
}

TEST(LatticeModel, BadPointsAreErrorsNamingTheIndex) {
    const Mesh mesh = make_sheet(500);
    CpuDeformer d(mesh.view(), lattice_settings({2, 2, 1}));  // 18 points
    std::vector<glm::vec3> points = d.binding().rest_lattice;
    ASSERT_EQ(points.size(), 18u);
    std::string m = error_of([&] { d.set_lattice(std::span(points).first(17)); });
    EXPECT_NE(m.find("17 points"), std::string::npos) << m;
    EXPECT_NE(m.find("18"), std::string::npos) << m;
    points[11].y = std::nanf("");
    m = error_of([&] { d.set_lattice(points); });
    EXPECT_NE(m.find("point 11"), std::string::npos) << m;
    points[11].y = 0.0f;
    points[3].z = INFINITY;
    m = error_of([&] { d.set_lattice(points); });
    EXPECT_NE(m.find("point 3"), std::string::npos) << m;
    // A rejected lattice changes nothing.
    EXPECT_EQ(d.stages().lattice_relaxed, d.binding().rest_lattice);
}

TEST(LatticeModel, SimulatedModelsRejectSetLattice) {
    const Mesh mesh = make_matchstick(500);
    DeformerSettings s;
    s.model = Model::match;
    CpuDeformer d(mesh.view(), s);
    const std::string m = error_of([&] { d.set_lattice(d.binding().rest_lattice); });
    EXPECT_NE(m.find("match"), std::string::npos) << m;
}

TEST(LatticeModel, BadResolutionIsAnError) {
    const Mesh mesh = make_sheet(500);
    for (glm::ivec3 cells : {glm::ivec3(0, 1, 1), glm::ivec3(1, 1025, 1), glm::ivec3(1024, 1024, 2)})
        EXPECT_THROW(CpuDeformer(mesh.view(), lattice_settings(cells)), Error)
            << cells.x << " " << cells.y << " " << cells.z;
}

TEST(Models, UnknownModelIsAnErrorEverywhere) {
    const Mesh mesh = make_sheet(500);
    DeformerSettings s;
    s.model = static_cast<Model>(1000);
    EXPECT_THROW(validate_settings(s), Error);
    EXPECT_THROW(make_binding(mesh.view(), s), Error);
    EXPECT_THROW(CpuDeformer(mesh.view(), s), Error);
    EXPECT_THROW(model_definition(static_cast<Model>(-1)), Error);
    const Lattice l = fit_sheet_lattice(mesh.view(), 2, 2);
    EXPECT_THROW(proxy_face_count(l, static_cast<Model>(1000)), Error);
    EXPECT_THROW(bin_triangles(mesh.view(), l, static_cast<Model>(1000)), Error);
    // Every registered model is found under its own value.
    for (Model m : {Model::match, Model::sheet, Model::lattice, Model::metal}) EXPECT_EQ(model_definition(m).model, m);
}

}  // namespace
