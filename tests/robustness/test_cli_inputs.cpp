// Bad files through the CLI, as a real process: malformed, truncated, empty, binary-garbage
// and enormous-count mesh files (OBJ, PLY, STL, OFF, glTF), assimp's own invalid samples,
// the PLY header that makes assimp loop forever, bad scene JSON and bad options. Each must
// end within a time bound with a clear message on stderr and the documented exit code
// (1 error, 2 usage), no crash, no leftover process and no output written.
#include <cstdlib>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <random>
#include <thread>
#include <string>
#include <vector>

#include <sys/prctl.h>
#include <sys/wait.h>

#include <gtest/gtest.h>

#include <simffd/mesh.hpp>

#include "app_test_util.hpp"
#include "mesh_io.hpp"
#include "robustness_util.hpp"

namespace {

using namespace simffd;
using simffd::robustness::contains;
using simffd::robustness::describe;
using simffd::robustness::ProcessOptions;
using simffd::robustness::ProcessResult;
using simffd::robustness::write_bytes;
namespace fs = std::filesystem;

std::string garbage(std::size_t n, unsigned seed) {
    std::mt19937 rng(seed);
    std::string s(n, '\0');
    for (char& c : s) c = char(rng() & 0xff);
    return s;
}

std::string u32(std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }

// Runs the CPU-only pipeline on `mesh` and checks the failure.
void expect_mesh_rejected(const fs::path& mesh, const std::string& expect, const fs::path& out,
                          double bound_seconds = 30.0, ProcessOptions options = {}) {
    SCOPED_TRACE(mesh.string());
    // A run that would hang is killed at the bound and then fails exited_with (no timing
    // assertion: the bound is a deadline, generous for a loaded machine).
    options.timeout_seconds = bound_seconds;
    const ProcessResult r = robustness::simffd(
        {"run", "--mesh", mesh.string(), "--backend", "cpu", "--no-render", "--frames", "1", "-q", "--out", out.string()},
        options);
    ASSERT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "simffd: error: ")) << describe(r);
    EXPECT_TRUE(contains(r.err, mesh.string())) << "the message names the file";
    EXPECT_TRUE(contains(r.err, expect));
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_FALSE(fs::exists(out)) << "a failed import wrote output";
}

class CliMeshFiles : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = app::test::temp_dir("rob_mesh");
        const Mesh m = make_matchstick(300);
        valid_ = app::test::write_all_formats(m, dir_, "valid");
    }
    fs::path file(const std::string& name, const std::string& bytes) {
        fs::path p = dir_ / name;
        write_bytes(p, bytes);
        return p;
    }
    std::string valid(const std::string& ext) {
        for (auto& p : valid_)
            if (fs::path(p).extension() == ext) return robustness::read_bytes(p);
        return {};
    }
    fs::path out() const { return dir_ / "out"; }
    fs::path dir_;
    std::vector<std::string> valid_;
};

TEST_F(CliMeshFiles, Obj) {
    const std::string v = valid(".obj");
    expect_mesh_rejected(file("empty.obj", ""), "is empty", out());
    expect_mesh_rejected(file("truncated.obj", v.substr(0, v.find("\nf ") / 2)), "contains no faces", out());
    expect_mesh_rejected(file("garbage.obj", garbage(4096, 1)), "mesh file", out());
    expect_mesh_rejected(file("index_out_of_range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99\n"), "mesh file", out());
    expect_mesh_rejected(file("nan.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nv nan 0 0\nf 5 2 3\n"),
                         "mesh file", out());
    expect_mesh_rejected(file("huge.obj", "v 0 0 0\nv 1e39 0 0\nv 0 1 0\nf 1 2 3\n"), "mesh file", out());
    expect_mesh_rejected(file("lines_only.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\nl 2 3\np 1\n"), "mesh file", out());
}

TEST_F(CliMeshFiles, Ply) {
    const std::string header3 = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    expect_mesh_rejected(file("empty.ply", ""), "is empty", out());
    const std::string v = valid(".ply");
    expect_mesh_rejected(file("truncated.ply", v.substr(0, v.size() / 3)), "mesh file", out());
    expect_mesh_rejected(file("enormous.ply", "ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\n"
                                              "property float y\nproperty float z\nend_header\n0 0 0\n"),
                         "promises 4000000000", out());
    expect_mesh_rejected(file("enormous_faces.ply",
                              "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                              "property float y\nproperty float z\nelement face 3000000000\n"
                              "property list uchar int vertex_indices\nend_header\n" + std::string(36, '\0')),
                         "promises 3000000000", out());
    expect_mesh_rejected(file("binary_truncated.ply",
                              "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                              "property float y\nproperty float z\nelement face 1\n"
                              "property list uchar int vertex_indices\nend_header\n" + std::string(5, '\x01')),
                         "mesh file", out());
    expect_mesh_rejected(file("garbage.ply", "ply\n" + garbage(4096, 2)), "mesh file", out());
    expect_mesh_rejected(file("index_out_of_range.ply", header3 + "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"), "mesh file", out());
    expect_mesh_rejected(file("nan.ply", header3 + "0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n"), "mesh file", out());
}

// Issue 16: what the importer would drop silently is an error. An OBJ of 726 triangles in
// three material groups, one face of the first group using a NaN vertex: assimp's
// FindInvalidData removed the whole group (only logging it) and the run went on with the 4
// triangles of the other two, exit 0. Now: exit 1, naming the vertex, its face and value.
std::string grid_obj(int groups_with_nan) {
    std::string text;
    int base = 0;
    auto grid = [&](const char* material, float x0, int n) {
        text += std::string("usemtl ") + material + "\n";
        for (int j = 0; j <= n; ++j)
            for (int i = 0; i <= n; ++i) text += "v " + std::to_string(x0 + i) + " " + std::to_string(j) + " 0\n";
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const int a = base + j * (n + 1) + i + 1, b = a + 1, c = a + n + 1, d = c + 1;
                text += "f " + std::to_string(a) + " " + std::to_string(b) + " " + std::to_string(d) + "\n";
                text += "f " + std::to_string(a) + " " + std::to_string(d) + " " + std::to_string(c) + "\n";
            }
        base += (n + 1) * (n + 1);
    };
    grid("a", 0.0f, 19);  // 722 triangles
    if (groups_with_nan) {
        text += "v nan 0 0\n";
        ++base;
        text += "f 1 2 " + std::to_string(base) + "\n";
    }
    grid("b", 100.0f, 1);
    grid("c", 200.0f, 1);
    return text;
}

TEST_F(CliMeshFiles, InvalidVerticesAreNamedNotDropped) {
    // The same file without the NaN face is fine: 726 triangles.
    EXPECT_EQ(app::load_mesh(file("grid.obj", grid_obj(0)).string()).indices.size(), 3u * 726u);
    expect_mesh_rejected(file("nan_group.obj", grid_obj(1)),
                         "of face 722 (the file's vertex 401, line 1124) is (nan, 0, 0), not finite", out());
    expect_mesh_rejected(file("inf.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n# c\nv 0 -inf 0\nf 1 2 3\nf 1 2 4\n"),
                         "corner 2 of face 1 (the file's vertex 4, line 5) is (0, -inf, 0), not finite", out());
    expect_mesh_rejected(file("beyond.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                            "property float y\nproperty float z\nelement face 1\n"
                                            "property list uchar int vertex_indices\nend_header\n"
                                            "0 0 0\n1 0 0\n0 2e15 0\n3 0 1 2\n"),
                         "vertex 2 of mesh 0, corner 2 of face 0 is (0, 2e+15, 0), beyond ±1e15", out());
    // Identical vertices: FindDegenerates turned the triangle into a point, which was
    // dropped ("No meshes remaining"). Now the message names the triangle and its vertices.
    expect_mesh_rejected(file("identical.obj", "v 1 2 3\nv 1 2 3\nv 1 2 3\nf 1 2 3\n"),
                         "all 1 triangles have zero area; the first, triangle 0, has vertex 0 (1, 2, 3), vertex 0 "
                         "(1, 2, 3), vertex 0 (1, 2, 3) (identical vertices)", out());
    expect_mesh_rejected(file("collinear.stl", "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                                               "vertex 2 0 0\nendloop\nendfacet\nendsolid s\n"),
                         "(on one line)", out());
    // A degenerate triangle beside real ones is kept, not dropped (it drives nothing).
    const Mesh m = app::load_mesh(
        file("one_degenerate.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 0\nf 1 2 3\nf 1 2 4\n").string());
    EXPECT_EQ(m.indices.size(), 6u);
}

// Triangles that assimp's post-processing loses are an error saying how many and why: its
// triangulation gives up on these self-intersecting / non-planar polygons (assimp-testmodels)
// and used to leave out triangles, exit 0.
TEST_F(CliMeshFiles, TrianglesLostInPostProcessingAreAnError) {
    const fs::path lwo = fs::path(SIMFFD_ASSIMP_MODELS) / "LWO" / "LWO2";
    if (!fs::exists(lwo / "concave_self_intersecting.lwo")) {
        // .ci/install-deps installs assimp-testmodels: without it CI is set up wrong.
        if (std::getenv("CI")) FAIL() << "assimp-testmodels not installed (CI=true)";
        GTEST_SKIP() << "assimp-testmodels not installed";
    }
    expect_mesh_rejected(lwo / "concave_self_intersecting.lwo",
                         "the importer's post-processing kept 9 of its 12 triangles (assimp: Failed to triangulate "
                         "polygon (no ear found)", out());
    expect_mesh_rejected(lwo / "nonplanar_polygon.lwo", "kept 11 of its 16 triangles", out());
}

// An ASCII PLY that promises more than it holds: assimp reused the last line past the end
// (a tetrahedron with one face line came back as that triangle twice) and read a short line
// as zeros. Refused, naming the first missing or short element.
TEST_F(CliMeshFiles, AsciiPlyThatPromisesMoreThanItHolds) {
    const std::string tet = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                            "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
                            "0 0 0\n1 0 0\n0 1 0\n0 0 1\n";
    const std::string faces = "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
    EXPECT_EQ(app::load_mesh(file("tet.ply", tet + faces).string()).indices.size(), 12u);
    std::string crlf;
    for (char c : tet + faces) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
    EXPECT_EQ(app::load_mesh(file("tet_crlf.ply", crlf).string()).indices.size(), 12u);
    expect_mesh_rejected(file("one_face.ply", tet + "3 0 2 1\n"),
                         "its header promises 4 face elements, but the data ends before face 1 of 4", out());
    expect_mesh_rejected(file("no_faces.ply", tet), "the data ends before face 0 of 4", out());
    expect_mesh_rejected(file("three_vertices.ply", tet.substr(0, tet.size() - 6)),
                         "the data ends before vertex 3 of 4", out());
    expect_mesh_rejected(file("short_vertex.ply", tet.substr(0, tet.size() - 6) + "0 0\n" + faces),
                         "line 13 (vertex 3 of 4) holds 2 values, fewer than the header's properties need", out());
    expect_mesh_rejected(file("short_face.ply", tet + "3 0 2 1\n3 0 1\n3 0 3 2\n3 1 2 3\n"),
                         "line 15 (face 1 of 4) holds 3 values", out());
    expect_mesh_rejected(file("word.ply", tet + "3 0 2 1\n3 0 1 x\n3 0 3 2\n3 1 2 3\n"),
                         "line 15 (face 1 of 4) holds 'x', not a number", out());
    expect_mesh_rejected(file("blank.ply", tet + "3 0 2 1\n\n\n3 0 3 2\n3 1 2 3\n"), "line 15 (face 1 of 4) holds 0 values",
                         out());
}

// The count guard reads the OFF header the way assimp's loader does: a comment line before
// the counts used to skip it, and this 33-byte file made the importer take 2.35 GB.
TEST_F(CliMeshFiles, OffCountGuardSkipsCommentsLikeTheLoader) {
    expect_mesh_rejected(file("comment.off", "OFF\n# a comment\n100000000 100000000 0\n"),
                         "its header promises 100000000 vertices in 38 bytes", out());
    expect_mesh_rejected(file("comments.off", "# first\n\nOFF # trailing\n#\n\n  # more\n3 100000000 0\n0 0 0\n"),
                         "its header promises 100000000 faces", out());
    expect_mesh_rejected(file("prefixed.off", "NOFF\n# c\n200000000 1 0\n"), "promises 200000000 vertices", out());
    expect_mesh_rejected(file("headerless.off", "# no magic\n300000000 1 0\n"), "promises 300000000 vertices", out());
    // strtoul10 wraps modulo 2^32, as the loader's does: 4294967396 is 100 vertices there.
    expect_mesh_rejected(file("wrapped.off", "OFF\n#\n4294967396 1 0\n"), "promises 100 vertices", out());
    EXPECT_EQ(app::load_mesh(file("ok.off", "OFF\n# a triangle\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").string())
                  .indices.size(), 3u);
}

// tests/fuzz found that this header makes assimp's PLY loader loop forever: the import's
// deadline (SIMFFD_IMPORT_TIMEOUT, here 2 s) turns it into an error, the importer process
// is killed, and the CLI exits 1.
const std::string kPlyThatHangsAssimp =
    "ply\nformat ascii \nproperty float y\nproperty float z\nelement face 1\n"
    "property list uchar int vevtex_indi1.0\nelement" + std::string(100, 'i') +
    " vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\n"
    "property list uchar int texcoordndices\x8a" "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 N\n";

TEST_F(CliMeshFiles, PlyHeaderThatHangsAssimpHitsTheDeadline) {
    ProcessOptions o;
    o.env["SIMFFD_IMPORT_TIMEOUT"] = "2";
    o.timeout_seconds = 60;
    expect_mesh_rejected(file("hang.ply", kPlyThatHangsAssimp), "the importer did not finish within 2 s", out(), 20.0, o);
}

// Issue 16: the importer child used to outlive a killed CLI, spinning forever. Now it has a
// CPU limit of its own (the deadline + 1 s, seen in /proc/PID/limits) and dies with its
// parent. The test process is a subreaper, so the orphaned child becomes its own child and
// its end is observed with waitpid, not guessed from timing; 10 s is a generous bound for
// the kernel's delivery of the parent-death signal.
TEST_F(CliMeshFiles, ImporterDiesWithAKilledCli) {
    ASSERT_EQ(::prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
    struct Unreap {
        ~Unreap() { ::prctl(PR_SET_CHILD_SUBREAPER, 0); }
    } unreap;
    ProcessOptions o;
    o.env["SIMFFD_IMPORT_TIMEOUT"] = "60";
    const fs::path mesh = file("hang.ply", kPlyThatHangsAssimp);
    const int cli = robustness::start_process({SIMFFD_CLI_PATH, "run", "--mesh", mesh.string(), "--backend", "cpu",
                                               "--no-render", "--frames", "1", "-q", "--out", out().string()}, o);
    ASSERT_GT(cli, 0);
    using Clock = std::chrono::steady_clock;
    std::vector<int> importer;
    for (auto until = Clock::now() + std::chrono::seconds(20); importer.empty() && Clock::now() < until;) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        importer = robustness::children_of(cli);
    }
    if (importer.empty()) ::kill(-cli, SIGKILL);
    ASSERT_EQ(importer.size(), 1u) << "the CLI started no importer process";
    const int child = importer[0];
    // The child sets its limit right after fork: wait for it (or give up after 5 s).
    std::string cpu_limit;
    for (auto until = Clock::now() + std::chrono::seconds(5); Clock::now() < until;) {
        cpu_limit = robustness::process_limit(child, "Max cpu time");
        if (cpu_limit.rfind("unlimited", 0) != 0) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_EQ(cpu_limit, "61 62") << "the importer's RLIMIT_CPU (soft, hard)";
    EXPECT_TRUE(robustness::is_alive(child)) << "the importer must still be hanging when its parent is killed";

    ASSERT_EQ(::kill(cli, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(cli, &status, 0), cli);
    // This process is a subreaper: the orphaned importer is our child now. Its parent-death
    // signal must kill it (a survivor hangs until its 61 s CPU limit, past ctest's timeout).
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
        << "the importer (pid " << child << ") was not killed with its parent";
    EXPECT_FALSE(fs::exists(out()));
}

TEST_F(CliMeshFiles, ImportTimeoutVariableIsValidated) {
    const fs::path mesh = file("ok.obj", valid(".obj"));
    for (const char* bad : {"0", "-1", "abc", "nan", "inf", "1e9"}) {
        SCOPED_TRACE(bad);
        ProcessOptions o;
        o.env["SIMFFD_IMPORT_TIMEOUT"] = bad;
        const ProcessResult r = robustness::simffd(
            {"run", "--mesh", mesh.string(), "--backend", "cpu", "--no-render", "--frames", "1", "-q", "--out", out().string()}, o);
        ASSERT_TRUE(r.exited_with(1)) << describe(r);
        EXPECT_TRUE(contains(r.err, "SIMFFD_IMPORT_TIMEOUT"));
    }
}

TEST_F(CliMeshFiles, Stl) {
    expect_mesh_rejected(file("empty.stl", ""), "is empty", out());
    const std::string header(80, 'b');
    expect_mesh_rejected(file("enormous.stl", header + u32(0xfffffff0u) + std::string(50, '\0')),
                         "binary STL promises 4294967280 triangles", out());
    expect_mesh_rejected(file("binary_truncated.stl", header + u32(10) + std::string(100, '\0')),
                         "binary STL promises 10 triangles", out());
    expect_mesh_rejected(file("ascii_truncated.stl", "solid t\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0"),
                         "mesh file", out());
    expect_mesh_rejected(file("garbage.stl", garbage(4096, 3)), "mesh file", out());
    expect_mesh_rejected(file("zero_area.stl", header + u32(1) + std::string(50, '\0')), "mesh file", out());
}

TEST_F(CliMeshFiles, Off) {
    expect_mesh_rejected(file("empty.off", ""), "is empty", out());
    expect_mesh_rejected(file("enormous.off", "OFF\n2000000000 1 0\n0 0 0\n"), "promises 2000000000 vertices", out());
    expect_mesh_rejected(file("enormous_faces.off", "OFF\n3 1000000000 0\n0 0 0\n1 0 0\n0 1 0\n"),
                         "promises 1000000000 faces", out());
    expect_mesh_rejected(file("truncated.off", "OFF\n8 12 0\n0 0 0\n1 0 0\n"), "mesh file", out());
    // assimp clamps the index to the last vertex (after logging an error): still an error.
    expect_mesh_rejected(file("index_out_of_range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n"),
                         "is malformed: OFF: Vertex index is out of range", out());
    expect_mesh_rejected(file("garbage.off", "OFF\n" + garbage(4096, 4)), "mesh file", out());
}

TEST_F(CliMeshFiles, Gltf) {
    const std::string v = valid(".gltf");
    expect_mesh_rejected(file("empty.gltf", ""), "is empty", out());
    expect_mesh_rejected(file("syntax.gltf", "{\"asset\": {\"version\": \"2.0\"}, \"meshes\": ["), "mesh file", out());
    expect_mesh_rejected(file("truncated.gltf", v.substr(0, v.size() / 2)), "mesh file", out());
    expect_mesh_rejected(file("garbage.gltf", garbage(4096, 5)), "mesh file", out());
    expect_mesh_rejected(file("garbage.glb", "glTF" + u32(2) + u32(4096) + garbage(4084, 6)), "mesh file", out());
    // An accessor promising four billion positions in a 36-byte buffer.
    const std::string enormous =
        "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],"
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"mode\":4}]}],"
        "\"buffers\":[{\"byteLength\":36,\"uri\":\"data:application/octet-stream;base64,"
        "AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA\"}],"
        "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36}],"
        "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":4000000000,\"type\":\"VEC3\","
        "\"min\":[0,0,0],\"max\":[1,1,0]}]}";
    expect_mesh_rejected(file("enormous.gltf", enormous), "mesh file", out());
    std::string missing = enormous;
    missing.replace(missing.find("data:"), missing.find("\"}]") - missing.find("data:"), "no_such_buffer.bin");
    missing.replace(missing.find("4000000000"), 10, "3");
    expect_mesh_rejected(file("missing_buffer.gltf", missing), "mesh file", out());
}

TEST_F(CliMeshFiles, NotAMeshFile) {
    expect_mesh_rejected(dir_ / "does_not_exist.obj", "does not exist or is not a file", out());
    expect_mesh_rejected(dir_, "does not exist or is not a file", out());
    expect_mesh_rejected("/dev/zero", "does not exist or is not a file", out());  // would never end
    expect_mesh_rejected(file("mesh.unknownformat", "hello\n"), "cannot read mesh file", out());
}

// assimp-testmodels' invalid/ directory (Debian): every sample is rejected with a message,
// within the bound, as a process. (malformed2.obj is a readable cube: its readme only asks
// that nothing crashes.)
TEST_F(CliMeshFiles, AssimpInvalidSamples) {
    const fs::path invalid = fs::path(SIMFFD_ASSIMP_MODELS) / "invalid";
    if (!fs::exists(invalid)) {
        // .ci/install-deps installs assimp-testmodels: without it CI is set up wrong.
        if (std::getenv("CI")) FAIL() << "assimp-testmodels not installed (CI=true)";
        GTEST_SKIP() << "assimp-testmodels not installed";
    }
    int n = 0;
    for (auto& e : fs::directory_iterator(invalid)) {
        if (e.path().extension() == ".txt") continue;
        SCOPED_TRACE(e.path().string());
        ++n;
        ProcessOptions deadline;
        deadline.timeout_seconds = 30.0;  // a hang is killed and fails the checks below
        const ProcessResult r = robustness::simffd({"run", "--mesh", e.path().string(), "--backend", "cpu",
                                                    "--no-render", "--frames", "1", "-q", "--out", out().string()},
                                                   deadline);
        EXPECT_FALSE(r.timed_out) << describe(r);
        if (e.path().filename() == "malformed2.obj") {
            EXPECT_TRUE(r.exited_with(0)) << describe(r);
            continue;
        }
        EXPECT_TRUE(r.exited_with(1)) << describe(r);
        EXPECT_TRUE(contains(r.err, "simffd: error: mesh file '" + e.path().string() + "'") ||
                    contains(r.err, "simffd: error: cannot read mesh file '" + e.path().string() + "'"))
            << describe(r);
    }
    EXPECT_GE(n, 10);
}

// ---- scene JSON ---------------------------------------------------------------------------

class CliScenes : public ::testing::Test {
protected:
    void SetUp() override { dir_ = app::test::temp_dir("rob_scene"); }
    void expect_rejected(const std::string& name, const std::string& json, const std::string& expect,
                         bool names_scene_file = true) {
        SCOPED_TRACE(name);
        const fs::path p = dir_ / (name + ".json");
        write_bytes(p, json);
        const ProcessResult r = robustness::simffd(
            {"run", p.string(), "--backend", "cpu", "--no-render", "--frames", "1", "-q", "--out", (dir_ / "out").string()});
        ASSERT_TRUE(r.exited_with(1)) << describe(r);
        EXPECT_TRUE(contains(r.err, "simffd: error: ")) << describe(r);
        if (names_scene_file) {
            EXPECT_TRUE(contains(r.err, p.string())) << "the message names the file";
        }
        EXPECT_TRUE(contains(r.err, expect));
        EXPECT_FALSE(fs::exists(dir_ / "out"));
    }
    fs::path dir_;
};

TEST_F(CliScenes, SyntaxErrorsEmptyAndGarbage) {
    expect_rejected("syntax", "{\"run\": {\"frames\": 3}", "is not valid JSON");
    expect_rejected("trailing_comma", "{\"run\": {\"frames\": 3,}}", "is not valid JSON");
    expect_rejected("empty", "", "is not valid JSON");
    expect_rejected("garbage", garbage(2048, 7), "is not valid JSON");
    expect_rejected("nan_literal", "{\"run\": {\"dt\": NaN}}", "is not valid JSON");
    expect_rejected("bad_utf8", "{\"name\": \"\xff\xfe\"}", "is not valid JSON");
    expect_rejected("deep_unbalanced", std::string(100000, '['), "is not valid JSON");
}

TEST_F(CliScenes, WrongTypes) {
    expect_rejected("top_array", "[1, 2, 3]", "the scene must be a JSON object");
    expect_rejected("string_int", R"({"run": {"frames": "3"}})", "run.frames must be an integer");
    expect_rejected("float_int", R"({"run": {"frames": 2.5}})", "run.frames must be an integer");
    expect_rejected("string_float", R"({"run": {"dt": "0.1"}})", "run.dt must be a number");
    expect_rejected("null_float", R"({"burn": {"plume_radius": null}})", "burn.plume_radius must be a number");
    expect_rejected("number_bool", R"({"deformer": {"match": {"instantaneous": 1}}})",
                    "deformer.match.instantaneous must be true or false");
    expect_rejected("number_string", R"({"mesh": {"file": 3}})", "mesh.file must be a string");
    expect_rejected("object_as_number", R"({"burn": 5})", "burn must be an object");
    expect_rejected("short_vec3", R"({"camera": {"target_offset": [1, 2]}})", "camera.target_offset must be [x, y, z]");
    expect_rejected("string_in_vec3", R"({"ignition": {"point": [1, "2", 3]}})", "ignition.point must be [x, y, z] numbers");
    expect_rejected("short_matrix", R"({"deformer": {"object_to_world": [1, 0, 0]}})",
                    "deformer.object_to_world must be 16 numbers");
    expect_rejected("bad_enum", R"({"deformer": {"sheet": {"window": 0}}})",
                    "deformer.sheet.window must be one of: cosine | gaussian");
    expect_rejected("negative_size", R"({"mesh": {"target_vertices": -5}})", "mesh.target_vertices must be a non-negative integer");
    expect_rejected("negative_seed", R"({"run": {"seed": -1}})", "run.seed must be an integer in 0..4294967295");
}

TEST_F(CliScenes, UnknownKeys) {
    expect_rejected("top", R"({"frames": 3})", "unknown key frames");
    expect_rejected("nested", R"({"deformer": {"relax": {"tauu": 0.1}}})", "unknown key deformer.relax.tauu");
    expect_rejected("typo", R"({"burn": {"plume_radiuss": 1}})", "unknown key burn.plume_radiuss");
}

TEST_F(CliScenes, OutOfRangeValues) {
    expect_rejected("frames", R"({"run": {"frames": 0}})", "run.frames must be in 1..100000");
    expect_rejected("dt", R"({"run": {"dt": -1}})", "run.dt must be in (0, 60]");
    expect_rejected("width", R"({"run": {"width": 8193}})", "run.width and run.height must be in 16..8192");
    expect_rejected("int_overflow", R"({"deformer": {"relax": {"iterations": 4294967297}}})",
                    "deformer.relax.iterations is out of range");
    expect_rejected("uint64", R"({"run": {"frames": 18446744073709551615}})", "run.frames");
    expect_rejected("cells", R"({"deformer": {"match": {"cells": 1025}}})", "cells must be within 1..1024");
    expect_rejected("omega", R"({"deformer": {"relax": {"omega": 2}}})", "omega must be within (0, 2)");
    expect_rejected("tau", R"({"deformer": {"relax": {"tau": -0.5}}})", "tau must be >= 0");
    expect_rejected("gain", R"({"deformer": {"match": {"alpha": 2e6}}})", "within ±1e6");
    expect_rejected("vertices", R"({"mesh": {"target_vertices": 4000001}})", "mesh.target_vertices must be in 16..4000000");
    expect_rejected("fov", R"({"camera": {"fov_deg": 0}})", "camera.fov_deg must be in 1..170");
    expect_rejected("backend", R"({"run": {"backend": "cuda"}})", "run.backend must be vulkan or cpu");
    expect_rejected("out", R"({"run": {"out": ""}})", "run.out must not be empty");
    expect_rejected("mesh_missing", R"({"mesh": {"file": "/no/such/mesh.obj"}})",
                    "mesh file '/no/such/mesh.obj' does not exist", false);
}

// JSON has no NaN: a writer that prints one as a huge number gives either a number beyond
// double (1e999: the parser refuses it, naming it) or one beyond float (1e39: an error
// naming the key). Never a silent Inf.
TEST_F(CliScenes, NaNWrittenAsAHugeNumber) {
    expect_rejected("dt_inf", R"({"run": {"dt": 1e999}})", "is not valid JSON: [json.exception.out_of_range.406] number overflow parsing '1e999'");
    expect_rejected("dt_neg_inf", R"({"run": {"dt": -1e999}})", "number overflow parsing '-1e999'");
    expect_rejected("dt_overflow", R"({"run": {"dt": 1e300}})", "run.dt must be finite (within ±3.4e38), got 1e+300");
    expect_rejected("float_overflow", R"({"burn": {"plume_radius": 1e39}})", "burn.plume_radius must be finite");
    expect_rejected("gain_overflow", R"({"deformer": {"sheet": {"lift": -3.5e38}}})", "deformer.sheet.lift must be finite");
    expect_rejected("vec3_inf", R"({"camera": {"target_offset": [0, 1e999, 0]}})", "number overflow parsing '1e999'");
    expect_rejected("vec3_overflow", R"({"ignition": {"point": [1e39, 0, 0]}})", "ignition.point must be finite");
    expect_rejected("frame_overflow", R"({"deformer": {"frame": {"origin": [0, 0, -4e38]}}})", "deformer.frame.origin must be finite");
    expect_rejected("matrix_overflow",
                    R"({"deformer": {"object_to_world": [1,0,0,0, 0,1,0,0, 0,0,1,0, 1e200,0,0,1]}})",
                    "deformer.object_to_world must be finite");
}

TEST_F(CliScenes, DeeplyNestedGarbage) {
    const std::string deep = std::string(50000, '[') + std::string(50000, ']');
    expect_rejected("deep_top", deep, "the scene must be a JSON object");
    expect_rejected("deep_value", "{\"burn\": " + deep + "}", "burn must be an object");
    expect_rejected("deep_string_value", "{\"name\": " + deep + "}", "name must be a string");
    std::string objects;
    for (int i = 0; i < 20000; ++i) objects += "{\"a\":";
    objects += "1" + std::string(20000, '}');
    expect_rejected("deep_unknown", "{\"zzz\": " + objects + "}", "unknown key zzz");
    expect_rejected("deep_known", "{\"camera\": " + objects + "}", "unknown key camera.a");
}

// ---- options ------------------------------------------------------------------------------

TEST(CliOptions, BadOptionsAreUsageErrors) {
    const auto dir = app::test::temp_dir("rob_options");
    const std::string out = (dir / "out").string();
    struct Case {
        std::vector<std::string> args;
        std::string expect;
    };
    const std::vector<Case> cases = {
        {{"run", "match", "--frames", "0"}, "--frames"},
        {{"run", "match", "--frames", "abc"}, "--frames"},
        {{"run", "match", "--dt", "-1"}, "--dt"},
        {{"run", "match", "--dt", "nan"}, "--dt"},
        {{"run", "match", "--dt", "inf"}, "--dt"},
        {{"run", "match", "--verify-tolerance", "nan"}, "--verify-tolerance"},
        {{"run", "match", "--width", "8"}, "--width"},
        {{"run", "match", "--backend", "cuda"}, "--backend"},
        {{"run", "match", "--seed", "-1"}, "--seed"},
        {{"run", "match", "--no-such-option"}, "no-such-option"},
        {{"frobnicate"}, "A subcommand is required"},
    };
    for (const Case& c : cases) {
        std::vector<std::string> args = c.args;
        args.insert(args.end(), {"--out", out});
        if (args[0] != "run") args.resize(1);
        SCOPED_TRACE(::testing::PrintToString(args));
        const ProcessResult r = robustness::simffd(args);
        EXPECT_TRUE(r.exited_with(2)) << describe(r);
        EXPECT_TRUE(contains(r.err, c.expect));
        EXPECT_FALSE(fs::exists(out));
    }
    // Errors of combination are errors (exit 1), named.
    ProcessResult r = robustness::simffd({"run", "match", "--backend", "cpu", "--verify", "--out", out});
    EXPECT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "--verify"));
    r = robustness::simffd({"run", "--out", out});
    EXPECT_TRUE(r.exited_with(1)) << describe(r);
    EXPECT_TRUE(contains(r.err, "nothing to run"));
}

}  // namespace
