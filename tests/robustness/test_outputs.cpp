// Output files: a run that fails (before or midway) never leaves a truncated PNG/OBJ/JSON
// where a good one is expected, never leaves temporary files behind, and never replaces a
// good summary.json with a partial one.
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <unistd.h>

#include "app_test_util.hpp"
#include "mesh_io.hpp"
#include "robustness_util.hpp"

namespace {

using namespace simffd;
using simffd::robustness::contains;
using simffd::robustness::describe;
using simffd::robustness::ProcessOptions;
using simffd::robustness::ProcessResult;
using simffd::robustness::snapshot;
using simffd::robustness::temp_files;
namespace fs = std::filesystem;

constexpr const char* kVertices = "800";

std::vector<std::string> cpu_run(const fs::path& out, int frames, bool meshes = true) {
    std::vector<std::string> a = {"run", "match", "--backend", "cpu", "--no-render", "--vertices", kVertices,
                                  "--frames", std::to_string(frames), "--dt", "0.5", "-q", "--out", out.string()};
    if (meshes) a.push_back("--export-meshes");
    return a;
}

// A complete exported frame: every vertex and every face, ending with a newline.
::testing::AssertionResult complete_obj(const fs::path& p, std::size_t vertices) {
    const std::string text = robustness::read_bytes(p);
    if (text.empty() || text.back() != '\n') return ::testing::AssertionFailure() << p << " is truncated";
    const Mesh m = app::parse_obj(text);
    if (m.positions.size() != vertices) return ::testing::AssertionFailure() << p << ": " << m.positions.size() << " vertices";
    if (m.indices.empty() || m.indices.size() % 3) return ::testing::AssertionFailure() << p << ": bad faces";
    return ::testing::AssertionSuccess();
}

::testing::AssertionResult complete_png(const fs::path& p) {
    const std::string b = robustness::read_bytes(p);
    const std::string end = std::string("IEND\xae\x42\x60\x82", 8);
    if (b.size() < 20 || b.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0 || b.compare(b.size() - 8, 8, end) != 0)
        return ::testing::AssertionFailure() << p << " is not a complete PNG (" << b.size() << " bytes)";
    return ::testing::AssertionSuccess();
}

std::size_t vertex_count(const fs::path& out) {
    return nlohmann::json::parse(robustness::read_bytes(out / "summary.json"))["mesh"]["vertices"].get<std::size_t>();
}

class Outputs : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = app::test::temp_dir("rob_out");
        out_ = dir_ / "out";
        const ProcessResult r = robustness::simffd(cpu_run(out_, 4));
        ASSERT_TRUE(r.exited_with(0)) << describe(r);
        old_ = snapshot(out_);
        ASSERT_EQ(old_.count("summary.json"), 1u);
        ASSERT_EQ(old_.count("meshes/frame_0003.obj"), 1u);
        nv_ = vertex_count(out_);
    }
    void TearDown() override {
        std::error_code ec;
        fs::permissions(dir_, fs::perms::all, fs::perm_options::add, ec);
        for (auto& e : fs::recursive_directory_iterator(dir_, ec)) fs::permissions(e.path(), fs::perms::owner_all, fs::perm_options::add, ec);
    }
    fs::path dir_, out_;
    std::map<std::string, std::string> old_;
    std::size_t nv_ = 0;
};

TEST_F(Outputs, BadInputsTouchNothing) {
    robustness::write_bytes(dir_ / "bad.obj", "v 0 0 0\nf 1 1 1\n");
    robustness::write_bytes(dir_ / "bad.json", "{\"run\": {\"frames\": 0}}");
    for (const auto& args : std::vector<std::vector<std::string>>{
             {"run", "--mesh", (dir_ / "bad.obj").string(), "--backend", "cpu", "--no-render", "--export-meshes"},
             {"run", (dir_ / "bad.json").string(), "--backend", "cpu", "--no-render"},
             {"run", "match", "--backend", "cpu", "--no-render", "--dt", "1e30"},
             {"run", "match", "--backend", "cpu", "--no-render", "--frames", "0"}}) {
        std::vector<std::string> a = args;
        a.insert(a.end(), {"-q", "--out", out_.string()});
        SCOPED_TRACE(::testing::PrintToString(a));
        const ProcessResult r = robustness::simffd(a);
        EXPECT_TRUE(r.exited_with(1) || r.exited_with(2)) << describe(r);
        EXPECT_EQ(snapshot(out_), old_) << "a rejected run changed the output directory";
    }
}

TEST_F(Outputs, OutputPathThatIsAFile) {
    const fs::path file = dir_ / "occupied";
    robustness::write_bytes(file, "keep me");
    const ProcessResult r = robustness::simffd(cpu_run(file, 2));
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "cannot create output directory '" + file.string() + "'"));
    EXPECT_EQ(robustness::read_bytes(file), "keep me");
    EXPECT_TRUE(temp_files(dir_).empty());
}

// The output directory is not writable (as root: the CLI runs as nobody): the run fails
// naming the file, and the earlier run's files are all still there, unchanged.
TEST_F(Outputs, UnwritableOutputDirectoryKeepsTheEarlierRun) {
    for (const fs::path& p : {out_, out_ / "meshes"})
        fs::permissions(p, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                               fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
    fs::permissions(dir_, fs::perms::all);  // nobody may traverse the test dir
    ProcessOptions o;
    o.drop_privileges = true;
    const ProcessResult r = robustness::simffd(cpu_run(out_, 4), o);
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "cannot write '" + (out_ / "meshes" / "frame_0000.obj").string() + "'"));
    EXPECT_EQ(snapshot(out_), old_);
    EXPECT_TRUE(temp_files(out_).empty());
}

// Frame 2's name is taken by a directory: frames 0 and 1 are written whole, frame 2 fails,
// no temporary file is left, and the earlier summary.json is kept as it was.
TEST_F(Outputs, FailureMidwayLeavesCompleteFilesOnly) {
    fs::remove(out_ / "meshes" / "frame_0002.obj");
    fs::create_directories(out_ / "meshes" / "frame_0002.obj" / "x");
    const ProcessResult r = robustness::simffd(cpu_run(out_, 4));
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "cannot write '" + (out_ / "meshes" / "frame_0002.obj").string() + "'"));
    EXPECT_TRUE(complete_obj(out_ / "meshes" / "frame_0000.obj", nv_));
    EXPECT_TRUE(complete_obj(out_ / "meshes" / "frame_0001.obj", nv_));
    EXPECT_FALSE(fs::exists(out_ / "meshes" / "frame_0003.obj")) << "a stale frame of the earlier run is left";
    EXPECT_EQ(robustness::read_bytes(out_ / "summary.json"), old_["summary.json"]);
    EXPECT_TRUE(temp_files(out_).empty()) << ::testing::PrintToString(temp_files(out_));
}

// Writes that fail for lack of space (RLIMIT_FSIZE: a file may not grow past the limit).
TEST_F(Outputs, FailedWritesNeverReplaceAGoodSummary) {
    ProcessOptions o;
    o.file_size_limit = 1024;  // summary.json is several kB
    ProcessResult r = robustness::simffd(cpu_run(out_, 2, false), o);
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "cannot write '" + (out_ / "summary.json").string() + "'"));
    EXPECT_EQ(robustness::read_bytes(out_ / "summary.json"), old_["summary.json"]);
    EXPECT_TRUE(temp_files(out_).empty()) << ::testing::PrintToString(temp_files(out_));

    // A frame larger than the limit: no partial frame appears.
    o.file_size_limit = 16 * 1024;
    r = robustness::simffd(cpu_run(out_, 2), o);
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "frame_0000.obj"));
    for (auto& e : fs::directory_iterator(out_ / "meshes")) ADD_FAILURE() << "left behind: " << e.path();
    EXPECT_EQ(robustness::read_bytes(out_ / "summary.json"), old_["summary.json"]);
    EXPECT_TRUE(temp_files(out_).empty()) << ::testing::PrintToString(temp_files(out_));
}

TEST_F(Outputs, SummaryThatIsADirectoryFailsCleanly) {
    fs::remove(out_ / "summary.json");
    fs::create_directories(out_ / "summary.json" / "x");
    const ProcessResult r = robustness::simffd(cpu_run(out_, 2));
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "summary.json"));
    EXPECT_TRUE(complete_obj(out_ / "meshes" / "frame_0001.obj", nv_));
    EXPECT_TRUE(temp_files(out_).empty());
}

TEST_F(Outputs, StaleFramesOfALongerRunAreRemoved) {
    // And the temporary files of a run killed mid-write; other files are left alone.
    for (const char* name : {"summary.json.tmp123", "meshes/frame_0001.obj.tmp77", "meshes/frame_0009.obj"})
        robustness::write_bytes(out_ / name, "partial");
    robustness::write_bytes(out_ / "notes.tmp1", "mine");
    const ProcessResult r = robustness::simffd(cpu_run(out_, 2));
    ASSERT_TRUE(r.exited_with(0)) << describe(r);
    EXPECT_TRUE(complete_obj(out_ / "meshes" / "frame_0001.obj", nv_));
    EXPECT_FALSE(fs::exists(out_ / "meshes" / "frame_0002.obj"));
    EXPECT_FALSE(fs::exists(out_ / "meshes" / "frame_0003.obj"));
    EXPECT_FALSE(fs::exists(out_ / "meshes" / "frame_0009.obj"));
    EXPECT_EQ(nlohmann::json::parse(robustness::read_bytes(out_ / "summary.json"))["frames"], 2);
    EXPECT_EQ(temp_files(out_), std::vector<std::string>{(out_ / "notes.tmp1").string()});
}

// The rendering path (needs Vulkan): PNG frames and the contact sheet.
TEST(OutputsGpu, RenderedRunFailingAtTheContactSheetKeepsTheSummaryAndWholeFrames) {
    SIMFFD_REQUIRE_VULKAN();
    const fs::path out = app::test::temp_dir("rob_out_gpu") / "out";
    const std::vector<std::string> run = {"run", "match", "--vertices", kVertices, "--frames", "3", "--dt", "0.5",
                                          "--width", "64", "--height", "48", "-q", "--out", out.string()};
    ProcessOptions o;
    o.env["SIMFFD_VALIDATION"] = "1";
    ProcessResult r = robustness::simffd(run, o);
    ASSERT_TRUE(r.exited_with(0)) << describe(r);
    const std::string summary = robustness::read_bytes(out / "summary.json");
    EXPECT_EQ(nlohmann::json::parse(summary)["validation_messages"], 0);

    fs::remove(out / "contact_sheet.png");
    fs::create_directories(out / "contact_sheet.png" / "x");
    r = robustness::simffd(run, o);
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "cannot write '" + (out / "contact_sheet.png").string() + "'"));
    for (int f = 0; f < 3; ++f) EXPECT_TRUE(complete_png(out / "frames" / ("frame_000" + std::to_string(f) + ".png")));
    EXPECT_EQ(robustness::read_bytes(out / "summary.json"), summary);
    EXPECT_TRUE(temp_files(out).empty());

    // A PNG that cannot be written whole: no partial PNG.
    fs::remove_all(out / "contact_sheet.png");
    o.file_size_limit = 2000;
    r = robustness::simffd({"run", "match", "--vertices", kVertices, "--frames", "2", "--width", "256", "--height",
                            "192", "-q", "--out", out.string()},
                           o);
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "frame_0000.png"));
    for (auto& e : fs::directory_iterator(out / "frames")) EXPECT_TRUE(complete_png(e.path()));
    EXPECT_EQ(robustness::read_bytes(out / "summary.json"), summary);
    EXPECT_TRUE(temp_files(out).empty());
}

}  // namespace
