// Output files: DIR is one consistent set (issue 16.4). A run builds its outputs aside and
// swaps them in whole: a run that fails (before or midway) or is killed leaves the earlier
// set exactly as it was and no temporary files once the next run has started; a run never
// leaves an earlier run's frames beside its own summary; two runs on one DIR at once: the
// second fails at once with the lock message.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <csignal>
#include <filesystem>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include "app_test_util.hpp"
#include "image.hpp"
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

// The CLI as a child process that runs until killed; stdout and stderr go to /dev/null.
pid_t start_cli(const std::vector<std::string>& args) {
    std::vector<std::string> a = args;
    a.insert(a.begin(), SIMFFD_CLI_PATH);
    std::vector<char*> argv;
    for (auto& s : a) argv.push_back(s.data());
    argv.push_back(nullptr);
    const pid_t pid = ::fork();
    if (pid == 0) {
        const int null = ::open("/dev/null", O_RDWR);
        ::dup2(null, 0), ::dup2(null, 1), ::dup2(null, 2);
        ::execv(argv[0], argv.data());
        ::_exit(127);
    }
    return pid;
}

void kill_and_reap(pid_t pid) {
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
}

// Waits (up to two minutes, a guard, not a measurement) until `path` exists.
bool wait_for(const fs::path& path) {
    for (int i = 0; i < 1200; ++i) {
        std::error_code ec;
        if (fs::exists(path, ec)) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
}

// The staging directory a run with this pid builds beside `out`.
fs::path staging_of(const fs::path& out, pid_t pid) {
    return out.parent_path() / ("." + out.filename().string() + ".tmp-" + std::to_string(pid));
}

// Entries beside `out` that a run leaves only while it works (staging directories).
std::vector<std::string> staging_dirs(const fs::path& out) {
    std::vector<std::string> found;
    const std::string prefix = "." + out.filename().string() + ".tmp-";
    for (auto& e : fs::directory_iterator(out.parent_path()))
        if (e.path().filename().string().rfind(prefix, 0) == 0) found.push_back(e.path().string());
    return found;
}

// A run that goes on until it is killed (the frames are many and short).
std::vector<std::string> endless_run(const fs::path& out) {
    return {"run", "match", "--backend", "cpu", "--no-render", "--vertices", kVertices, "--frames", "100000",
            "--dt", "0.01", "--export-meshes", "-q", "--out", out.string()};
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
        fs::remove_all(dir_, ec);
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
    EXPECT_TRUE(staging_dirs(file).empty());
}

// The directory the output set lives in is not writable (as root: the CLI runs as nobody):
// the run cannot build its set aside, fails at once with the system's reason, and the
// earlier set is all still there, unchanged.
TEST_F(Outputs, UnwritableParentDirectoryKeepsTheEarlierRun) {
    fs::permissions(dir_, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                              fs::perms::others_read | fs::perms::others_exec);
    ProcessOptions o;
    o.drop_privileges = true;
    const ProcessResult r = robustness::simffd(cpu_run(out_, 4), o);
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "cannot create output directory '" + out_.string() + "'"));
    EXPECT_TRUE(contains(r.err, "Permission denied"));
    EXPECT_EQ(snapshot(out_), old_);
    EXPECT_TRUE(temp_files(dir_).empty()) << ::testing::PrintToString(temp_files(dir_));
}

// A write fails midway (the meshes fit the file-size limit, animation.glb does not): the
// run fails naming the file and the reason, and DIR is the earlier set, byte for byte.
TEST_F(Outputs, FailureMidwayKeepsTheEarlierSet) {
    ProcessOptions o;
    o.file_size_limit = 64 * 1024;  // a mesh of 800 vertices is ~45 kB, the 8-frame glb ~90 kB
    const ProcessResult r = robustness::simffd(cpu_run(out_, 8), o);
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "cannot write '"));
    EXPECT_TRUE(contains(r.err, "animation.glb': File too large"));
    EXPECT_EQ(snapshot(out_), old_);
    EXPECT_TRUE(temp_files(dir_).empty()) << ::testing::PrintToString(temp_files(dir_));
}

// Writes that fail for lack of space (RLIMIT_FSIZE: a file may not grow past the limit).
TEST_F(Outputs, FailedWritesNeverReplaceAGoodSummary) {
    ProcessOptions o;
    o.file_size_limit = 1024;  // every output but the CSV is larger
    ProcessResult r = robustness::simffd(cpu_run(out_, 2, false), o);
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "cannot write '"));
    EXPECT_EQ(snapshot(out_), old_);
    EXPECT_TRUE(temp_files(dir_).empty()) << ::testing::PrintToString(temp_files(dir_));

    // A frame larger than the limit: no partial frame appears.
    o.file_size_limit = 16 * 1024;
    r = robustness::simffd(cpu_run(out_, 2), o);
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "frame_0000.obj': write failed: File too large"));
    EXPECT_EQ(snapshot(out_), old_);
    EXPECT_TRUE(temp_files(dir_).empty()) << ::testing::PrintToString(temp_files(dir_));
}

// Names of the earlier set taken by directories do not matter: the new set is built aside.
TEST_F(Outputs, OddEntriesInTheEarlierSetAreReplaced) {
    fs::remove(out_ / "summary.json");
    fs::create_directories(out_ / "summary.json" / "x");
    fs::remove(out_ / "meshes" / "frame_0001.obj");
    fs::create_directories(out_ / "meshes" / "frame_0001.obj" / "x");
    const ProcessResult r = robustness::simffd(cpu_run(out_, 2));
    ASSERT_TRUE(r.exited_with(0)) << describe(r);
    EXPECT_TRUE(fs::is_regular_file(out_ / "summary.json"));
    EXPECT_TRUE(complete_obj(out_ / "meshes" / "frame_0001.obj", nv_));
    EXPECT_TRUE(temp_files(dir_).empty());
}

TEST_F(Outputs, StaleFramesOfALongerRunAreRemoved) {
    // And the temporary files of a run killed mid-write; files that are not simffd's stay.
    for (const char* name : {"summary.json.tmp123", "meshes/frame_0001.obj.tmp77", "meshes/frame_0009.obj"})
        robustness::write_bytes(out_ / name, "partial");
    robustness::write_bytes(out_ / "notes.tmp1", "mine");
    fs::create_directories(out_ / "my_dir");
    robustness::write_bytes(out_ / "my_dir" / "a.txt", "also mine");
    const ProcessResult r = robustness::simffd(cpu_run(out_, 2));
    ASSERT_TRUE(r.exited_with(0)) << describe(r);
    EXPECT_TRUE(complete_obj(out_ / "meshes" / "frame_0001.obj", nv_));
    EXPECT_FALSE(fs::exists(out_ / "meshes" / "frame_0002.obj"));
    EXPECT_FALSE(fs::exists(out_ / "meshes" / "frame_0003.obj"));
    EXPECT_FALSE(fs::exists(out_ / "meshes" / "frame_0009.obj"));
    EXPECT_EQ(nlohmann::json::parse(robustness::read_bytes(out_ / "summary.json"))["frames"], 2);
    EXPECT_EQ(temp_files(out_), std::vector<std::string>{(out_ / "notes.tmp1").string()});
    EXPECT_EQ(robustness::read_bytes(out_ / "my_dir" / "a.txt"), "also mine");
}

// A run without meshes (or frames) leaves none of the earlier run's beside its summary.
TEST_F(Outputs, RunWithoutMeshesLeavesNoStaleMeshes) {
    const ProcessResult r = robustness::simffd(cpu_run(out_, 2, false));
    ASSERT_TRUE(r.exited_with(0)) << describe(r);
    EXPECT_FALSE(fs::exists(out_ / "meshes")) << "the earlier run's meshes are left beside the new summary";
    EXPECT_EQ(nlohmann::json::parse(robustness::read_bytes(out_ / "summary.json"))["frames"], 2);
    EXPECT_TRUE(fs::is_regular_file(out_ / "animation.glb"));
    EXPECT_TRUE(fs::is_regular_file(out_ / "per_frame.csv"));
}

// A run killed (SIGKILL) while it writes frames: DIR still holds the earlier set, byte for
// byte; the next run removes the killed run's staging directory and succeeds.
TEST_F(Outputs, KilledRunLeavesTheEarlierSetIntact) {
    const pid_t pid = start_cli(endless_run(out_));
    ASSERT_GT(pid, 0);
    const bool started = wait_for(staging_of(out_, pid) / "meshes" / "frame_0002.obj");
    kill_and_reap(pid);
    ASSERT_TRUE(started) << "the run never wrote its third frame";
    EXPECT_EQ(snapshot(out_), old_);
    EXPECT_EQ(staging_dirs(out_).size(), 1u);

    const ProcessResult r = robustness::simffd(cpu_run(out_, 2));
    ASSERT_TRUE(r.exited_with(0)) << describe(r);
    EXPECT_TRUE(staging_dirs(out_).empty()) << ::testing::PrintToString(staging_dirs(out_));
    EXPECT_EQ(nlohmann::json::parse(robustness::read_bytes(out_ / "summary.json"))["frames"], 2);
    EXPECT_FALSE(fs::exists(out_ / "meshes" / "frame_0002.obj"));
}

// Two runs on one DIR at once: the second fails at once (exit 1) naming the lock, and
// changes nothing; the first is unaffected.
TEST_F(Outputs, ConcurrentRunOnTheSameDirectoryFailsWithTheLockMessage) {
    const pid_t pid = start_cli(endless_run(out_));
    ASSERT_GT(pid, 0);
    const bool started = wait_for(staging_of(out_, pid) / "meshes" / "frame_0000.obj");
    const ProcessResult r = started ? robustness::simffd(cpu_run(out_, 2)) : ProcessResult{};
    const bool first_still_running = ::waitpid(pid, nullptr, WNOHANG) == 0;
    kill_and_reap(pid);
    ASSERT_TRUE(started) << "the first run never wrote a frame";
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "output directory '" + out_.string() + "' is in use by another simffd run"));
    EXPECT_TRUE(first_still_running);
    EXPECT_EQ(snapshot(out_), old_);
}

// The rendering path (needs Vulkan): PNG frames, the contact sheet, the video.
TEST(OutputsGpu, RenderedRunFailingKeepsTheEarlierSetAndANonRenderRunDropsItsFrames) {
    SIMFFD_REQUIRE_VULKAN();
    const fs::path dir = app::test::temp_dir("rob_out_gpu"), out = dir / "out";
    const std::vector<std::string> run = {"run", "match", "--vertices", kVertices, "--frames", "3", "--dt", "0.5",
                                          "--width", "64", "--height", "48", "-q", "--out", out.string()};
    ProcessOptions o;
    o.env["SIMFFD_VALIDATION"] = "1";
    ProcessResult r = robustness::simffd(run, o);
    ASSERT_TRUE(r.exited_with(0)) << describe(r);
    const std::string summary = robustness::read_bytes(out / "summary.json");
    EXPECT_EQ(nlohmann::json::parse(summary)["validation_messages"], 0);

    for (int f = 0; f < 3; ++f) EXPECT_TRUE(complete_png(out / "frames" / ("frame_000" + std::to_string(f) + ".png")));
    EXPECT_TRUE(complete_png(out / "contact_sheet.png"));
    const auto old = snapshot(out);

    // A PNG that cannot be written whole: the run fails, the earlier set stays as it was.
    o.file_size_limit = 2000;
    r = robustness::simffd({"run", "match", "--vertices", kVertices, "--frames", "2", "--width", "256", "--height",
                            "192", "-q", "--out", out.string()},
                           o);
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "frame_0000.png': write failed: File too large"));
    EXPECT_EQ(snapshot(out), old);
    EXPECT_TRUE(temp_files(dir).empty());

    // A run without rendering: none of the earlier frames, contact sheet or video is left.
    o.file_size_limit = -1;
    r = robustness::simffd({"run", "match", "--vertices", kVertices, "--frames", "2", "--no-render", "-q", "--out",
                            out.string()},
                           o);
    ASSERT_TRUE(r.exited_with(0)) << describe(r);
    EXPECT_FALSE(fs::exists(out / "frames"));
    EXPECT_FALSE(fs::exists(out / "contact_sheet.png"));
    EXPECT_FALSE(fs::exists(out / "animation.mp4"));
    EXPECT_EQ(nlohmann::json::parse(robustness::read_bytes(out / "summary.json"))["frames"], 2);
    std::error_code ec;
    fs::remove_all(dir, ec);
}

}  // namespace

// A full filesystem for real (issue 16.4): a 1 MiB tmpfs, where root may mount one (CI
// runs as root); skipped with the reason elsewhere. The first run fits; the second, with
// per-frame meshes, runs out of space midway: it fails naming the reason, and the first
// run's set is still there byte for byte.
TEST(OutputsFullDisk, RunThatFillsTheDiskKeepsTheEarlierSet) {
    const fs::path dir = app::test::temp_dir("rob_full");
    const fs::path mnt = dir / "small";
    fs::create_directories(mnt);
    const std::string mount = "mount -t tmpfs -o size=1m simffd_test " + mnt.string() + " 2>/dev/null";
    if (::geteuid() != 0 || std::system(mount.c_str()) != 0) {
        std::printf("skipped: cannot mount a tmpfs here (needs root and mount rights)\n");
        fs::remove_all(dir);
        GTEST_SKIP() << "cannot mount a tmpfs here (needs root and mount rights)";
    }
    struct Unmount {
        fs::path at, dir;
        ~Unmount() {
            const std::string cmd = "umount " + at.string();
            if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "could not unmount %s\n", at.c_str());
            std::error_code ec;
            fs::remove_all(dir, ec);
        }
    } unmount{mnt, dir};
    const fs::path out = mnt / "out";
    const ProcessResult first = robustness::simffd(cpu_run(out, 2, false));
    ASSERT_TRUE(first.exited_with(0)) << describe(first);
    const auto before = snapshot(out);
    const ProcessResult r = robustness::simffd(cpu_run(out, 60, true));  // ~45 kB per frame
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "No space left on device")) << r.err;
    EXPECT_EQ(snapshot(out), before);
    EXPECT_TRUE(staging_dirs(out).empty()) << ::testing::PrintToString(staging_dirs(out));
}

// stb_image_write sizes its buffers with int arithmetic: an image past kMaxPngBytes is
// refused before a pixel is read (issue 16.7), and one just inside is encoded.
TEST(PngEncoder, RefusesImagesBeyondItsIntArithmetic) {
    app::Image huge;
    huge.width = 20000;
    huge.height = 20000;  // (4·w + 1)·h = 1.6 GB of rows; no pixels allocated
    try {
        (void)app::encode_png(huge);
        ADD_FAILURE() << "a 20000² PNG was accepted";
    } catch (const std::runtime_error& e) {  // simffd::Error
        EXPECT_TRUE(contains(e.what(), "beyond the 1024 MiB the encoder handles")) << e.what();
    }
    app::Image small;
    small.width = 3;
    small.height = 2;
    small.rgba.assign(3 * 2 * 4, 0x7f);
    EXPECT_GT(app::encode_png(small).size(), 8u);
}
