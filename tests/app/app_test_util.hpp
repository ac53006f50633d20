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

// A fresh, empty directory for one test.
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
