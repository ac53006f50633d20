// The Vulkan deformer as a guest in a renderer and the shape of its work (issue 12): the
// dispatch shape of every mesh-sized stage (serial work per invocation bounded, work
// proportional to the mesh), memory sub-allocation, the caller's pipeline cache, and
// stats() reading only completed steps.
#include <cstring>
#include <tuple>

#include "gpu_test_support.hpp"

namespace simffd::gpu_test {
namespace {

class Dispatch : public GpuTest {};

DeformerSettings bench_like(Model model) {
    DeformerSettings s;
    s.model = model;
    s.match.cells = 20;
    s.sheet.cells_x = 64;
    s.sheet.cells_y = 64;
    return s;
}

// At 1M vertices (the benchmark's size) the averaging dispatches at least V/16 invocations
// and no invocation loops over more than 1024 mesh elements; apply is one vertex each.
// Computed from the tables the deformer dispatches over.
TEST_F(Dispatch, MeshStagesAreParallelWithBoundedSerialWork) {
    for (Model model : {Model::match, Model::sheet}) {
        SCOPED_TRACE(model == Model::match ? "match" : "sheet");
        const Mesh mesh = model == Model::match ? make_matchstick(1000000) : make_sheet(1000000);
        const std::size_t V = mesh.positions.size();
        vk::VulkanDeformer gpu(ctx_, mesh.view(), bench_like(model));
        const auto shape = gpu.dispatch_shapes();
        EXPECT_GE(shape.average.invocations, V / 16);
        EXPECT_LE(shape.average.serial_max, 1024u);
        // A lane: <= 3·BLOCK/LANES block vertices, plus BLOCK/LANES triangles when the
        // block holds no-data values.
        EXPECT_LE(shape.average.serial_max, 4 * kAverageBlock / kAverageLanes);
        EXPECT_GE(shape.apply.invocations, V);
        EXPECT_EQ(shape.apply.serial_max, 1u);
        // From the tables themselves: no block longer than kAverageBlock entries, and the
        // per-face level loops over ceil(blocks / lanes) sums.
        const FaceBins& bins = gpu.binding().faces;
        for (std::size_t b = 0; b < bins.block_count(); ++b)
            ASSERT_LE(bins.block_starts[b + 1] - bins.block_starts[b], kAverageBlock);
        EXPECT_LE((bins.max_face_blocks() + kAverageLanes - 1) / kAverageLanes, 1024u);
        std::printf("%s: average %llu invocations (serial %llu), apply %llu (serial %llu)\n",
                    model == Model::match ? "match" : "sheet",
                    (unsigned long long)shape.average.invocations,
                    (unsigned long long)shape.average.serial_max,
                    (unsigned long long)shape.apply.invocations,
                    (unsigned long long)shape.apply.serial_max);
    }
}

// Reruns are bit-identical, with chunked bindings too (the averaging's blocks never
// straddle a chunk).
TEST_F(Dispatch, AveragingRerunsAreBitIdentical) {
    const Mesh mesh = make_sheet(40000);
    DeformerSettings s = bench_like(Model::sheet);
    s.normals = NormalMode::tet;  // smooth normals bind the world positions whole
    s.sheet.cells_x = 6;
    s.sheet.cells_y = 5;
    const Fields f = burn_fields(mesh.positions, [](glm::vec3 p) { return p.z > 0 ? 1.0f : -1.0f; }, 3, 9u);
    vk::VulkanDeformerOptions chunked;
    chunked.max_binding_bytes = 256 * 1024;
    StageData a, b, c;
    for (StageData* out : {&a, &b}) {
        vk::VulkanDeformer gpu(ctx_, mesh.view(), s);
        gpu.step(f.view(), 0.1f);
        gpu.read_stages(*out);
    }
    vk::VulkanDeformer split(ctx_, mesh.view(), s, chunked);
    EXPECT_GT(split.bin_chunk_count(), 2u);
    split.step(f.view(), 0.1f);
    split.read_stages(c);
    EXPECT_TRUE(same_bits(a.face_values, b.face_values));
    EXPECT_TRUE(same_bits(a.face_values, c.face_values));
    // And the CPU reference, to the bit on lavapipe.
    CpuDeformer cpu(mesh.view(), s);
    std::vector<glm::vec4> want;
    average_faces(cpu.binding().faces, cpu.rest_mesh(), f.view(), want);
    if (ctx_->device_name().find("llvmpipe") != std::string::npos) {
        EXPECT_TRUE(same_bits(a.face_values, want));
    }
    expect_close("face values", a.face_values, want, glm::vec4(1e-3f, 1e-8f, 1e-4f, 0.0f));
}

// A small lattice relaxes all K iterations in one dispatch (one workgroup, barriers in
// between), a large one in K; either way the result is the CPU's relax of the same input.
TEST_F(Dispatch, SmallLatticesRelaxInOneDispatch) {
    // The match lattice (84 vertices) and a 12×10 sheet (286) relax in one dispatch, the 64×64
    // sheet in K. The match's bend stretches no spring beyond (1+τ) (docs/design.md §4), so
    // its relaxation leaves the lattice as it is; the small sheet's over-stretches.
    const Mesh match = make_matchstick(4000), sheet = make_sheet(4000);
    DeformerSettings ms = bench_like(Model::match), ss = bench_like(Model::sheet),
                     small_ss = bench_like(Model::sheet);
    ms.relax.tau = ss.relax.tau = small_ss.relax.tau = 0.005f;
    ms.relax.iterations = small_ss.relax.iterations = 7;
    small_ss.sheet.cells_x = 12;
    small_ss.sheet.cells_y = 10;
    vk::VulkanDeformer small(ctx_, match.view(), ms), large(ctx_, sheet.view(), ss),
        small_sheet(ctx_, sheet.view(), small_ss);
    EXPECT_EQ(small.dispatch_shapes().relax.dispatches, 1u + 1u);  // relax + stats
    EXPECT_EQ(small_sheet.dispatch_shapes().relax.dispatches, 1u + 1u);
    EXPECT_EQ(large.dispatch_shapes().relax.dispatches, std::uint32_t(ss.relax.iterations) + 1u);
    const Fields fm = burn_fields(match.positions, [](glm::vec3 p) { return p.z / 0.11f; }, 8, 2u);
    const Fields fs = burn_fields(sheet.positions, [](glm::vec3 p) { return p.z > 0 ? p.x : -p.x; }, 8, 2u);
    for (auto [gpu, settings, fields] : {std::tuple{&small, &ms, &fm}, std::tuple{&large, &ss, &fs},
                                         std::tuple{&small_sheet, &small_ss, &fs}}) {
        gpu->step(fields->view(), 1.0f);
        StageData g;
        gpu->read_stages(g);
        std::vector<glm::vec3> want = g.lattice_deformed;
        const Binding& b = gpu->binding();
        relax(b.springs, b.pinned, want, settings->relax);
        if (settings->model == Model::match) {
            EXPECT_LE(max_stretch(b.springs, g.lattice_deformed), 1.0f + settings->relax.tau);
            EXPECT_GT(max_stretch(b.springs, g.lattice_deformed), 1.0f + 0.5f * settings->relax.tau)
                << "premise: the match bends";
        } else {
            EXPECT_GT(max_stretch(b.springs, g.lattice_deformed), 1.0f + settings->relax.tau);
        }
        expect_close("relaxed lattice", g.lattice_relaxed, want, 1e-6f * object_size(b));
        if (ctx_->device_name().find("llvmpipe") != std::string::npos) {
            EXPECT_TRUE(same_bits(g.lattice_relaxed, want)) << "relaxation not bit-exact";
        }
    }
}

TEST_F(Dispatch, BuffersShareOneAllocationPerMemoryType) {
    const Mesh mesh = make_matchstick(5000);
    vk::VulkanDeformer gpu(ctx_, mesh.view(), bench_like(Model::match));
    // device-local, upload and readback at most (one on unified-memory devices), instead
    // of one allocation per buffer (about two dozen).
    EXPECT_LE(gpu.memory_allocation_count(), 3u);
    EXPECT_GE(gpu.memory_allocation_count(), 1u);
}

TEST_F(Dispatch, UsesTheCallersPipelineCache) {
    VkPipelineCacheCreateInfo info{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
    VkPipelineCache cache = VK_NULL_HANDLE;
    ASSERT_EQ(vkCreatePipelineCache(ctx_->device(), &info, nullptr, &cache), VK_SUCCESS);
    std::size_t before = 0, after = 0;
    vkGetPipelineCacheData(ctx_->device(), cache, &before, nullptr);
    {
        const Mesh mesh = make_matchstick(2000);
        vk::VulkanDeformerOptions options;
        options.pipeline_cache = cache;
        vk::VulkanDeformer gpu(ctx_, mesh.view(), bench_like(Model::match), options);
        const Fields f = burn_fields(mesh.positions, [](glm::vec3 p) { return p.z; }, 1, 3u);
        gpu.step(f.view(), 0.1f);
    }
    vkGetPipelineCacheData(ctx_->device(), cache, &after, nullptr);
    EXPECT_GE(after, before);
    std::printf("pipeline cache: %zu -> %zu bytes\n", before, after);
    vkDestroyPipelineCache(ctx_->device(), cache, nullptr);
}

// A caller's own command pool and primary command buffers on the context's queue family
// (what a renderer recording VulkanDeformer::record() into its frame would hold).
struct CallerCommands {
    VkDevice device = VK_NULL_HANDLE;
    VkCommandPool pool = VK_NULL_HANDLE;
    std::vector<VkCommandBuffer> buffers;
    CallerCommands(const vk::Context& ctx, std::uint32_t count) : device(ctx.device()), buffers(count) {
        VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
        pool_info.queueFamilyIndex = ctx.queue_family_index();
        if (vkCreateCommandPool(device, &pool_info, nullptr, &pool) != VK_SUCCESS)
            throw Error("vkCreateCommandPool");
        VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
        alloc.commandPool = pool;
        alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
        alloc.commandBufferCount = count;
        if (vkAllocateCommandBuffers(device, &alloc, buffers.data()) != VK_SUCCESS)
            throw Error("vkAllocateCommandBuffers");
    }
    ~CallerCommands() { vkDestroyCommandPool(device, pool, nullptr); }
};

// stats() never reads a step that has not run: recorded but not yet submitted, it still
// answers the previous step's; once the caller's submission completes, the new one's.
TEST_F(Dispatch, StatsReadOnlyCompletedSteps) {
    const Mesh mesh = make_matchstick(3000);
    DeformerSettings s = bench_like(Model::match);
    s.relax.tau = 0.01f;
    vk::VulkanDeformer gpu(ctx_, mesh.view(), s);
    vk::VulkanDeformer twin(ctx_, mesh.view(), s);
    const StepStats rest = gpu.stats();
    EXPECT_EQ(rest.max_stretch_before, 1.0f);
    const Fields f1 = burn_fields(mesh.positions, [](glm::vec3 p) { return p.z / 0.11f; }, 4, 5u);
    gpu.step(f1.view(), 0.5f);
    twin.step(f1.view(), 0.5f);
    const StepStats first = gpu.stats();
    EXPECT_GT(first.max_stretch_before, 1.0f);

    CallerCommands own(*ctx_, 1);
    VkCommandBuffer cmd = own.buffers[0];
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    ASSERT_EQ(vkBeginCommandBuffer(cmd, &begin), VK_SUCCESS);
    const Fields f2 = burn_fields(mesh.positions, [](glm::vec3 p) { return p.z / 0.11f; }, 9, 5u);
    gpu.upload_fields(f2.view());
    gpu.record(cmd, 0.5f);
    ASSERT_EQ(vkEndCommandBuffer(cmd), VK_SUCCESS);
    // Recorded, not run: the first step's values, not the zeros the new step starts from.
    const StepStats pending = gpu.stats();
    EXPECT_EQ(std::memcmp(&pending, &first, sizeof pending), 0);

    VkFenceCreateInfo fence_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    VkFence fence = VK_NULL_HANDLE;
    ASSERT_EQ(vkCreateFence(ctx_->device(), &fence_info, nullptr, &fence), VK_SUCCESS);
    VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmd;
    ASSERT_EQ(vkQueueSubmit(ctx_->queue(), 1, &submit, fence), VK_SUCCESS);
    ASSERT_EQ(vkWaitForFences(ctx_->device(), 1, &fence, VK_TRUE, UINT64_MAX), VK_SUCCESS);
    twin.step(f2.view(), 0.5f);
    const StepStats done = gpu.stats(), want = twin.stats();
    EXPECT_EQ(done.max_stretch_before, want.max_stretch_before);
    EXPECT_EQ(done.max_stretch_after, want.max_stretch_after);
    EXPECT_EQ(done.inverted_tets, want.inverted_tets);
    EXPECT_NE(done.max_stretch_before, first.max_stretch_before);
    vkDestroyFence(ctx_->device(), fence, nullptr);
}

// Three steps recorded before any has run, their command buffers then submitted one at a
// time: each record() reuses one of two stats slots, so the third shares the first's. After
// each submission stats() answers that step's values — the first step's are never taken for
// the third's (the record number in a slot is written by the GPU, not by record()).
TEST_F(Dispatch, StatsFollowEachCompletedStepWithThreeRecordsInFlight) {
    const Mesh mesh = make_sheet(2000);
    DeformerSettings s = bench_like(Model::sheet);
    s.relax.tau = 0.01f;
    vk::VulkanDeformer gpu(ctx_, mesh.view(), s);
    vk::VulkanDeformer twin(ctx_, mesh.view(), s);
    const Fields f = burn_fields(mesh.positions, [](glm::vec3 p) { return p.x + p.z / 0.01f; }, 4, 5u);
    std::vector<StepStats> want;
    for (int i = 0; i < 3; ++i) {
        twin.step(f.view(), 0.5f);
        want.push_back(twin.stats());
    }
    // Premise: the three steps' stats differ, so a stale slot would be seen.
    ASSERT_NE(want[0].max_stretch_before, want[2].max_stretch_before);
    ASSERT_NE(want[1].max_stretch_before, want[2].max_stretch_before);

    CallerCommands own(*ctx_, 3);
    const std::vector<VkCommandBuffer>& cmds = own.buffers;
    gpu.upload_fields(f.view());
    for (VkCommandBuffer cmd : cmds) {
        VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
        ASSERT_EQ(vkBeginCommandBuffer(cmd, &begin), VK_SUCCESS);
        gpu.record(cmd, 0.5f);
        ASSERT_EQ(vkEndCommandBuffer(cmd), VK_SUCCESS);
    }
    VkFenceCreateInfo fence_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    VkFence fence = VK_NULL_HANDLE;
    ASSERT_EQ(vkCreateFence(ctx_->device(), &fence_info, nullptr, &fence), VK_SUCCESS);
    for (int i = 0; i < 3; ++i) {
        SCOPED_TRACE("after step " + std::to_string(i + 1));
        VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
        submit.commandBufferCount = 1;
        submit.pCommandBuffers = &cmds[i];
        ASSERT_EQ(vkResetFences(ctx_->device(), 1, &fence), VK_SUCCESS);
        ASSERT_EQ(vkQueueSubmit(ctx_->queue(), 1, &submit, fence), VK_SUCCESS);
        ASSERT_EQ(vkWaitForFences(ctx_->device(), 1, &fence, VK_TRUE, UINT64_MAX), VK_SUCCESS);
        const StepStats got = gpu.stats();
        EXPECT_EQ(got.max_stretch_before, want[i].max_stretch_before);
        EXPECT_EQ(got.max_stretch_after, want[i].max_stretch_after);
        EXPECT_EQ(got.inverted_tets, want[i].inverted_tets);
    }
    vkDestroyFence(ctx_->device(), fence, nullptr);
}

}  // namespace
}  // namespace simffd::gpu_test
