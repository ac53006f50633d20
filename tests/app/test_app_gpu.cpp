// End-to-end runs on a Vulkan device (lavapipe in CI), small sizes: the match's free end
// rises and its anchor stays, a sheet curls, user meshes in every format deform, the CPU
// backend agrees with Vulkan, and the renderer's one-submission path (deformer recorded into
// the frame's command buffer) draws what step() + render() draws.
#include <filesystem>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <glm/gtc/matrix_transform.hpp>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <simffd/vulkan.hpp>

// The same configuration as gltf_export.cpp, which holds the implementation.
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>

#include "app_test_util.hpp"
#include "gltf_export.hpp"
#include "mesh_io.hpp"
#include "progress.hpp"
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

// Removes a run's output directory and the lock file beside it.
void remove_out(const fs::path& out) {
    fs::remove_all(out);
    fs::remove(out.parent_path() / ("." + out.filename().string() + ".lock"));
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
    remove_out(out);
}

TEST(AppGpu, SheetCurls) {
    SIMFFD_REQUIRE_VULKAN();
    auto out = test::temp_dir("sheet");
    ASSERT_EQ(test::cli(small_run("sheet", out)), 0);
    json s = read_summary(out);
    // Hinge folds dimple the paper next to the fire (docs/sheet_models.md): a visible
    // crumple within 12 s on a 10-unit sheet, no tetrahedron inverted.
    EXPECT_GT(s["final"]["max_lift"].get<double>(), 0.05);
    EXPECT_EQ(s["inverted_tets"]["max"], 0);
    remove_out(out);
}

// Issue 14.3: the heated bar sags where the torch heated it, downward, never back up; the
// fracture risk reaches the summary; verify passes with the validation layer on.
TEST(AppGpu, MetalBarSagsDownWhereHotAndVerifyPasses) {
    SIMFFD_REQUIRE_VULKAN();
    auto out = test::temp_dir("metal");
    ::setenv("SIMFFD_VALIDATION", "1", 0);
    ASSERT_EQ(test::cli({"run", "metal", "--vertices", "1500", "--frames", "30", "--dt", "0.5", "--width", "160",
                         "--height", "112", "--export-meshes", "--verify", "-q", "--out", out.string()}),
              0);
    const Mesh rest = make_bar(1500);
    auto frame = [&](int f) {
        char name[32];
        std::snprintf(name, sizeof name, "frame_%04d.obj", f);
        return test::read_obj_positions(out / "meshes" / name);
    };
    auto free_end = [](glm::vec3 p) { return p.x > 9.5f; };
    float last_tip = 0.0f;
    for (int f : {0, 10, 20, 25, 29}) {
        const auto world = frame(f);
        ASSERT_EQ(world.size(), rest.positions.size());
        const float tip = mean_z_where(world, rest.positions, free_end);
        EXPECT_LE(tip, last_tip + 1e-4f) << "the bar sprang back, frame " << f;  // plastic
        last_tip = tip;
    }
    const auto world = frame(29);
    double dz = 0.0;
    float held = 0.0f;
    for (std::size_t v = 0; v < world.size(); ++v) {
        dz += world[v].z - rest.positions[v].z;
        // Cold and near the wall (the torch runs from 2.5 to 5.5 cm): nearly still.
        if (rest.positions[v].x < 1.5f) held = std::max(held, glm::length(world[v] - rest.positions[v]));
    }
    dz /= double(world.size());
    EXPECT_LT(dz, -0.1) << "the bar should sag downward";
    EXPECT_LT(last_tip, -0.5f);
    EXPECT_LT(held, 0.05f * std::abs(last_tip));

    const json s = read_summary(out);
    EXPECT_TRUE(s["verify"]["passed"].get<bool>());
    EXPECT_EQ(s["validation_messages"], 0);
    EXPECT_LT(s["final"]["mean_lift"].get<double>(), -0.1);
    EXPECT_LT(s["final"]["tip_angle_deg"].get<double>(), -5.0);
    ASSERT_TRUE(s["fracture_risk"].is_object());
    EXPECT_EQ(s["fracture_risk"]["per_cell"].size(), 20u);
    EXPECT_GT(s["extremes"]["max_risk"].get<double>(), 1.0);  // it yielded somewhere
    // The cold cells by the held end carry the most moment but kept their strength.
    EXPECT_LT(s["fracture_risk"]["per_cell"][0].get<double>(), 0.7);
    EXPECT_EQ(s["inverted_tets"]["max"], 0);
    EXPECT_EQ(scene_to_json(scene_from_json(s["scene"])), s["scene"]);
    remove_out(out);
}

// Both ends held (pin and roller), from a scene file: the middle sags, the ends stay up.
TEST(AppGpu, MetalBarHeldAtBothEndsSagsInTheMiddle) {
    SIMFFD_REQUIRE_VULKAN();
    auto out = test::temp_dir("metal_both");
    const fs::path scene = out.parent_path() / (out.filename().string() + ".json");
    std::ofstream(scene) << R"({"model": "metal", "deformer": {"metal": {"both_ends": true, "tip_load": 8}},
        "ignition": {"point": [3.5, 0, -0.9], "path_end": [6.5, 0, -0.9]}})";
    ASSERT_EQ(test::cli({"run", scene.string(), "--vertices", "1500", "--frames", "30", "--dt", "0.5",
                         "--no-render", "--export-meshes", "--verify", "-q", "--out", out.string()}),
              0);
    const Mesh rest = make_bar(1500);
    const auto world = test::read_obj_positions(out / "meshes" / "frame_0029.obj");
    ASSERT_EQ(world.size(), rest.positions.size());
    auto near_support = [](glm::vec3 p) { return p.x < 0.3f || p.x > 9.7f; };
    auto middle = [](glm::vec3 p) { return std::abs(p.x - 5.0f) < 0.5f; };
    const float sag = mean_z_where(world, rest.positions, middle) - mean_z_where(rest.positions, rest.positions, middle);
    const float ends = mean_z_where(world, rest.positions, near_support) -
                       mean_z_where(rest.positions, rest.positions, near_support);
    EXPECT_LT(sag, -0.3f);
    EXPECT_GT(ends, 0.15f * sag);
    const json s = read_summary(out);
    EXPECT_TRUE(s["verify"]["passed"].get<bool>());
    EXPECT_LT(s["final"]["max_lift"].get<double>(), 1e-3);  // nothing rises
    EXPECT_EQ(s["inverted_tets"]["max"], 0);
    remove_out(out);
    fs::remove(scene);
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
    fs::remove_all(dir);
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
    remove_out(out_vk);
    remove_out(out_cpu);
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


bool have_program(const char* name) {
    const std::string cmd = std::string("command -v ") + name + " >/dev/null 2>&1";
    return std::system(cmd.c_str()) == 0;
}

// One float of an accessor of a loaded glTF (tightly packed views, as simffd writes them).
template <class T>
const T* accessor_data(const tinygltf::Model& m, int accessor) {
    const tinygltf::Accessor& a = m.accessors.at(accessor);
    const tinygltf::BufferView& v = m.bufferViews.at(a.bufferView);
    return reinterpret_cast<const T*>(m.buffers.at(v.buffer).data.data() + v.byteOffset + a.byteOffset);
}

// animation.glb re-read with tinygltf: the whole mesh, one morph target per frame, a STEP
// weight animation that shows target k alone at keyframe k, and base + target k equal to
// the exported OBJ of frame k. Also the other outputs of a rendered run.
TEST(AppGpu, AnimationGlbPlaysEveryFrameOfTheWholeMesh) {
    SIMFFD_REQUIRE_VULKAN();
    auto out = test::temp_dir("glb");
    ASSERT_EQ(test::cli(small_run("match", out)), 0);
    const json s = read_summary(out);
    const std::size_t nv = s["mesh"]["vertices"], nt = s["mesh"]["triangles"];

    tinygltf::Model m;
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    ASSERT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, (out / "animation.glb").string())) << err;
    ASSERT_EQ(m.meshes.size(), 1u);
    ASSERT_EQ(m.meshes[0].primitives.size(), 1u);
    const tinygltf::Primitive& p = m.meshes[0].primitives[0];
    EXPECT_EQ(m.accessors.at(p.attributes.at("POSITION")).count, nv);
    EXPECT_EQ(m.accessors.at(p.attributes.at("COLOR_0")).count, nv);
    EXPECT_EQ(m.accessors.at(p.indices).count, 3 * nt);
    ASSERT_EQ(p.targets.size(), 24u);
    ASSERT_EQ(m.animations.size(), 1u);
    const tinygltf::AnimationSampler& sampler = m.animations[0].samplers.at(0);
    EXPECT_EQ(sampler.interpolation, "STEP");
    EXPECT_EQ(m.animations[0].channels.at(0).target_path, "weights");
    ASSERT_EQ(m.accessors.at(sampler.input).count, 24u);
    ASSERT_EQ(m.accessors.at(sampler.output).count, 24u * 24u);
    const float* weights = accessor_data<float>(m, sampler.output);
    for (std::size_t k = 0; k < 24; ++k)
        for (std::size_t j = 0; j < 24; ++j) ASSERT_EQ(weights[k * 24 + j], j == k ? 1.0f : 0.0f) << k << " " << j;

    const float* base = accessor_data<float>(m, p.attributes.at("POSITION"));
    for (int f : {0, 12, 23}) {
        SCOPED_TRACE(f);
        char name[32];
        std::snprintf(name, sizeof name, "frame_%04d.obj", f);
        const auto obj = test::read_obj_positions(out / "meshes" / name);
        ASSERT_EQ(obj.size(), nv);
        const float* d = accessor_data<float>(m, p.targets[f].at("POSITION"));
        float worst = 0;
        for (std::size_t v = 0; v < nv; ++v)
            for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(base[3 * v + c] + d[3 * v + c] - obj[v][c]));
        EXPECT_LT(worst, 1e-4f);
    }
    // The burn shows in the colours: the last frame's differ from the first's.
    const auto* cd = accessor_data<std::int8_t>(m, p.targets[23].at("COLOR_0"));
    std::size_t changed = 0;
    for (std::size_t i = 0; i < 4 * nv; ++i) changed += cd[i] != 0;
    EXPECT_GT(changed, nv / 50);
    EXPECT_EQ(s["outputs"]["animation.glb"]["frames_stored"], 24);

    // per_frame.csv: a header and one row per frame; plots and video when the tools exist.
    std::istringstream csv(test::read_text(out / "per_frame.csv"));
    std::string line;
    int rows = -1;
    while (std::getline(csv, line)) ++rows;
    EXPECT_EQ(rows, 24);
    EXPECT_EQ(fs::exists(out / "plots.png"), have_program("gnuplot"));
    EXPECT_EQ(fs::exists(out / "animation.mp4"), have_program("ffmpeg"));
    EXPECT_EQ(s["outputs"]["plots.png"]["written"].get<bool>(), have_program("gnuplot"));
    remove_out(out);
}

// Without ffmpeg and gnuplot on PATH the run succeeds and says so on stderr and in summary.json.
TEST(AppGpu, MissingVideoAndPlotToolsAreNotesNotFailures) {
    SIMFFD_REQUIRE_VULKAN();
    auto out = test::temp_dir("notools");
    auto empty_bin = out / "bin";
    fs::create_directories(empty_bin);
    const std::string cmd = "PATH=" + empty_bin.string() + " " SIMFFD_CLI_PATH
                            " run match --vertices 800 --frames 3 --width 64 --height 48 -q --out " +
                            (out / "o").string() + " 2>" + (out / "err.txt").string();
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    const std::string err = test::read_text(out / "err.txt");
    EXPECT_NE(err.find("note: no animation.mp4: the 'ffmpeg' program is not installed"), std::string::npos) << err;
    EXPECT_NE(err.find("note: no plots.png: the 'gnuplot' program is not installed"), std::string::npos) << err;
    const json s = read_summary(out / "o");
    EXPECT_FALSE(s["outputs"]["animation.mp4"]["written"].get<bool>());
    EXPECT_EQ(s["notes"].size(), 2u);
    EXPECT_FALSE(fs::exists(out / "o" / "animation.mp4"));
    EXPECT_TRUE(fs::exists(out / "o" / "plots.gp"));
    remove_out(out);
}

// A stick whose long axis is y (or z): the camera faces the bending plane and the tip angle
// is measured from the rest pose (0 at frame 0, not 60° or 90°).
TEST(AppGpu, CameraAndTipAngleFitAMeshLyingAnyWay) {
    auto dir = test::temp_dir("axes");
    Mesh m = make_matchstick(1200);
    for (const auto& [name, rot] : {std::pair<std::string, glm::mat4>{"y", glm::rotate(glm::mat4(1.0f), glm::radians(90.0f), {0, 0, 1})},
                                    {"z", glm::rotate(glm::mat4(1.0f), glm::radians(-90.0f), {0, 1, 0})}}) {
        SCOPED_TRACE(name);
        Mesh r = m;
        for (auto& p : r.positions) p = glm::vec3(rot * glm::vec4(p, 1.0f));
        for (auto& n : r.normals) n = glm::vec3(rot * glm::vec4(n, 0.0f));
        const fs::path file = dir / (name + ".obj"), out = dir / ("out_" + name);
        write_file_atomic(file.string(), obj_text(r.positions, r.normals, r.indices));
        ASSERT_EQ(test::cli({"run", "--mesh", file.string(), "--model", "match", "--backend", "cpu", "--no-render",
                             "--frames", "24", "--dt", "0.5", "-q", "--out", out.string()}),
                  0);
        const json s = read_summary(out);
        EXPECT_LT(std::abs(s["per_frame"][0]["tip_angle_deg"].get<double>()), 1.0);
        EXPECT_GT(s["final"]["tip_angle_deg"].get<double>(), 2.0);
        EXPECT_GT(s["final"]["max_displacement"].get<double>(), 1e-3);
        EXPECT_LT(s["final"]["max_displacement"].get<double>(), 1.0);
        if (name == "y") EXPECT_NEAR(s["camera"]["azimuth_deg"].get<double>(), 0.0, 1.0);  // from +x
        double change = 0;
        for (auto& f : s["per_frame"]) change = std::max(change, f["lattice_change"].get<double>());
        EXPECT_GT(change, 0.0);
        EXPECT_LT(change, 0.2);
    }
    fs::remove_all(dir);
}

// Holes: burnt ≥ 0.5 is discarded (nothing drawn when all is burnt), the edge follows the
// interpolated iso-line (about half the stick drawn for a 0→1 ramp along it, though its
// triangles are long), and a glowing rim lies just inside it.
TEST(AppGpu, RendererCutsHolesWhereBurntAway) {
    SIMFFD_REQUIRE_VULKAN();
    auto ctx = vk::Context::create_headless();
    const Mesh m = make_matchstick(400);
    Renderer r(ctx, 320, 96, m.indices, m.positions.size());
    r.set_camera(look_at_sphere({2.5f, 0.0f, 0.0f}, 1.0f, -90.0f, 10.0f, 35.0f, 320.0f / 96.0f));
    auto v = r.vertices();
    for (std::size_t i = 0; i < m.positions.size(); ++i)
        for (int c = 0; c < 3; ++c) v[6 * i + c] = m.positions[i][c], v[6 * i + 3 + c] = m.normals[i][c];
    for (auto& c : r.colors()) c = VertexColor{0xff808080u, 0xff000000u};
    int dumped = 0;  // SIMFFD_TEST_DUMP=DIR writes the three pictures there
    auto draw = [&](auto burnt_of) {
        auto b = r.burnt();
        for (std::size_t i = 0; i < m.positions.size(); ++i) b[i] = burnt_of(m.positions[i]);
        Image im;
        r.render(nullptr, im);
        if (const char* dump = std::getenv("SIMFFD_TEST_DUMP")) write_png(std::string(dump) + "/holes_" + std::to_string(++dumped) + ".png", im);
        std::size_t lit = 0, orange = 0;
        for (std::size_t i = 0; i < im.rgba.size(); i += 4) {
            lit += im.rgba[i] > 40 || im.rgba[i + 1] > 40;
            orange += im.rgba[i] > 200 && im.rgba[i + 2] < 90;
        }
        return std::pair{lit, orange};
    };
    const auto [whole, whole_orange] = draw([](glm::vec3) { return 0.0f; });
    const auto [none, none_orange] = draw([](glm::vec3) { return 1.0f; });
    const auto [half, half_orange] = draw([](glm::vec3 p) { return std::clamp(p.x / 5.0f, 0.0f, 1.0f); });
    EXPECT_GT(whole, 500u);
    EXPECT_EQ(whole_orange, 0u);
    EXPECT_EQ(none, 0u);
    EXPECT_GT(half, whole * 35 / 100);
    EXPECT_LT(half, whole * 65 / 100);
    EXPECT_GT(half_orange, 10u) << "no glowing rim inside the hole's edge";
}

TEST(AppExport, TrianglesBurntAwayAreLeftOutOfExportedMeshes) {
    const std::vector<std::uint32_t> idx = {0, 1, 2, 1, 2, 3, 2, 3, 4};
    const std::vector<float> burnt = {0.0f, 0.6f, 0.9f, 1.0f, 0.5f};
    EXPECT_EQ(kept_triangles(idx, burnt), (std::vector<std::uint32_t>{0, 1, 2}));
    EXPECT_EQ(kept_triangles(idx, std::vector<float>(5, 0.49f)), idx);
}

TEST(AppExport, AnimationFramesAreBoundedByTheMemoryBudget) {
    const Mesh m = make_matchstick(1000);
    const std::size_t nv = m.positions.size();
    // A budget of 10 frames' targets over 95 frames: every 10th frame and the last.
    AnimationExport a(m.positions, m.normals, m.indices, 95, 24.0, 10 * 16 * nv);
    std::vector<std::uint32_t> colors(nv, 0xff808080u);
    int stored = 0;
    for (int f = 0; f < 95; ++f)
        if (a.wants(f)) a.add_frame(f, m.positions, colors, {}), ++stored;
    EXPECT_EQ(a.stride(), 10);
    EXPECT_EQ(stored, 11);
    EXPECT_TRUE(a.wants(94));
    EXPECT_LE(a.bytes(), 11 * 16 * nv + 28 * nv + 4 * m.indices.size() + 11 * 4 + 11 * 11 * 4);
}

TEST(AppProgress, PlainLinesEveryTenPercentOffATerminalAndAnEtaOnOne) {
    for (bool terminal : {false, true}) {
        std::FILE* f = std::tmpfile();
        ASSERT_NE(f, nullptr);
        {
            Progress p(true, terminal, f);
            for (int i = 1; i <= 40; ++i) p(i, 40);
        }
        std::rewind(f);
        std::string text;
        for (int c; (c = std::fgetc(f)) != EOF;) text.push_back(char(c));
        std::fclose(f);
        const auto lines = std::count(text.begin(), text.end(), '\n');
        if (terminal) {
            EXPECT_EQ(lines, 1);
            EXPECT_EQ(std::count(text.begin(), text.end(), '\r'), 40);
        } else {
            EXPECT_EQ(lines, 10) << text;
            EXPECT_NE(text.find("simffd: 4/40 frames (10%)"), std::string::npos) << text;
            EXPECT_NE(text.find("simffd: 40/40 frames (100%)"), std::string::npos) << text;
        }
        EXPECT_NE(text.find("ETA"), std::string::npos);
    }
    EXPECT_EQ(Progress::duration(75), "1 min 15 s");
}

// Blender's glTF importer reads animation.glb whole: every vertex, a shape key per frame
// and a weight keyframe per frame, and the evaluated mesh moves. Skipped without the
// `blender` program (optional: Debian's blender package is large and not in install-deps).
TEST(AppExport, BlenderImportsTheAnimation) {
    if (!have_program("blender")) GTEST_SKIP() << "no blender";
    auto dir = test::temp_dir("blender");
    ASSERT_EQ(test::cli({"run", "match", "--backend", "cpu", "--no-render", "--vertices", "800", "--frames", "6",
                         "--dt", "1", "-q", "--out", (dir / "out").string()}),
              0);
    const json s = read_summary(dir / "out");
    const fs::path script = dir / "check.py", log = dir / "log.txt";
    write_file_atomic(script.string(), R"(import sys
import numpy
numpy.bool = bool  # Debian 12: numpy 1.24 dropped the alias Blender 3.4's importer uses
import bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=sys.argv[sys.argv.index("--") + 1])
o = [o for o in bpy.data.objects if o.type == 'MESH'][0]
keys = o.data.shape_keys
act = keys.animation_data.action
print("RESULT", len(o.data.vertices), len(keys.key_blocks), len(act.fcurves[0].keyframe_points))
bpy.context.scene.frame_set(5)
ev = o.evaluated_get(bpy.context.evaluated_depsgraph_get()).to_mesh()
print("MOVED", max((ev.vertices[i].co - o.data.vertices[i].co).length for i in range(len(ev.vertices))))
)");
    const std::string cmd = "blender -b --python " + script.string() + " -- " + (dir / "out" / "animation.glb").string() +
                            " >" + log.string() + " 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << test::read_text(log);
    const std::string text = test::read_text(log);
    std::size_t vertices = 0, keys = 0, keyframes = 0;
    double moved = 0;
    const auto r = text.find("RESULT "), m = text.find("MOVED ");
    ASSERT_NE(r, std::string::npos) << text;
    ASSERT_NE(m, std::string::npos) << text;
    std::istringstream(text.substr(r + 7)) >> vertices >> keys >> keyframes;
    std::istringstream(text.substr(m + 6)) >> moved;
    EXPECT_EQ(vertices, s["mesh"]["vertices"].get<std::size_t>());
    EXPECT_EQ(keys, 7u);  // the basis and one per frame
    EXPECT_EQ(keyframes, 6u);
    EXPECT_GT(moved, 1e-3);
    fs::remove_all(dir);
}

TEST(AppImage, ContactSheetLabelsDrawLightTextOnADarkBoxInTheTopLeftCorner) {
    Image im;
    im.width = 240, im.height = 160;
    im.rgba.assign(std::size_t(im.width) * im.height * 4, 200);
    const std::string text = "frame 12  t = 6.00 s";
    ASSERT_GT(text_width(text), 60);
    label(im, text, 2);
    auto px = [&](int x, int y) { return im.rgba[(std::size_t(y) * im.width + x) * 4]; };
    std::size_t light = 0, dark = 0;
    for (int y = 0; y < 30; ++y)
        for (int x = 0; x < 2 * text_width(text); ++x) light += px(x, y) > 220, dark += px(x, y) < 60;
    EXPECT_GT(light, 100u) << "no text";
    EXPECT_GT(dark, 1000u) << "no dark box behind the text";
    EXPECT_EQ(px(im.width - 1, im.height - 1), 200) << "drawn outside the corner";
}

}  // namespace
