// The library API's other edges: the Vulkan deformer's own inputs (output targets, device
// fields), inverse maps at any scale, procedural-mesh sizes, CPU thread counts.

#include "api_fixture.hpp"

namespace {

using namespace simffd;
using namespace simffd::robustness;

// ---- the Vulkan deformer's own inputs ----------------------------------------------------

struct Buffer {
    VkDevice device;
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    unsigned char* mapped = nullptr;
    Buffer(const vk::Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage) : device(ctx.device()) {
        VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
        info.size = size;
        info.usage = usage;
        if (vkCreateBuffer(device, &info, nullptr, &buffer) != VK_SUCCESS) throw Error("vkCreateBuffer");
        VkMemoryRequirements req;
        vkGetBufferMemoryRequirements(device, buffer, &req);
        VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        alloc.allocationSize = req.size;
        alloc.memoryTypeIndex = ctx.find_memory_type(
            req.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT);
        if (vkAllocateMemory(device, &alloc, nullptr, &memory) != VK_SUCCESS ||
            vkBindBufferMemory(device, buffer, memory, 0) != VK_SUCCESS ||
            vkMapMemory(device, memory, 0, VK_WHOLE_SIZE, 0, reinterpret_cast<void**>(&mapped)) != VK_SUCCESS)
            throw Error("buffer memory");
    }
    ~Buffer() {
        vkDestroyBuffer(device, buffer, nullptr);
        vkFreeMemory(device, memory, nullptr);
    }
};

using VulkanOnly = Api;

TEST_P(VulkanOnly, SetOutputRejectsSmallBuffersAndBadOffsetsAndKeepsTheOldTarget) {
    const Mesh m = test_mesh(Model::match);
    const std::size_t nv = m.positions.size();
    vk::VulkanDeformer d(ctx_, m.view(), settings_for(Model::match));
    const VkDeviceSize bytes = nv * 24 + 64;
    Buffer good(*ctx_, bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
    std::memset(good.mapped, 0xAB, bytes);
    // An offset that is a multiple of 4 but not of minStorageBufferOffsetAlignment.
    vk::VertexBufferTarget t;
    t.buffer = good.buffer;
    t.offset = 4;
    t.size = bytes - 4;
    ASSERT_NO_THROW(d.set_output(t));

    Buffer small(*ctx_, 256, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    vk::VertexBufferTarget bad = t;
    bad.buffer = small.buffer;
    bad.offset = 0;
    bad.size = 256;
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }),
                         "the buffer is too small: " + std::to_string(nv) + " vertices at stride 24 need " +
                             std::to_string((nv - 1) * 24 + 24) + " bytes"));
    bad = t;
    bad.size = (nv - 1) * 24 + 23;  // one byte short
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }), "too small"));
    bad = t;
    bad.offset = 2;
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }), "must be multiples of 4"));
    bad = t;
    bad.position_offset = 6;
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }), "must be multiples of 4"));
    bad = t;
    bad.stride = 8;
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }), "stride 8 must be >= 12"));
    bad = t;
    bad.stride = 26;
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }), "stride 26"));
    bad = t;
    bad.buffer = VK_NULL_HANDLE;
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }), "VK_NULL_HANDLE"));
    bad = t;
    bad.stride = 24;
    bad.normal_offset = 20;
    EXPECT_TRUE(contains(message_of([&] { d.set_output(bad); }), "normal_offset 20 + 12 bytes exceeds the stride 24"));

    // The accepted target is still the one written, exactly where it says.
    const Fields f = hot_top(m, FieldDomain::per_vertex);
    d.step(f.view(), 0.5f);
    StageData s;
    d.read_stages(s);
    EXPECT_EQ(good.mapped[0], 0xAB);
    EXPECT_EQ(good.mapped[3], 0xAB);
    for (std::size_t v = 0; v < nv; ++v) {
        float p[6];
        std::memcpy(p, good.mapped + 4 + v * 24, sizeof p);
        ASSERT_EQ(glm::vec3(p[0], p[1], p[2]), s.positions[v]) << "vertex " << v;
        ASSERT_EQ(glm::vec3(p[3], p[4], p[5]), s.normals[v]) << "vertex " << v;
    }
    EXPECT_EQ(good.mapped[4 + nv * 24], 0xAB);
}

TEST_P(VulkanOnly, DeviceFieldsRejectNullAndSmallBuffers) {
    const Mesh m = test_mesh(Model::match);
    const std::size_t nv = m.positions.size();
    vk::VulkanDeformer d(ctx_, m.view(), settings_for(Model::match));
    Buffer fields(*ctx_, 2 * nv * 4, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    vk::DeviceFields df;
    df.temperature = fields.buffer;
    EXPECT_TRUE(contains(message_of([&] { d.set_device_fields(df); }), "must both be given"));
    df.pyrolysis_rate = fields.buffer;
    df.pyrolysis_rate_offset = nv * 4;
    df.temperature_size = nv * 4 - 4;
    EXPECT_TRUE(contains(message_of([&] { d.set_device_fields(df); }),
                         "temperature holds " + std::to_string(nv * 4 - 4) + " bytes; " + std::to_string(nv * 4) +
                             " are needed"));
    df.temperature_size = VK_WHOLE_SIZE;
    df.pyrolysis_rate_offset = 6;
    EXPECT_TRUE(contains(message_of([&] { d.set_device_fields(df); }), "offsets must be multiples of 4"));
    // Host fields still work after the failed calls; record() without fields says so.
    vk::VulkanDeformer fresh(ctx_, m.view(), settings_for(Model::match));
    EXPECT_TRUE(contains(message_of([&] { ctx_->submit_and_wait([&](VkCommandBuffer c) { fresh.record(c, 0.1f); }); }),
                         "no fields"));
    EXPECT_TRUE(contains(message_of([&] { ctx_->submit_and_wait([&](VkCommandBuffer c) { fresh.record(c, kNaN); }); }),
                         "dt must be > 0 and finite"));
    EXPECT_NO_THROW(d.step(hot_top(m, FieldDomain::per_vertex).view(), 0.1f));
    EXPECT_NO_THROW(fresh.step(hot_top(m, FieldDomain::per_vertex).view(), 0.1f));
}

// ---- Inverse map (issue 16) ----------------------------------------------------------------

INSTANTIATE_TEST_SUITE_P(Backends, VulkanOnly, ::testing::Values(Backend::vulkan), backend_name);

// A lattice at 1e14 (coordinates as large as validate_mesh allows, give or take) or at
// 1e-12 maps like one at 1: every cell centre inside, back to itself to 1e-5 of the size.
// At 1e14 the float determinant of every tet overflowed, so every tet was "flat": nothing
// was inside and rest points came back off by the whole length; at 1e-12 it underflowed.
TEST(InverseMapScale, LatticesAtAnyScaleMapLikeAtUnitScale) {
    for (float scale : {1.0f, 1e14f, 1e-12f, 3e-5f, 2e9f}) {
        SCOPED_TRACE(scale);
        Mesh mesh = make_matchstick(400);
        for (auto& p : mesh.positions) p = p * scale + glm::vec3(0.5f, -2.0f, 1.0f) * scale;
        const Lattice l = fit_match_lattice(mesh.view(), 12);
        // A sheared copy of the rest lattice, so the tets are not axis-aligned.
        std::vector<glm::vec3> deformed = l.rest_vertices();
        for (auto& v : deformed) v.x += 0.05f * v.z;
        for (glm::mat4 to_world : {glm::mat4(1.0f), glm::rotate(glm::mat4(1.0f), 0.3f, glm::vec3(0, 0, 1))}) {
            InverseMap map(l, deformed, to_world);
            int outside = 0;
            float worst = 0.0f;
            const float size = std::max({l.extent.x, l.extent.y, l.extent.z});
            for (int k = 0; k < l.cells.z; ++k)
                for (int j = 0; j < l.cells.y; ++j)
                    for (int i = 0; i < l.cells.x; ++i) {
                        const glm::vec3 rest = l.cell_center(i, j, k);
                        glm::vec3 object = rest;
                        object.x += 0.05f * rest.z;
                        const glm::vec3 world = glm::vec3(to_world * glm::vec4(object, 1.0f));
                        glm::vec3 back;
                        if (!map.map(world, back)) ++outside;
                        worst = std::max(worst, glm::length(back - rest) / size);
                    }
            EXPECT_EQ(outside, 0) << "cell centres reported outside";
            EXPECT_LT(worst, 1e-5f) << "rest points come back off, relative to the size";
        }
    }
}

// A singular or non-finite object_to_world is refused: it used to give NaN for every point.
TEST(InverseMapScale, SingularAndNonFiniteTransformsAreRefused) {
    const Mesh mesh = make_matchstick(400);
    const Lattice l = fit_match_lattice(mesh.view(), 8);
    const std::vector<glm::vec3> rest = l.rest_vertices();
    auto error = [&](const glm::mat4& m) { return message_of([&] { InverseMap map(l, rest, m); }); };
    EXPECT_TRUE(contains(error(glm::scale(glm::mat4(1.0f), glm::vec3(1.0f, 1.0f, 0.0f))), "object_to_world is singular"));
    EXPECT_TRUE(contains(error(glm::mat4(0.0f)), "object_to_world is singular"));
    glm::mat4 rank2(1.0f);
    rank2[2] = glm::vec4(1.0f, 1.0f, 0.0f, 0.0f);  // e_z' = e_x' + e_y'
    rank2[0] = glm::vec4(1.0f, 0.0f, 0.0f, 0.0f);
    rank2[1] = glm::vec4(0.0f, 1.0f, 0.0f, 0.0f);
    EXPECT_TRUE(contains(error(rank2), "object_to_world is singular"));
    // Columns nearly dependent relative to their lengths (the float determinant, 1e-12, is
    // still > 0). An extreme but regular scale (1, 1, 1e-20) is not singular: it inverts exactly.
    glm::mat4 nearly(1.0f);
    nearly[2] = glm::vec4(1.0f, 1.0f, 1e-12f, 0.0f);
    EXPECT_TRUE(contains(error(nearly), "singular"));
    EXPECT_EQ(error(glm::scale(glm::mat4(1.0f), glm::vec3(1.0f, 1.0f, 1e-20f))), "(no error)");
    glm::mat4 projective(1.0f);
    projective[3][3] = 0.0f;  // the 4×4 is singular, its 3×3 part is not
    EXPECT_TRUE(contains(error(projective), "singular"));
    glm::mat4 nan(1.0f);
    nan[3][1] = kNaN;
    EXPECT_TRUE(contains(error(nan), "object_to_world must be finite (element [3][1] is nan)"));
    glm::mat4 inf(1.0f);
    inf[0][0] = kInf;
    EXPECT_TRUE(contains(error(inf), "object_to_world must be finite"));
    // Large or small but regular transforms are fine.
    for (float k : {1e-20f, 1e20f}) {
        const glm::mat4 m = glm::scale(glm::mat4(1.0f), glm::vec3(k));
        InverseMap map(l, rest, m);
        glm::vec3 back;
        const glm::vec3 centre = l.cell_center(0, 0, 3);
        EXPECT_TRUE(map.map(glm::vec3(m * glm::vec4(centre, 1.0f)), back)) << k;
        EXPECT_LT(glm::length(back - centre), 1e-5f * l.extent.z) << k;
    }
}

// ---- Procedural meshes (issue 16) ----------------------------------------------------------

// A huge vertex count used to loop forever (the size search overflowed an int): now an
// Error naming the function and the limit, for both makers, and the limit itself works.
TEST(ProceduralMeshes, HugeSizesAreRejected) {
    for (std::size_t n : {SIZE_MAX, SIZE_MAX / 2, kMaxProceduralVertices + 1, std::size_t(1) << 40}) {
        SCOPED_TRACE(n);
        EXPECT_TRUE(contains(message_of([&] { make_sheet(n); }), "make_sheet: target_vertices"));
        EXPECT_TRUE(contains(message_of([&] { make_matchstick(n); }), "make_matchstick: target_vertices"));
        EXPECT_TRUE(contains(message_of([&] { make_sheet(n); }), "beyond the limit of 16777216"));
    }
    EXPECT_NO_THROW(make_sheet(0));
    EXPECT_NO_THROW(make_matchstick(0));
    EXPECT_LE(make_sheet(100000).positions.size(), 100000u);
}

// ---- CPU thread counts (extends tests/core's per-vertex checks) ----------------------------

// Per-triangle fields with "no data" values, the sheet's random fold axes: threads 1, 2 and
// hardware concurrency give the same bits.
TEST(CpuThreads, PerTriangleFieldsWithNoDataBitIdenticalAcrossThreadCounts) {
    for (Model model : {Model::match, Model::sheet}) {
        SCOPED_TRACE(model == Model::match ? "match" : "sheet");
        const Mesh m = test_mesh(model, 12000);
        Fields f = hot_top(m, FieldDomain::per_triangle);
        for (std::size_t i = 0; i < f.t.size(); i += 13) f.t[i] = kNaN;
        for (std::size_t i = 5; i < f.p.size(); i += 17) f.p[i] = -kInf;
        std::vector<StageData> runs;
        for (int threads : {1, 2, 0}) {
            DeformerSettings s = settings_for(model);
            s.sheet.axis_policy = FoldAxisPolicy::random;
            s.sheet.seed = 7;
            s.sheet.cells_x = 24;
            s.sheet.cells_y = 16;
            s.relax.iterations = 32;
            s.threads = threads;
            CpuDeformer d(m.view(), s);
            for (int i = 0; i < 3; ++i) d.step(f.view(), 0.4f);
            runs.push_back(d.stages());
        }
        EXPECT_TRUE(stages_equal(runs[0], runs[1])) << "threads 1 vs 2";
        EXPECT_TRUE(stages_equal(runs[0], runs[2])) << "threads 1 vs hardware concurrency";
        EXPECT_TRUE(finite_and_bounded(runs[0]));
    }
}

}  // namespace
