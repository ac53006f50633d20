// Mesh files: every supported format loads (and welds); malformed and empty files give an
// error and a non-zero exit code, never a crash.
#include <algorithm>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include <simffd/error.hpp>

#include "app_test_util.hpp"
#include "mesh_io.hpp"

namespace {

using namespace simffd;
using namespace simffd::app;
namespace fs = std::filesystem;

TEST(MeshIo, EveryFormatLoadsTheSameMesh) {
    auto dir = test::temp_dir("formats");
    Mesh m = make_matchstick(400);
    for (const std::string& path : test::write_all_formats(m, dir, "stick")) {
        SCOPED_TRACE(path);
        Mesh loaded;
        ASSERT_NO_THROW(loaded = load_mesh(path));
        EXPECT_EQ(loaded.indices.size(), m.indices.size());
        // STL has no shared vertices; JoinIdenticalVertices welds them back.
        EXPECT_EQ(loaded.positions.size(), m.positions.size());
        glm::vec3 lo(1e30f), hi(-1e30f);
        for (auto& p : loaded.positions) lo = glm::min(lo, p), hi = glm::max(hi, p);
        EXPECT_NEAR(lo.x, 0.0f, 1e-4f);
        EXPECT_NEAR(hi.x, 5.0f, 1e-4f);
        EXPECT_EQ(loaded.normals.size(), loaded.positions.size());
    }
}

TEST(MeshIo, SampleModelsLoad) {
    const fs::path models = SIMFFD_ASSIMP_MODELS;
    if (!fs::exists(models)) GTEST_SKIP() << "assimp-testmodels not installed";
    for (const char* f : {"OBJ/box.obj", "PLY/cube.ply", "PLY/cube_binary.ply", "STL/Spider_binary.stl",
                          "OFF/Cube.off", "glTF2/BoxTextured-glTF/BoxTextured.gltf"}) {
        SCOPED_TRACE(f);
        if (!fs::exists(models / f)) continue;
        Mesh m;
        ASSERT_NO_THROW(m = load_mesh((models / f).string()));
        EXPECT_GT(m.indices.size(), 0u);
    }
}

TEST(MeshIo, NormalizeFitsTheBuiltinSize) {
    Mesh m = make_sheet(100);
    normalize_mesh(m, 5.0f, {2.5f, 0.0f, 0.0f});
    glm::vec3 lo(1e30f), hi(-1e30f);
    for (auto& p : m.positions) lo = glm::min(lo, p), hi = glm::max(hi, p);
    EXPECT_NEAR(hi.x - lo.x, 5.0f, 1e-4f);
    EXPECT_NEAR(0.5f * (hi.x + lo.x), 2.5f, 1e-4f);
}

TEST(MeshIo, ObjRoundTrip) {
    Mesh m = make_matchstick(200);
    Mesh back = parse_obj(obj_text(m.positions, m.normals, m.indices));
    ASSERT_EQ(back.positions.size(), m.positions.size());
    EXPECT_EQ(back.indices, m.indices);
    for (std::size_t i = 0; i < m.positions.size(); ++i)
        EXPECT_NEAR(glm::length(back.positions[i] - m.positions[i]), 0.0f, 1e-4f);
}

TEST(MeshIo, MalformedAndEmptyFilesFailCleanly) {
    auto dir = test::temp_dir("malformed");
    std::vector<std::string> bad;
    std::ofstream(dir / "empty.obj").close();
    std::ofstream(dir / "garbage.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1 2";
    std::ofstream(dir / "points.off") << "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n";
    std::ofstream(dir / "degenerate.obj") << "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n";
    std::ofstream(dir / "broken.gltf") << "{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [";
    std::ofstream(dir / "noindex.stl") << "solid x\nendsolid x\n";
    for (auto& e : fs::directory_iterator(dir)) bad.push_back(e.path().string());
    bad.push_back((dir / "does_not_exist.obj").string());
    const fs::path invalid = fs::path(SIMFFD_ASSIMP_MODELS) / "invalid";
    if (fs::exists(invalid))
        for (auto& e : fs::directory_iterator(invalid))
            if (e.path().extension() != ".txt") bad.push_back(e.path().string());
    std::sort(bad.begin(), bad.end());
    for (const std::string& f : bad) {
        SCOPED_TRACE(f);
        // assimp's invalid/malformed2.obj is a cube with an empty face line and a missing
        // material: readable, and its readme only asks that nothing crashes.
        const bool readable = fs::path(f).filename() == "malformed2.obj";
        if (!readable) EXPECT_THROW(load_mesh(f), Error);
        // The CLI: a message and exit code 1 (no device needed on this path).
        EXPECT_EQ(test::cli({"run", "--mesh", f, "--backend", "cpu", "--no-render", "--frames", "1", "-q",
                             "--out", (dir / "out").string()}),
                  readable ? 0 : 1);
    }
    // And as a real process: a clean non-zero exit, no crash.
    EXPECT_EQ(test::cli_process("run --mesh " + bad.front() + " --backend cpu --no-render -q --out " +
                                (dir / "out").string()),
              1);
}

TEST(Cli, CpuBackendWithoutRenderingNeedsNoDevice) {
    auto dir = test::temp_dir("cpu_norender") / "out";  // the run's lock file sits beside it
    ASSERT_EQ(test::cli({"run", "match", "--backend", "cpu", "--no-render", "--frames", "3", "--vertices", "600",
                         "--export-meshes", "-q", "--out", dir.string()}),
              0);
    EXPECT_TRUE(fs::exists(dir / "summary.json"));
    EXPECT_TRUE(fs::exists(dir / "meshes" / "frame_0002.obj"));
    EXPECT_FALSE(fs::exists(dir / "frames"));
    EXPECT_NE(test::cli({"run", "match", "--backend", "cpu", "--verify", "-q", "--out", dir.string()}), 0);
}

}  // namespace
