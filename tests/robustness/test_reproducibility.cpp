// The same inputs give bit-identical outputs: across runs, across CPU thread counts of the
// whole pipeline (burn + CpuDeformer), and across lavapipe's LP_NUM_THREADS (Vulkan deformer
// and renderer). Compares every exported mesh and image byte for byte, and the summary's
// per-frame metrics. (tests/core and tests/gpu check the deformers alone.)
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "app_test_util.hpp"
#include "robustness_util.hpp"

namespace {

using namespace simffd;
using simffd::robustness::describe;
using simffd::robustness::ProcessOptions;
using simffd::robustness::ProcessResult;
using simffd::robustness::snapshot;
namespace fs = std::filesystem;
using nlohmann::json;

// Every file of the run but summary.json (timings differ), and the summary's results.
struct RunOutput {
    std::map<std::string, std::string> files;
    json per_frame, final_values, mesh;
};

RunOutput collect(const fs::path& out) {
    RunOutput r;
    r.files = snapshot(out);
    const json s = json::parse(r.files.at("summary.json"));
    r.files.erase("summary.json");
    r.per_frame = s["per_frame"];
    r.final_values = s["final"];
    r.mesh = s["mesh"];
    return r;
}

void expect_identical(const RunOutput& a, const RunOutput& b, const std::string& what) {
    SCOPED_TRACE(what);
    ASSERT_EQ(a.files.size(), b.files.size());
    for (auto& [name, bytes] : a.files) {
        auto it = b.files.find(name);
        ASSERT_NE(it, b.files.end()) << name << " missing";
        EXPECT_TRUE(bytes == it->second) << name << " differs";
    }
    EXPECT_EQ(a.per_frame, b.per_frame);
    EXPECT_EQ(a.final_values, b.final_values);
    EXPECT_EQ(a.mesh, b.mesh);
}

TEST(Reproducibility, CpuPipelineBitIdenticalAcrossRunsAndThreadCounts) {
    const fs::path dir = app::test::temp_dir("rob_repro_cpu");
    std::vector<RunOutput> outputs;
    const std::vector<std::pair<int, int>> threads = {{1, 1}, {2, 2}, {1, 2}, {2, 1}, {2, 2}};
    for (auto [deformer_threads, burn_threads] : threads) {
        const std::string tag = std::to_string(deformer_threads) + "_" + std::to_string(burn_threads);
        const fs::path scene = dir / ("scene_" + tag + ".json");
        robustness::write_bytes(scene, json{{"model", "sheet"},
                                            {"mesh", {{"target_vertices", 3000}}},
                                            {"deformer", {{"threads", deformer_threads},
                                                          {"sheet", {{"axis_policy", "random"}, {"seed", 3}}}}},
                                            {"burn", {{"threads", burn_threads}}},
                                            {"run", {{"frames", 6}, {"dt", 0.5}, {"seed", 11}}}}
                                           .dump());
        const fs::path out = dir / ("out_" + std::to_string(outputs.size()));
        const ProcessResult r = robustness::simffd(
            {"run", scene.string(), "--backend", "cpu", "--no-render", "--export-meshes", "-q", "--out", out.string()});
        ASSERT_TRUE(r.exited_with(0)) << describe(r);
        outputs.push_back(collect(out));
    }
    // 6 meshes, animation.glb, per_frame.csv, plots.gp (and plots.png with gnuplot).
    ASSERT_EQ(outputs[0].files.count("meshes/frame_0005.obj"), 1u);
    ASSERT_EQ(outputs[0].files.count("animation.glb"), 1u);
    EXPECT_NE(outputs[0].files.at("meshes/frame_0000.obj"), outputs[0].files.at("meshes/frame_0005.obj"))
        << "premise: the sheet moves";
    for (std::size_t i = 1; i < outputs.size(); ++i)
        expect_identical(outputs[0], outputs[i],
                         "deformer/burn threads " + std::to_string(threads[i].first) + "/" +
                             std::to_string(threads[i].second) + " vs 1/1");
}

TEST(ReproducibilityGpu, VulkanRunBitIdenticalAcrossRunsAndDriverThreadCounts) {
    SIMFFD_REQUIRE_VULKAN();
    const fs::path dir = app::test::temp_dir("rob_repro_vk");
    std::vector<RunOutput> outputs;
    const char* lp_threads[] = {"1", "2", "2"};
    for (const char* lp : lp_threads) {
        const fs::path out = dir / ("out_" + std::to_string(outputs.size()));
        ProcessOptions o;
        o.env["LP_NUM_THREADS"] = lp;
        const ProcessResult r = robustness::simffd({"run", "match", "--vertices", "2000", "--frames", "5", "--dt", "0.6",
                                                    "--width", "96", "--height", "64", "--export-meshes", "-q", "--out",
                                                    out.string()},
                                                   o);
        ASSERT_TRUE(r.exited_with(0)) << describe(r);
        outputs.push_back(collect(out));
    }
    ASSERT_EQ(outputs[0].files.count("meshes/frame_0004.obj"), 1u);
    ASSERT_EQ(outputs[0].files.count("frames/frame_0004.png"), 1u);
    ASSERT_EQ(outputs[0].files.count("contact_sheet.png"), 1u);
    EXPECT_NE(outputs[0].files.at("meshes/frame_0000.obj"), outputs[0].files.at("meshes/frame_0004.obj"))
        << "premise: the match moves";
    expect_identical(outputs[0], outputs[1], "LP_NUM_THREADS 1 vs 2");
    expect_identical(outputs[1], outputs[2], "two runs with LP_NUM_THREADS 2");
}

}  // namespace
