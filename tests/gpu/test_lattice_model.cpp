// Model::lattice on the Vulkan backend (issue 14.5): the caller's lattice, the same apply
// and normals stages as the CPU, no fields; tolerances as tests/gpu/test_parity.cpp.
#include <cmath>

#include <glm/gtc/matrix_transform.hpp>

#include "gpu_test_support.hpp"

namespace simffd::gpu_test {
namespace {

class LatticeModelTest : public GpuTest {};

// A smooth, clearly non-affine lattice: a twist about the lattice's z axis plus a bend.
std::vector<glm::vec3> twisted(const Binding& b) {
    const Lattice& l = b.lattice;
    const glm::vec3 centre = l.frame.origin + 0.5f * l.extent;
    std::vector<glm::vec3> points = b.rest_lattice;
    for (glm::vec3& p : points) {
        const glm::vec3 d = p - centre;
        const float a = 0.8f * d.z / l.extent.z;
        p = centre + glm::vec3(std::cos(a) * d.x - std::sin(a) * d.y,
                               std::sin(a) * d.x + std::cos(a) * d.y, d.z) +
            glm::vec3(0.3f * d.z * d.z / l.extent.z, 0.0f, 0.0f);
    }
    return points;
}

TEST_F(LatticeModelTest, CpuAndGpuAgreeOnPositionsAndNormals) {
    const Mesh mesh = make_matchstick(4000);
    for (NormalMode normals : {NormalMode::smooth, NormalMode::tet}) {
        DeformerSettings s;
        s.model = Model::lattice;
        s.lattice_cells = {3, 2, 7};
        s.normals = normals;
        s.object_to_world = glm::scale(glm::rotate(glm::mat4(1.0f), 0.4f, glm::vec3(0, 1, 1)),
                                       glm::vec3(1.5f, 1.0f, 1.2f));
        CpuDeformer cpu(mesh.view(), s);
        vk::VulkanDeformer gpu(ctx_, mesh.view(), s);
        ASSERT_EQ(gpu.binding().rest_lattice, cpu.binding().rest_lattice);
        const std::vector<glm::vec3> points = twisted(cpu.binding());
        cpu.set_lattice(points);
        gpu.set_lattice(points);
        StageData g;
        for (int round = 0; round < 2; ++round) {  // after set_lattice, then after a step
            gpu.read_stages(g);
            const float size = object_size(cpu.binding());
            EXPECT_EQ(g.lattice_relaxed, points);
            expect_close("positions", g.positions, cpu.stages().positions, 1e-5f * size * 1.5f);
            std::vector<glm::vec3> expected = cpu.stages().normals;
            if (normals == NormalMode::smooth)  // from the GPU's own positions, as test_parity
                smooth_normals(cpu.binding().corners, g.positions, cpu.rest_mesh(), s.object_to_world,
                               expected);
            expect_close("normals", g.normals, expected, 1e-5f);
            // The deformation is visible: not the rest shape.
            const glm::vec3 rest_world(s.object_to_world * glm::vec4(cpu.rest_mesh().position(0), 1.0f));
            EXPECT_GT(glm::length(g.positions[0] - rest_world), 1e-3f * size);
            cpu.step({}, 1.0f / 30.0f);
            gpu.step({}, 1.0f / 30.0f);  // no fields: stats and apply only
        }
        EXPECT_NEAR(gpu.stats().max_stretch_after, cpu.stats().max_stretch_after,
                    1e-6f * cpu.stats().max_stretch_after);
        EXPECT_EQ(gpu.stats().inverted_tets, cpu.stats().inverted_tets);
        EXPECT_EQ(gpu.dispatch_shapes().average.dispatches, 0u);
        EXPECT_EQ(gpu.dispatch_shapes().deform.dispatches, 0u);
    }
}

TEST_F(LatticeModelTest, IdentityLatticeIsIdentityAndBadPointsAreErrors) {
    const Mesh mesh = make_sheet(2000);
    DeformerSettings s;
    s.model = Model::lattice;
    s.lattice_cells = {4, 3, 1};
    s.normals = NormalMode::tet;
    vk::VulkanDeformer gpu(ctx_, mesh.view(), s);
    std::vector<glm::vec3> points = gpu.binding().rest_lattice;
    gpu.set_lattice(points);
    StageData g;
    gpu.read_stages(g);
    const float size = object_size(gpu.binding());
    for (std::size_t v = 0; v < mesh.positions.size(); ++v)
        ASSERT_NEAR(glm::length(g.positions[v] - mesh.positions[v]), 0.0f, 1e-6f * size) << v;
    points.pop_back();
    EXPECT_THROW(gpu.set_lattice(points), Error);
    points.push_back(glm::vec3(0.0f, std::nanf(""), 0.0f));
    try {
        gpu.set_lattice(points);
        ADD_FAILURE() << "a NaN point was accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("point " + std::to_string(points.size() - 1)),
                  std::string::npos) << e.what();
    }
    // A simulated model has no caller's lattice.
    DeformerSettings match;
    vk::VulkanDeformer simulated(ctx_, make_matchstick(500).view(), match);
    EXPECT_THROW(simulated.set_lattice(simulated.binding().rest_lattice), Error);
}

}  // namespace
}  // namespace simffd::gpu_test
