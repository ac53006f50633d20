// Helpers for the app tests: temp dirs, running the CLI in-process and as a process,
// writing a test mesh in every supported format, the Vulkan-or-skip rule.
#pragma once

#include <filesystem>
#include <initializer_list>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <simffd/mesh.hpp>

namespace simffd::app::test {

// A fresh, empty directory under the system temp dir, removed with everything in it when
// the object goes out of scope (not by a forked child that never returns to its caller).
class TempDir {
public:
    explicit TempDir(const std::string& name);
    ~TempDir();
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    const std::filesystem::path& path() const { return path_; }
    operator const std::filesystem::path&() const { return path_; }

private:
    std::filesystem::path path_;
    int owner_pid_;
};

// A fresh, empty directory for one test, removed when the test process exits normally
// (gtest_discover_tests runs one test per process). For a narrower lifetime use TempDir.
std::filesystem::path temp_dir(const std::string& name);

// run_cli with these arguments (argv[0] added); returns the exit code.
int cli(std::vector<std::string> args);
// The built executable, as a process; returns its exit status.
int cli_process(const std::string& args);

// True when a Vulkan device exists. Otherwise the caller skips — or, with CI=true, fails.
bool vulkan_available();
#define SIMFFD_REQUIRE_VULKAN()                                                       \
    do {                                                                              \
        if (!::simffd::app::test::vulkan_available()) {                               \
            const char* ci = std::getenv("CI");                                       \
            if (ci && std::string(ci) == "true") FAIL() << "no Vulkan device in CI";  \
            GTEST_SKIP() << "no Vulkan device";                                       \
        }                                                                             \
    } while (0)

// Writes `mesh` as <dir>/<stem>.<ext> for ext in obj, ply, stl, off, gltf; returns the paths.
std::vector<std::string> write_all_formats(const Mesh& mesh, const std::filesystem::path& dir,
                                           const std::string& stem);

std::string read_text(const std::filesystem::path& path);
// Positions of an exported frame mesh.
std::vector<glm::vec3> read_obj_positions(const std::filesystem::path& path);

}  // namespace simffd::app::test
