// `simffd run highlight` end to end on a Vulkan device, small: verify passes, the mesh
// moves visibly, the top (high field) grows and the bottom shrinks; the keep-bounds mode
// keeps the mesh in its rest box; a user mesh with --field curvature runs; a bad field
// file is a clear error (exit 1) before any output.
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "app_test_util.hpp"
#include "mesh_io.hpp"

namespace {

namespace fs = std::filesystem;
using namespace simffd;
using namespace simffd::app;
using nlohmann::json;

std::vector<std::string> small(const std::string& what, const fs::path& out) {
    return {"run", what, "--vertices", "1500", "--frames", "12", "--dt", "0.8", "--width", "96",
            "--height", "64", "--verify", "--export-meshes", "-q", "--out", out.string()};
}

struct Box {
    glm::vec3 lo{1e30f}, hi{-1e30f};
};
Box box_of(const std::vector<glm::vec3>& p) {
    Box b;
    for (const glm::vec3& x : p) b.lo = glm::min(b.lo, x), b.hi = glm::max(b.hi, x);
    return b;
}
// The box's width (x) in the top and bottom fifths of the rest heights.
glm::vec2 widths(const std::vector<glm::vec3>& world, const std::vector<glm::vec3>& rest, const Box& r) {
    float w[2][2] = {{1e30f, -1e30f}, {1e30f, -1e30f}};
    for (std::size_t v = 0; v < rest.size(); ++v) {
        const float t = (rest[v].z - r.lo.z) / (r.hi.z - r.lo.z);
        const int band = t > 0.8f ? 0 : t < 0.2f ? 1 : -1;
        if (band < 0) continue;
        w[band][0] = std::min(w[band][0], world[v].x), w[band][1] = std::max(w[band][1], world[v].x);
    }
    return {w[0][1] - w[0][0], w[1][1] - w[1][0]};
}

TEST(AppHighlight, RunVerifiesGrowsTheTopAndShrinksTheBottom) {
    SIMFFD_REQUIRE_VULKAN();
    const fs::path out = test::temp_dir("highlight_run");
    ASSERT_EQ(test::cli(small("highlight", out)), 0);
    const json s = json::parse(test::read_text(out / "summary.json"));
    EXPECT_TRUE(s["verify"]["passed"].get<bool>());
    EXPECT_EQ(s["inverted_tets"]["max"], 0);
    EXPECT_EQ(s["highlight"]["field"], "height");
    EXPECT_GT(s["highlight"]["volume_ratio_high_low"].get<double>(), 2.0);
    EXPECT_GT(s["final"]["max_displacement"].get<double>(), 0.05);  // visible: 5% of the diagonal
    const auto rest = test::read_obj_positions(out / "meshes" / "frame_0000.obj");
    const auto last = test::read_obj_positions(out / "meshes" / "frame_0011.obj");
    ASSERT_EQ(rest.size(), last.size());
    // frame 0 has moved a little already (one step of the ramp): compare both to it.
    const Box r = box_of(rest);
    const glm::vec2 w0 = widths(rest, rest, r), w1 = widths(last, rest, r);
    EXPECT_GT(w1.x, 1.1f * w0.x);  // the top (high) widened
    EXPECT_LT(w1.y, 0.9f * w0.y);  // the bottom (low) narrowed
}

TEST(AppHighlight, KeepBoundsKeepsTheBoxAndUserMeshesTakeCurvature) {
    SIMFFD_REQUIRE_VULKAN();
    const fs::path dir = test::temp_dir("highlight_bounds");
    // The built-in scene in keep-bounds mode, from a scene file.
    json scene = json::parse(R"({"model": "highlight", "deformer": {"highlight": {"keep_bounds": true}}})");
    std::ofstream(dir / "scene.json") << scene.dump();
    auto args = small((dir / "scene.json").string(), dir / "bounds");
    ASSERT_EQ(test::cli(args), 0);
    const json s = json::parse(test::read_text(dir / "bounds" / "summary.json"));
    EXPECT_TRUE(s["verify"]["passed"].get<bool>());
    // The lattice is fitted with no padding (the fit's floor, 1e-4 of the largest extent):
    // the mesh's box keeps its place to within that on every side (frame 0 has taken one
    // step of the ramp already; its box is the rest box to far less).
    const auto rest = test::read_obj_positions(dir / "bounds" / "meshes" / "frame_0000.obj");
    const auto last = test::read_obj_positions(dir / "bounds" / "meshes" / "frame_0011.obj");
    const Box a = box_of(rest), b = box_of(last);
    const float pad = 2e-4f * 4.5f;  // the ridged sphere's largest extent is about 4.5
    for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(b.lo[i], a.lo[i], pad) << "axis " << i;
        EXPECT_NEAR(b.hi[i], a.hi[i], pad) << "axis " << i;
    }
    EXPECT_GT(s["final"]["max_displacement"].get<double>(), 0.02);  // and it did deform
    // A user mesh (written here) with the curvature field.
    const std::vector<std::string> files = test::write_all_formats(make_sheet(600), dir, "user");
    ASSERT_EQ(test::cli({"run", "--mesh", files[0], "--model", "highlight", "--field", "curvature",
                         "--frames", "3", "--width", "64", "--height", "48", "--verify", "-q", "--out",
                         (dir / "user").string()}), 0);
    const json u = json::parse(test::read_text(dir / "user" / "summary.json"));
    EXPECT_TRUE(u["verify"]["passed"].get<bool>());
    EXPECT_EQ(u["highlight"]["field"], "curvature");
    // A bad field file: one value per vertex of the mesh as the app loads it, one of them
    // NaN, so that only the NaN is wrong: exit 1, a message naming its index, no output.
    const std::size_t vertices = load_mesh(files[0]).positions.size();
    const std::size_t bad_index = vertices / 2;
    {
        std::ofstream bad(dir / "bad.txt");
        for (std::size_t v = 0; v < vertices; ++v) bad << (v == bad_index ? "nan" : "0.5") << "\n";
    }
    ::testing::internal::CaptureStderr();
    const int code = test::cli({"run", "--mesh", files[0], "--model", "highlight", "--field",
                                (dir / "bad.txt").string(), "--frames", "2", "-q", "--out", (dir / "bad").string()});
    const std::string err = ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(code, 1);
    EXPECT_NE(err.find("value " + std::to_string(bad_index) + " is not finite"), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(dir / "bad" / "summary.json"));
}

}  // namespace
