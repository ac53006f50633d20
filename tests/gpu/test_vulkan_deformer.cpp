// VulkanDeformer behaviour beyond parity: reproducibility, reset, device fields, input
// validation, timings.
#include <cstring>

#include "gpu_test_support.hpp"

namespace simffd::gpu_test {
namespace {

DeformerSettings match_settings() {
    DeformerSettings s;
    s.model = Model::match;
    s.match.cells = 12;
    s.relax.tau = 0.01f;
    s.relax.iterations = 5;
    return s;
}

float up(glm::vec3 p) {
    return p.z / 0.11f;
}

class VulkanDeformerTest : public GpuTest {};

// Two deformers fed the same fields give bit-identical stages at every step.
TEST_F(VulkanDeformerTest, TwoRunsAreBitIdentical) {
    const Mesh mesh = make_matchstick(2000);
    vk::VulkanDeformer a(ctx_, mesh.view(), match_settings());
    vk::VulkanDeformer b(ctx_, mesh.view(), match_settings());
    StageData sa, sb;
    for (int step = 0; step < 4; ++step) {
        const Fields f = burn_fields(mesh.positions, up, step, 99u);
        a.step(f.view(), 0.1f);
        b.step(f.view(), 0.1f);
        a.read_stages(sa);
        b.read_stages(sb);
        SCOPED_TRACE("step " + std::to_string(step));
        expect_same_bits(sa, sb);
    }
    // Also after a reset and a replay of the same burn.
    StageData first = sa;
    a.reset();
    for (int step = 0; step < 4; ++step)
        a.step(burn_fields(mesh.positions, up, step, 99u).view(), 0.1f);
    a.read_stages(sa);
    expect_same_bits(sa, first);
}

TEST_F(VulkanDeformerTest, ResetReturnsToTheRestShape) {
    const Mesh mesh = make_matchstick(1000);
    vk::VulkanDeformer gpu(ctx_, mesh.view(), match_settings());
    CpuDeformer cpu(mesh.view(), match_settings());
    for (int step = 0; step < 3; ++step)
        gpu.step(burn_fields(mesh.positions, up, step, 5u).view(), 0.1f);
    gpu.reset();
    StageData g;
    gpu.read_stages(g);
    const StageData& c = cpu.stages();  // freshly constructed: the rest shape
    EXPECT_TRUE(same_bits(g.state, c.state));
    EXPECT_TRUE(same_bits(g.face_values, c.face_values));
    EXPECT_TRUE(same_bits(g.lattice_relaxed, c.lattice_relaxed));
    expect_close("positions after reset", g.positions, c.positions,
                 1e-6f * object_size(cpu.binding()));
    // Smooth normals: cross products of position differences across an edge, so the
    // positions' rounding (1e-6 of the size) grows by size/edge (about 100 here).
    expect_close("normals after reset", g.normals, c.normals, 1e-4f);
    EXPECT_EQ(gpu.stats().max_stretch_after, 1.0f);
}

// Fields in the caller's device buffers (at offsets that are not binding-aligned) give
// exactly what uploaded fields give.
TEST_F(VulkanDeformerTest, DeviceFieldsMatchUploadedFields) {
    const Mesh mesh = make_matchstick(1500);
    const DeformerSettings settings = match_settings();
    vk::VulkanDeformer uploaded(ctx_, mesh.view(), settings);
    vk::VulkanDeformer from_device(ctx_, mesh.view(), settings);

    const VkDeviceSize temperature_offset = 4, rate_offset = 4 + 4 * mesh.positions.size() + 8;
    TestBuffer fields(*ctx_, rate_offset + 4 * mesh.positions.size(),
                      VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    unsigned char* mapped = fields.mapped;
    const VkBuffer buffer = fields.buffer;

    vk::DeviceFields df;
    df.temperature = buffer;
    df.temperature_offset = temperature_offset;
    df.pyrolysis_rate = buffer;
    df.pyrolysis_rate_offset = rate_offset;
    from_device.set_device_fields(df);
    StageData a, b;
    for (int step = 0; step < 3; ++step) {
        const Fields f = burn_fields(mesh.positions, up, step, 11u);
        std::memcpy(mapped + temperature_offset, f.temperature.data(), 4 * f.temperature.size());
        std::memcpy(mapped + rate_offset, f.rate.data(), 4 * f.rate.size());
        uploaded.step(f.view(), 0.1f);
        ctx_->submit_and_wait([&](VkCommandBuffer cmd) { from_device.record(cmd, 0.1f); });
    }
    uploaded.read_stages(a);
    from_device.read_stages(b);
    expect_same_bits(a, b);

    vk::DeviceFields small = df;
    small.temperature_size = 8;
    EXPECT_THROW(from_device.set_device_fields(small), Error);
    vk::DeviceFields missing = df;
    missing.pyrolysis_rate = VK_NULL_HANDLE;
    EXPECT_THROW(from_device.set_device_fields(missing), Error);
}

// Positions only, tightly packed in the caller's buffer: the same positions as the internal
// output, nothing written past them, and no normals read back.
TEST_F(VulkanDeformerTest, PositionsOnlyOutput) {
    const Mesh mesh = make_matchstick(800);
    vk::VulkanDeformer internal(ctx_, mesh.view(), match_settings());
    vk::VulkanDeformer packed(ctx_, mesh.view(), match_settings());
    const VkDeviceSize bytes = 12 * mesh.positions.size();
    TestBuffer out(*ctx_, bytes + 16,
                   VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
    std::memset(out.mapped, 0x5A, bytes + 16);
    vk::VertexBufferTarget t;
    t.buffer = out.buffer;
    t.size = bytes;
    t.stride = 12;
    t.write_normals = false;
    packed.set_output(t);
    for (int step = 0; step < 2; ++step) {
        const Fields f = burn_fields(mesh.positions, up, step, 4u);
        internal.step(f.view(), 0.1f);
        packed.step(f.view(), 0.1f);
    }
    StageData a, b;
    internal.read_stages(a);
    packed.read_stages(b);
    EXPECT_TRUE(same_bits(a.positions, b.positions));
    EXPECT_TRUE(b.normals.empty());
    for (int i = 0; i < 16; ++i)
        EXPECT_EQ(out.mapped[bytes + i], 0x5A) << "byte " << i << " past the end";
}

// Bad input throws simffd::Error naming the problem, and leaves the deformer usable.
TEST_F(VulkanDeformerTest, RejectsBadInputAndStaysUsable) {
    const Mesh mesh = make_matchstick(500);
    vk::VulkanDeformer gpu(ctx_, mesh.view(), match_settings());
    auto message_of = [](auto&& call) -> std::string {
        try {
            call();
        } catch (const Error& e) {
            return e.what();
        }
        return "(no error)";
    };
    // A real buffer, too small for the mesh.
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = 256;
    info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
    VkBuffer buffer;
    ASSERT_EQ(vkCreateBuffer(ctx_->device(), &info, nullptr, &buffer), VK_SUCCESS);
    vk::VertexBufferTarget t;
    t.buffer = buffer;
    t.size = 256;
    EXPECT_NE(message_of([&] { gpu.set_output(t); }).find("too small"), std::string::npos);
    t.size = 1u << 30;
    t.stride = 10;
    EXPECT_NE(message_of([&] { gpu.set_output(t); }).find("stride"), std::string::npos);
    t.stride = 24;
    t.normal_offset = 8;
    EXPECT_NE(message_of([&] { gpu.set_output(t); }).find("overlap"), std::string::npos);
    t.normal_offset = 16;
    EXPECT_NE(message_of([&] { gpu.set_output(t); }).find("exceeds the stride"), std::string::npos);
    t.buffer = VK_NULL_HANDLE;
    EXPECT_NE(message_of([&] { gpu.set_output(t); }).find("VK_NULL_HANDLE"), std::string::npos);
    vkDestroyBuffer(ctx_->device(), buffer, nullptr);

    EXPECT_NE(message_of([&] {
                  ctx_->submit_and_wait([&](VkCommandBuffer c) { gpu.record(c, 0.1f); });
              }).find("no fields"),
              std::string::npos);
    const Fields f = burn_fields(mesh.positions, up, 0, 1u);
    FieldsView wrong = f.view();
    wrong.count -= 1;
    EXPECT_THROW(gpu.step(wrong, 0.1f), Error);
    EXPECT_THROW(gpu.step(f.view(), 0.0f), Error);
    EXPECT_THROW(gpu.step(f.view(), std::numeric_limits<float>::quiet_NaN()), Error);

    // Binding caps too small for a chunk, or for the field arrays (found after pipelines
    // and descriptor pools exist: nothing may leak, which teardown validation would report).
    vk::VulkanDeformerOptions tiny;
    tiny.max_binding_bytes = 1024;
    EXPECT_NE(message_of([&] {
                  vk::VulkanDeformer(ctx_, mesh.view(), match_settings(), tiny);
              }).find("max_binding_bytes"),
              std::string::npos);
    const Mesh bigger = make_matchstick(4000);
    tiny.max_binding_bytes = 8192;
    DeformerSettings tet = match_settings();
    tet.normals = NormalMode::tet;
    EXPECT_NE(message_of([&] { vk::VulkanDeformer(ctx_, bigger.view(), tet, tiny); }).find("field array"),
              std::string::npos);
    // Smooth normals bind the world positions whole: too large for this cap, said so.
    EXPECT_NE(message_of([&] {
                  vk::VulkanDeformer(ctx_, bigger.view(), match_settings(), tiny);
              }).find("world positions"),
              std::string::npos);

    // Still works after all that.
    EXPECT_NO_THROW(gpu.step(f.view(), 0.1f));
    StageData g;
    gpu.read_stages(g);
    EXPECT_EQ(g.positions.size(), mesh.positions.size());
}

TEST_F(VulkanDeformerTest, ReportsStageTimings) {
    const Mesh mesh = make_sheet(1000);
    DeformerSettings s;
    s.model = Model::sheet;
    s.sheet.cells_x = 8;
    s.sheet.cells_y = 6;
    vk::VulkanDeformer gpu(ctx_, mesh.view(), s);
    gpu.step(burn_fields(mesh.positions, up, 0, 3u).view(), 0.1f);
    const vk::StageTimings t = gpu.timings();
    if (ctx_->timestamp_valid_bits() == 0) GTEST_SKIP() << "no timestamps on this queue";
    EXPECT_GT(t.total_ms, 0.0);
    EXPECT_GE(t.total_ms + 1e-9, t.average_ms + t.deform_ms + t.relax_ms + t.apply_ms - 1e-6);
    std::printf("%s: average %.3f deform %.3f relax %.3f apply %.3f total %.3f ms\n",
                ctx_->device_name().c_str(), t.average_ms, t.deform_ms, t.relax_ms, t.apply_ms,
                t.total_ms);
}

}  // namespace
}  // namespace simffd::gpu_test

namespace simffd::gpu_test {
namespace {

// FNV-1a over every stage output of a short burn. With SIMFFD_STAGE_HASH_FILE set the hash
// is written there: ctest runs this twice, with LP_NUM_THREADS=1 and 2, and compares
// (gpu_stage_hash_independent_of_driver_threads).
TEST_F(VulkanDeformerTest, StageHashForThreadCountComparison) {
    const Mesh mesh = make_sheet(3000);
    DeformerSettings s;
    s.model = Model::sheet;
    s.sheet.cells_x = 12;
    s.sheet.cells_y = 9;
    vk::VulkanDeformer gpu(ctx_, mesh.view(), s);
    auto side = [](glm::vec3 p) { return p.z > 0.0f ? 0.5f + 0.1f * p.x : -0.5f; };
    for (int step = 0; step < 4; ++step)
        gpu.step(burn_fields(mesh.positions, side, step, 8u).view(), 0.1f);
    StageData g;
    gpu.read_stages(g);
    std::uint64_t hash = 1469598103934665603ull;
    auto add = [&](const auto& v) {
        const auto* bytes = reinterpret_cast<const unsigned char*>(v.data());
        for (std::size_t i = 0; i < v.size() * sizeof(v[0]); ++i)
            hash = (hash ^ bytes[i]) * 1099511628211ull;
    };
    add(g.face_values);
    add(g.drive);
    add(g.state);
    add(g.lattice_deformed);
    add(g.lattice_relaxed);
    add(g.positions);
    add(g.normals);
    std::printf("stage hash %016llx\n", static_cast<unsigned long long>(hash));
    if (const char* file = std::getenv("SIMFFD_STAGE_HASH_FILE")) {
        FILE* f = std::fopen(file, "w");
        ASSERT_NE(f, nullptr) << file;
        std::fprintf(f, "%016llx\n", static_cast<unsigned long long>(hash));
        std::fclose(f);
    }
}

}  // namespace
}  // namespace simffd::gpu_test
