// The option parser's usage errors (issues 15.5, 16.7): one "simffd: " line naming the
// option and the value, exit code 2, nothing written.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "app_test_util.hpp"

namespace {

namespace fs = std::filesystem;
using namespace simffd::app;

struct Outcome {
    int code = -1;
    std::string out, err;
};

Outcome run(const std::vector<std::string>& args) {
    Outcome o;
    ::testing::internal::CaptureStdout();
    ::testing::internal::CaptureStderr();
    o.code = test::cli(args);
    o.err = ::testing::internal::GetCapturedStderr();
    o.out = ::testing::internal::GetCapturedStdout();
    return o;
}

// Runs in a directory of its own, so that a default "out" would show up there.
class CliUsage : public ::testing::Test {
protected:
    void SetUp() override { previous_ = fs::current_path(), fs::current_path(dir_.path()); }
    void TearDown() override { fs::current_path(previous_); }
    bool wrote_nothing() const { return fs::is_empty(dir_.path()); }

    test::TempDir dir_{"cli_usage"};
    fs::path previous_;
};

TEST_F(CliUsage, ParserErrorsArePrefixedUsageErrors) {
    struct Case {
        std::vector<std::string> args;
        std::string message;  // the whole first line of stderr
    };
    const std::vector<Case> cases = {
        {{"run", "match", "--frames", "2.5"}, "simffd: --frames: expected an integer, got '2.5'"},
        {{"run", "match", "--frames", "0"}, "simffd: --frames: must be in 1..100000, got '0'"},
        {{"run", "match", "--frames", "ten"}, "simffd: --frames: expected an integer, got 'ten'"},
        {{"run", "match", "--frames", "99999999999999999999"},
         "simffd: --frames: must be in 1..100000, got '99999999999999999999'"},
        {{"run", "match", "--width", "1e3"}, "simffd: --width: expected an integer, got '1e3'"},
        {{"run", "match", "--seed", "-1"}, "simffd: --seed: must be in 0..4294967295, got '-1'"},
        {{"run", "match", "--dt", "61"}, "simffd: --dt: must be in (0, 60] s, got '61'"},
        {{"run", "match", "--dt", "0"}, "simffd: --dt: must be in (0, 60] s, got '0'"},
        {{"run", "match", "--dt", "1e-50"}, "simffd: --dt: must be in (0, 60] s, got '1e-50'"},
        {{"run", "match", "--dt", "nan"}, "simffd: --dt: expected a finite number, got 'nan'"},
        {{"run", "match", "--out", ""}, "simffd: --out: must not be empty"},
        {{"run", "--mesh", ""}, "simffd: --mesh: must not be empty"},
        {{"run", "--model", "sheet"},
         "simffd: --model applies to --mesh only (the scene's model is its \"model\" key)"},
        {{"run", "match", "--model", "sheet"},
         "simffd: --model applies to --mesh only (the scene's model is its \"model\" key)"},
        {{"run", "match", "--no-such-option"}, "simffd: The following argument was not expected: --no-such-option"},
        {{"scene", "cube"}, "simffd: name: cube not in {match,sheet,highlight,metal}"},
        {{}, "simffd: A subcommand is required"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(::testing::PrintToString(c.args));
        const Outcome o = run(c.args);
        EXPECT_EQ(o.code, 2) << o.err;
        EXPECT_EQ(o.err.substr(0, o.err.find('\n')), c.message);
        EXPECT_EQ(o.out, "");
        EXPECT_TRUE(wrote_nothing());
    }
}

TEST_F(CliUsage, HelpAndVersionGoToStdoutWithExitCode0) {
    Outcome o = run({"--help"});
    EXPECT_EQ(o.code, 0);
    EXPECT_NE(o.out.find("Usage:"), std::string::npos);
    EXPECT_EQ(o.err, "");
    o = run({"run", "--help"});
    EXPECT_EQ(o.code, 0);
    EXPECT_NE(o.out.find("--frames INT:1..100000"), std::string::npos) << o.out;
    o = run({"--version"});
    EXPECT_EQ(o.code, 0);
    EXPECT_EQ(o.out.rfind("simffd ", 0), 0u) << o.out;
}

TEST_F(CliUsage, BoundaryValuesAreAccepted) {
    // The upper ends of the ranges run (CPU backend, no rendering: no device needed).
    const Outcome o = run({"run", "match", "--backend", "cpu", "--no-render", "-q", "--vertices", "200",
                           "--frames", "1", "--dt", "60", "--seed", "4294967295", "--out", "o"});
    EXPECT_EQ(o.code, 0) << o.err;
    EXPECT_TRUE(fs::exists(dir_.path() / "o" / "summary.json"));
}

TEST(TempDir, RemovesItsDirectoryAndEverythingInIt) {
    fs::path path;
    {
        test::TempDir dir("tempdir_raii");
        path = dir.path();
        fs::create_directories(path / "a" / "b");
        std::ofstream(path / "a" / "b" / "f.txt") << "x";
        EXPECT_TRUE(fs::exists(path / "a" / "b" / "f.txt"));
    }
    EXPECT_FALSE(fs::exists(path));
}

}  // namespace
