// `simffd run --mesh FILE --model metal` on the CPU backend: a file is scaled and centred, not
// rotated, so a bar standing along z (parallel to gravity) carries no bending moment and can
// never sag — the run warns on stderr and says so in summary.json `notes`; the same bar lying
// along x does not warn.
#include <filesystem>

#include <glm/gtc/matrix_transform.hpp>
#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "app_test_util.hpp"
#include "image.hpp"
#include "mesh_io.hpp"

namespace {

namespace fs = std::filesystem;
using namespace simffd;
using namespace simffd::app;
using nlohmann::json;

struct Outcome {
    int code = -1;
    std::string err;
    json summary;
};

Outcome run_bar(const fs::path& dir, const std::string& name, const glm::mat4& rotation) {
    Mesh bar = make_bar(800);
    for (glm::vec3& p : bar.positions) p = glm::vec3(rotation * glm::vec4(p, 1.0f));
    for (glm::vec3& n : bar.normals) n = glm::vec3(rotation * glm::vec4(n, 0.0f));
    const fs::path file = dir / (name + ".obj"), out = dir / ("out_" + name);
    write_file_atomic(file.string(), obj_text(bar.positions, bar.normals, bar.indices));
    Outcome o;
    ::testing::internal::CaptureStderr();
    o.code = test::cli({"run", "--mesh", file.string(), "--model", "metal", "--backend", "cpu", "--no-render",
                        "--frames", "2", "-q", "--out", out.string()});
    o.err = ::testing::internal::GetCapturedStderr();
    if (o.code == 0) o.summary = json::parse(test::read_text(out / "summary.json"));
    return o;
}

bool notes_mention(const json& summary, const std::string& text) {
    for (const auto& n : summary["notes"])
        if (n.get<std::string>().find(text) != std::string::npos) return true;
    return false;
}

TEST(MetalRun, AVerticalBarWarnsThatItCannotSag) {
    auto dir = test::temp_dir("metal_vertical");
    const char* warning = "gravity is along the bar, so no cell carries a bending moment";
    const Outcome vertical = run_bar(dir, "vertical", glm::rotate(glm::mat4(1.0f), glm::radians(-90.0f), {0, 1, 0}));
    ASSERT_EQ(vertical.code, 0) << vertical.err;
    EXPECT_NE(vertical.err.find(std::string("simffd: warning: metal: ") + warning), std::string::npos) << vertical.err;
    EXPECT_TRUE(notes_mention(vertical.summary, warning)) << vertical.summary["notes"].dump();
    const Outcome lying = run_bar(dir, "lying", glm::mat4(1.0f));
    ASSERT_EQ(lying.code, 0) << lying.err;
    EXPECT_EQ(lying.err.find(warning), std::string::npos) << lying.err;
    EXPECT_FALSE(notes_mention(lying.summary, warning)) << lying.summary["notes"].dump();
}

}  // namespace
