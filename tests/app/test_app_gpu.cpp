// End-to-end runs on a Vulkan device (lavapipe in CI), small sizes: the match's free end
// rises and its anchor stays, a sheet curls, user meshes in every format deform, the CPU
// backend agrees with Vulkan, and the renderer's one-submission path (deformer recorded into
// the frame's command buffer) draws what step() + render() draws.
#include <filesystem>
#include <cstdlib>
#include <fstream>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <simffd/vulkan.hpp>

#include "app_test_util.hpp"
#include "renderer.hpp"
#include "run.hpp"
#include "scene.hpp"

namespace {

using namespace simffd;
using namespace simffd::app;
namespace fs = std::filesystem;
using nlohmann::json;

// Small, quick match: 24 frames of 0.5 s.
std::vector<std::string> small_run(const std::string& what, const fs::path& out) {
    return {"run", what, "--vertices", "3000", "--frames", "24", "--dt", "0.5", "--width", "160",
            "--height", "112", "--export-meshes", "-q", "--out", out.string()};
}

json read_summary(const fs::path& out) { return json::parse(test::read_text(out / "summary.json")); }

float mean_z_where(const std::vector<glm::vec3>& world, const std::vector<glm::vec3>& rest,
                   bool (*pick)(glm::vec3)) {
    double z = 0;
    int n = 0;
    for (std::size_t v = 0; v < rest.size(); ++v)
        if (pick(rest[v])) z += world[v].z, ++n;
    return n ? float(z / n) : 0.0f;
}

TEST(AppGpu, MatchFreeEndRisesAnchorStaysAndVerifyPasses) {
    SIMFFD_REQUIRE_VULKAN();
    auto out = test::temp_dir("match");
    auto args = small_run("match", out);
    args.push_back("--verify");
    ::setenv("SIMFFD_VALIDATION", "1", 0);  // validation layer on: any message fails below
    ASSERT_EQ(test::cli(args), 0);

    const Mesh rest = make_matchstick(3000);
    auto frame = [&](int f) {
        char name[32];
        std::snprintf(name, sizeof name, "frame_%04d.obj", f);
        return test::read_obj_positions(out / "meshes" / name);
    };
    auto head = [](glm::vec3 p) { return p.x > 4.7f; };
    auto tail = [](glm::vec3 p) { return p.x < 0.05f; };
    std::vector<float> tip;
    for (int f : {0, 8, 16, 23}) {
        auto world = frame(f);
        ASSERT_EQ(world.size(), rest.positions.size());
        tip.push_back(mean_z_where(world, rest.positions, head));
        for (std::size_t v = 0; v < world.size(); ++v)
            if (tail(rest.positions[v]))
                ASSERT_NEAR(glm::length(world[v] - rest.positions[v]), 0.0f, 1e-3f) << "anchor moved, frame " << f;
    }
    EXPECT_GT(tip[1], tip[0] - 1e-3f);
    EXPECT_GT(tip[2], tip[1]);
    EXPECT_GT(tip[3], tip[2]);
    EXPECT_GT(tip[3] - tip[0], 0.5f) << "the free end should rise noticeably";

    EXPECT_NE(test::read_text(out / "frames" / "frame_0000.png"), test::read_text(out / "frames" / "frame_0023.png"));
    EXPECT_TRUE(fs::exists(out / "contact_sheet.png"));

    json s = read_summary(out);
    EXPECT_EQ(s["frames"], 24);
    EXPECT_TRUE(s["verify"]["enabled"].get<bool>());
    EXPECT_TRUE(s["verify"]["passed"].get<bool>());
    for (auto& [stage, err] : s["verify"]["max_error"].items())
        EXPECT_LE(err.get<double>(), s["verify"]["tolerance"].get<double>()) << stage;
    EXPECT_EQ(s["per_frame"].size(), 24u);
    EXPECT_GT(s["final"]["tip_angle_deg"].get<double>(), 15.0);
    EXPECT_EQ(s["inverted_tets"]["max"], 0);
    EXPECT_LE(s["worst_stretch"].get<double>(), 1.2);
    EXPECT_FALSE(s["device"].get<std::string>().empty());
    EXPECT_EQ(s["validation_messages"], 0);
    // The summary's scene is a scene file that reproduces the run's parameters.
    EXPECT_EQ(scene_to_json(scene_from_json(s["scene"])), s["scene"]);
    // No temporary files are left behind.
    for (auto& e : fs::recursive_directory_iterator(out))
        EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
}

TEST(AppGpu, SheetCurls) {
    SIMFFD_REQUIRE_VULKAN();
    auto out = test::temp_dir("sheet");
    ASSERT_EQ(test::cli(small_run("sheet", out)), 0);
    json s = read_summary(out);
    EXPECT_GT(s["final"]["max_lift"].get<double>(), 0.3);
    EXPECT_EQ(s["inverted_tets"]["max"], 0);
}

TEST(AppGpu, UserMeshesInEveryFormatLoadAndDeform) {
    SIMFFD_REQUIRE_VULKAN();
    auto dir = test::temp_dir("user_meshes");
    const Mesh m = make_matchstick(1200);
    for (const std::string& path : test::write_all_formats(m, dir, "stick")) {
        SCOPED_TRACE(path);
        auto out = dir / ("out_" + fs::path(path).extension().string().substr(1));
        ASSERT_EQ(test::cli({"run", "--mesh", path, "--model", "match", "--frames", "16", "--dt", "0.5",
                             "--no-render", "--export-meshes", "-q", "--out", out.string()}),
                  0);
        auto first = test::read_obj_positions(out / "meshes" / "frame_0000.obj");
        auto last = test::read_obj_positions(out / "meshes" / "frame_0015.obj");
        ASSERT_EQ(first.size(), last.size());
        float moved = 0;
        for (std::size_t v = 0; v < first.size(); ++v) moved = std::max(moved, glm::length(last[v] - first[v]));
        EXPECT_GT(moved, 0.1f);
    }
}

TEST(AppGpu, CpuBackendMatchesVulkan) {
    SIMFFD_REQUIRE_VULKAN();
    auto out_vk = test::temp_dir("cmp_vk"), out_cpu = test::temp_dir("cmp_cpu");
    auto args = small_run("match", out_vk);
    ASSERT_EQ(test::cli(args), 0);
    args = small_run("match", out_cpu);
    args.insert(args.end(), {"--backend", "cpu"});
    ASSERT_EQ(test::cli(args), 0);
    // Float rounding differs between the backends and the burn feeds back on the shape, so
    // the tolerance is a small fraction of the 5 cm match, not bit-exactness.
    for (const char* f : {"frame_0000.obj", "frame_0012.obj", "frame_0023.obj"}) {
        auto a = test::read_obj_positions(out_vk / "meshes" / f);
        auto b = test::read_obj_positions(out_cpu / "meshes" / f);
        ASSERT_EQ(a.size(), b.size());
        float worst = 0;
        std::size_t at = 0;
        for (std::size_t v = 0; v < a.size(); ++v)
            if (float d = glm::length(a[v] - b[v]); d > worst) worst = d, at = v;
        EXPECT_LT(worst, 5e-3f) << f << ": vertex " << at << " differs by " << worst;
    }
}

TEST(AppGpu, RecordedIntoTheFrameMatchesStepThenRender) {
    SIMFFD_REQUIRE_VULKAN();
    auto ctx = vk::Context::create_headless();
    const Mesh m = make_matchstick(2000);
    DeformerSettings settings;
    settings.match.instantaneous = true;  // a visible bend from one step
    settings.match.alpha = 2e-3f;
    settings.match.temperature_threshold = 0.0f;
    settings.match.pyrolysis_threshold = 0.0f;
    std::vector<float> T(m.positions.size()), P(m.positions.size(), 0.1f);
    for (std::size_t v = 0; v < T.size(); ++v) T[v] = m.positions[v].z > 0.0f ? 900.0f : 600.0f;
    FieldsView fields{T.data(), P.data(), T.size(), FieldDomain::per_vertex};

    auto draw = [&](bool one_submission) {
        Renderer r(ctx, 128, 96, m.indices, m.positions.size());
        r.set_camera(look_at_sphere({2.5f, 0.0f, 0.5f}, 3.0f, -90.0f, 10.0f, 35.0f, 128.0f / 96.0f));
        for (auto& c : r.colors()) c = VertexColor{0xff80a0c0u, 0xff000000u};
        vk::VulkanDeformer d(ctx, m.view(), settings);
        d.set_output(r.vertex_target());
        Image im;
        if (one_submission) {
            d.upload_fields(fields);
            r.render([&](VkCommandBuffer cmd) { d.record(cmd, 0.1f); }, im);
        } else {
            d.step(fields, 0.1f);
            r.render(nullptr, im);
        }
        return im;
    };
    Image a = draw(true), b = draw(false);
    ASSERT_EQ(a.rgba.size(), b.rgba.size());
    EXPECT_EQ(a.rgba, b.rgba);
    // Something was drawn over the background.
    std::size_t lit = 0;
    for (std::size_t i = 0; i < a.rgba.size(); i += 4) lit += a.rgba[i + 2] > 40;
    EXPECT_GT(lit, 50u);
}

}  // namespace
