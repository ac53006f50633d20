#include "mesh_io.hpp"

#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <sstream>

#include <chrono>

#include <poll.h>
#include <sys/prctl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <assimp/DefaultLogger.hpp>
#include <assimp/Importer.hpp>
#include <assimp/ParsingUtils.h>
#include <assimp/fast_atof.h>

// ASan (GCC: __SANITIZE_ADDRESS__, clang: __has_feature) reserves terabytes of address space.
#if defined(__SANITIZE_ADDRESS__)
#define SIMFFD_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SIMFFD_UNDER_ASAN 1
#endif
#endif
#ifndef SIMFFD_UNDER_ASAN
#define SIMFFD_UNDER_ASAN 0
#endif
#include <assimp/LogStream.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <simffd/error.hpp>

#include "mesh_checks.hpp"

namespace simffd::app {

namespace {

std::string vec_text(const aiVector3D& v) {
    char text[96];
    std::snprintf(text, sizeof text, "(%g, %g, %g)", double(v.x), double(v.y), double(v.z));
    return text;
}

std::string mesh_name(const aiScene& scene, unsigned m) {
    const aiMesh& am = *scene.mMeshes[m];
    std::string name = "mesh " + std::to_string(m);
    if (am.mName.length > 0) name += " ('" + std::string(am.mName.C_Str()) + "')";
    return name;
}

// For an OBJ file: where the first "v" line with position `bad` is (its line and the vertex
// number faces use), or "" when none matches (NaN equals NaN here).
std::string obj_vertex_line(const std::string& path, const aiVector3D& bad) {
    std::ifstream in(path, std::ios::binary);
    std::string line;
    std::size_t line_number = 0, vertex = 0;
    auto same = [](float a, float b) { return (std::isnan(a) && std::isnan(b)) || a == b; };
    while (std::getline(in, line)) {
        ++line_number;
        if (line.size() < 2 || line[0] != 'v' || (line[1] != ' ' && line[1] != '\t')) continue;
        ++vertex;
        const char* c = line.c_str() + 2;
        float x[3];
        for (float& value : x) {
            char* end = nullptr;
            value = std::strtof(c, &end);
            c = end;
        }
        if (same(x[0], bad.x) && same(x[1], bad.y) && same(x[2], bad.z))
            return " (the file's vertex " + std::to_string(vertex) + ", line " + std::to_string(line_number) + ")";
    }
    return "";
}

// Checks the loader's raw scene: every position finite and within ±kMaxCoordinate, naming
// the first one that is not (its mesh, its index there, the first face using it and its
// value). Returns how many triangles the scene holds: each polygon of n >= 3 corners is
// n − 2 triangles, counted once per node that instances its mesh, as PreTransformVertices
// emits them; points and lines do not count (they are dropped, as documented).
std::uint64_t check_raw_scene(const std::string& path, const aiScene& scene) {
    for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
        const aiMesh* am = scene.mMeshes[m];
        if (!am || !am->mVertices) continue;
        for (unsigned v = 0; v < am->mNumVertices; ++v) {
            const aiVector3D& p = am->mVertices[v];
            const bool ok = std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) &&
                            std::abs(p.x) <= kMaxCoordinate && std::abs(p.y) <= kMaxCoordinate &&
                            std::abs(p.z) <= kMaxCoordinate;
            if (ok) continue;
            std::string used;
            for (unsigned f = 0; f < am->mNumFaces && used.empty(); ++f)
                for (unsigned i = 0; i < am->mFaces[f].mNumIndices; ++i)
                    if (am->mFaces[f].mIndices[i] == v) {
                        used = ", corner " + std::to_string(i) + " of face " + std::to_string(f);
                        break;
                    }
            const bool finite = std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
            if (lower_extension(path) == ".obj") used += obj_vertex_line(path, p);
            malformed(path, "vertex " + std::to_string(v) + " of " + mesh_name(scene, m) + used + " is " +
                                vec_text(p) + (finite ? ", beyond ±1e15" : ", not finite") +
                                ": positions must be finite numbers within ±1e15");
        }
    }
    std::vector<std::uint64_t> per_mesh(scene.mNumMeshes, 0);
    for (unsigned m = 0; m < scene.mNumMeshes; ++m)
        if (const aiMesh* am = scene.mMeshes[m])
            for (unsigned f = 0; f < am->mNumFaces; ++f)
                if (am->mFaces[f].mNumIndices >= 3) per_mesh[m] += am->mFaces[f].mNumIndices - 2;
    std::uint64_t total = 0;
    std::vector<const aiNode*> stack;
    if (scene.mRootNode) stack.push_back(scene.mRootNode);
    while (!stack.empty()) {
        const aiNode* node = stack.back();
        stack.pop_back();
        for (unsigned i = 0; i < node->mNumMeshes; ++i)
            if (node->mMeshes[i] < scene.mNumMeshes) total += per_mesh[node->mMeshes[i]];
        for (unsigned c = 0; c < node->mNumChildren; ++c)
            if (node->mChildren[c]) stack.push_back(node->mChildren[c]);
    }
    return total;
}

// The whole import, in whatever process runs it.
Mesh import_mesh(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
        throw Error("mesh file '" + path + "' does not exist or is not a file");
    const std::uintmax_t file_size = std::filesystem::file_size(path, ec);
    if (ec || file_size == 0) throw Error("mesh file '" + path + "' is empty");
    check_header_counts(path, file_size);

    // Some loaders repair a malformed mesh silently after logging an error (the OFF loader
    // clamps an out-of-range vertex index to the last vertex): that is an error here. Other
    // logged errors (unused uv/normal/tangent channels dropped, a missing material) are not:
    // real files have them, and simffd recomputes normals and uses nothing else.
    struct ErrorStream : Assimp::LogStream {
        std::string* errors;
        explicit ErrorStream(std::string* e) : errors(e) {}
        void write(const char* message) override {
            std::string m = message;
            for (char& c : m) c = char(std::tolower((unsigned char)c));
            if (m.find("out of range") == std::string::npos && m.find("out-of-range") == std::string::npos) return;
            std::string text = message;  // "Error, T0: OFF: Vertex index is out of range\n"
            if (text.rfind("Error, T", 0) == 0 && text.find(": ") != std::string::npos)
                text = text.substr(text.find(": ") + 2);
            if (errors->size() < 400) *errors += (errors->empty() ? "" : "; ") + text;
        }
    };
    // Every warning and error, to say why geometry went missing should any.
    struct LogText : Assimp::LogStream {
        std::string* log;
        explicit LogText(std::string* l) : log(l) {}
        void write(const char* message) override {
            std::string text = message;
            if (text.rfind("Warn,", 0) == 0 || text.rfind("Error,", 0) == 0)
                if (text.find(": ") != std::string::npos) text = text.substr(text.find(": ") + 2);
            while (!text.empty() && std::isspace((unsigned char)text.back())) text.pop_back();
            if (log->size() < 300 && log->find(text) == std::string::npos)
                *log += (log->empty() ? "" : "; ") + text;
        }
    };
    std::string assimp_errors, assimp_log;
    Assimp::DefaultLogger::create(nullptr, Assimp::Logger::NORMAL, 0);
    Assimp::DefaultLogger::get()->attachStream(new ErrorStream(&assimp_errors), Assimp::Logger::Err);
    Assimp::DefaultLogger::get()->attachStream(new LogText(&assimp_log), Assimp::Logger::Err | Assimp::Logger::Warn);
    struct KillLogger {
        ~KillLogger() { Assimp::DefaultLogger::kill(); }
    } kill_logger;

    Assimp::Importer importer;
    // Drop points and lines; keep triangles only.
    importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
    // The file as the loader read it, validated, before any post-processing step.
    const aiScene* scene = importer.ReadFile(path, aiProcess_ValidateDataStructure);
    auto check_scene = [&] {
        if (!scene)
            throw Error("cannot read mesh file '" + path + "': " + importer.GetErrorString());
        if (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE)
            throw Error("mesh file '" + path + "' is incomplete or malformed");
        if (!assimp_errors.empty()) {
            while (!assimp_errors.empty() && std::isspace((unsigned char)assimp_errors.back())) assimp_errors.pop_back();
            malformed(path, assimp_errors);
        }
    };
    check_scene();
    const std::uint64_t expected_triangles = check_raw_scene(path, *scene);
    // No aiProcess_FindInvalidData or aiProcess_FindDegenerates: they drop whole meshes
    // (a NaN vertex) or triangles (a repeated vertex) and only log it. Positions are checked
    // above; degenerate triangles stay (they are harmless and drive nothing).
    const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                           aiProcess_PreTransformVertices | aiProcess_SortByPType;
    assimp_log.clear();  // from here on: what post-processing says
    scene = importer.ApplyPostProcessing(flags);
    check_scene();
    // Nothing else may drop geometry unnoticed: the triangles out are the triangles in.
    std::uint64_t triangles = 0;
    for (unsigned m = 0; m < scene->mNumMeshes; ++m)
        if (const aiMesh* am = scene->mMeshes[m])
            for (unsigned f = 0; f < am->mNumFaces; ++f) triangles += am->mFaces[f].mNumIndices == 3 ? 1 : 0;
    if (triangles != expected_triangles)
        malformed(path, "the importer's post-processing kept " + std::to_string(triangles) + " of its " +
                            std::to_string(expected_triangles) + " triangles (" +
                            (assimp_log.empty() ? std::string("it logged no reason") : "assimp: " + assimp_log) + ")");

    Mesh mesh;
    for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
        const aiMesh* am = scene->mMeshes[m];
        if (!am || !(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) || !am->mVertices) continue;
        const std::size_t base = mesh.positions.size();
        for (unsigned v = 0; v < am->mNumVertices; ++v)
            mesh.positions.push_back({am->mVertices[v].x, am->mVertices[v].y, am->mVertices[v].z});
        for (unsigned f = 0; f < am->mNumFaces; ++f) {
            const aiFace& face = am->mFaces[f];
            if (face.mNumIndices != 3) continue;
            for (int i = 0; i < 3; ++i) {
                if (face.mIndices[i] >= am->mNumVertices)
                    throw Error("mesh file '" + path + "': face index out of range");
                mesh.indices.push_back(std::uint32_t(base + face.mIndices[i]));
            }
        }
    }
    if (mesh.indices.empty()) throw Error("mesh file '" + path + "' has no triangles");
    // Zero-area triangles stay, but a mesh of nothing else has no surface: name the first.
    bool any_area = false;
    for (std::size_t t = 0; t + 2 < mesh.indices.size() && !any_area; t += 3) {
        const glm::vec3 a = mesh.positions[mesh.indices[t]], b = mesh.positions[mesh.indices[t + 1]],
                        c = mesh.positions[mesh.indices[t + 2]];
        any_area = glm::length(glm::cross(b - a, c - a)) > 0.0f;
    }
    if (!any_area) {
        const std::uint32_t* i = mesh.indices.data();
        auto at = [&](int k) {
            const glm::vec3 p = mesh.positions[i[k]];
            return "vertex " + std::to_string(i[k]) + " " + vec_text(aiVector3D(p.x, p.y, p.z));
        };
        const bool repeated = mesh.positions[i[0]] == mesh.positions[i[1]] || mesh.positions[i[1]] == mesh.positions[i[2]] ||
                              mesh.positions[i[0]] == mesh.positions[i[2]];
        malformed(path, "all " + std::to_string(mesh.indices.size() / 3) +
                            " triangles have zero area; the first, triangle 0, has " + at(0) + ", " + at(1) + ", " +
                            at(2) + (repeated ? " (identical vertices)" : " (on one line)"));
    }
    compute_vertex_normals(mesh);
    try {
        validate_mesh(mesh.view());
    } catch (const Error& e) {
        throw Error("mesh file '" + path + "': " + e.what());
    }
    return mesh;
}

// --- Running the import in a child process -------------------------------------------
// assimp is not hardened against malformed files: fuzzing found PLY headers that make it
// loop forever, and corrupt counts that make it allocate without bound. The import runs
// in a forked child with a memory limit; the parent waits with a deadline, so a hang or a
// crash inside assimp becomes an Error, never the CLI's own hang or crash.

bool write_all(int fd, const void* data, std::size_t size) {
    const char* p = static_cast<const char*>(data);
    while (size > 0) {
        const ssize_t n = ::write(fd, p, size);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        p += n;
        size -= std::size_t(n);
    }
    return true;
}

// CPU seconds the child may use: the wall deadline, rounded up, plus a second.
rlim_t cpu_limit_seconds(double timeout_seconds) { return rlim_t(std::ceil(timeout_seconds)) + 1; }

[[noreturn]] void run_child(int fd, const std::string& path, pid_t parent, const ImportLimits& limits) {
    // The child must not outlive the parent (a killed CLI would leave an importer spinning
    // at 100% CPU forever): the kernel kills it when the thread that forked it ends (that
    // thread waits in load_mesh until the child is reaped), and if the parent died before
    // this line ran, the child is already an orphan and stops here.
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(1);
    // Its own CPU deadline as well, should the parent stop waiting for it (SIGXCPU at the
    // soft limit, SIGKILL a second later).
    const rlim_t cpu = cpu_limit_seconds(limits.timeout_seconds);
    rlimit cpu_limit{cpu, cpu + 1};
    setrlimit(RLIMIT_CPU, &cpu_limit);
    const std::size_t memory_bytes = limits.memory_bytes;
#if !SIMFFD_UNDER_ASAN
    // (ASan reserves terabytes of address space, so the limit only applies without it.)
    if (memory_bytes > 0) {
        rlimit limit{rlim_t(memory_bytes), rlim_t(memory_bytes)};
        setrlimit(RLIMIT_AS, &limit);
    }
#else
    (void)memory_bytes;
#endif
    std::uint64_t header[4] = {0, 0, 0, 0};  // status (0 ok, 1 error), #positions, #normals, #indices
    std::string message;
    Mesh mesh;
    try {
        mesh = import_mesh(path);
        header[1] = mesh.positions.size();
        header[2] = mesh.normals.size();
        header[3] = mesh.indices.size();
    } catch (const std::bad_alloc&) {
        header[0] = 1;
        message = "mesh file '" + path + "' needs more memory than the import limit allows (malformed counts?)";
    } catch (const std::exception& e) {
        header[0] = 1;
        message = e.what();
    }
    bool ok = write_all(fd, header, sizeof header);
    if (header[0] != 0) {
        ok = ok && write_all(fd, message.data(), message.size());
    } else {
        ok = ok && write_all(fd, mesh.positions.data(), mesh.positions.size() * sizeof(glm::vec3)) &&
             write_all(fd, mesh.normals.data(), mesh.normals.size() * sizeof(glm::vec3)) &&
             write_all(fd, mesh.indices.data(), mesh.indices.size() * sizeof(std::uint32_t));
    }
    ::close(fd);
    ::_exit(ok ? 0 : 1);
}

}  // namespace

ImportLimits import_limits_from_environment() {
    ImportLimits limits;
    const char* env = std::getenv("SIMFFD_IMPORT_TIMEOUT");
    if (env && *env) {
        char* end = nullptr;
        const double seconds = std::strtod(env, &end);
        if (end == env || *end != '\0' || !std::isfinite(seconds) || !(seconds > 0.0) || seconds > 86400.0)
            throw Error(std::string("SIMFFD_IMPORT_TIMEOUT must be a number of seconds in (0, 86400], got '") +
                        env + "'");
        limits.timeout_seconds = seconds;
    }
    return limits;
}

Mesh load_mesh(const std::string& path, const ImportLimits& limits) {
    if (!(limits.timeout_seconds > 0.0) || !std::isfinite(limits.timeout_seconds))
        throw Error("load_mesh: the import deadline must be a positive number of seconds");
    int fds[2];
    if (::pipe(fds) != 0) throw Error("cannot create a pipe to import '" + path + "'");
    std::fflush(nullptr);
    const pid_t parent = ::getpid();
    const pid_t child = ::fork();
    if (child < 0) {
        ::close(fds[0]);
        ::close(fds[1]);
        throw Error("cannot fork to import '" + path + "'");
    }
    if (child == 0) {
        ::close(fds[0]);
        run_child(fds[1], path, parent, limits);
    }
    ::close(fds[1]);

    // Read everything the child sends, until it closes the pipe or the deadline passes.
    std::string bytes;
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::milliseconds(long(limits.timeout_seconds * 1000.0));
    bool timed_out = false;
    char buffer[1 << 16];
    for (;;) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
            deadline - std::chrono::steady_clock::now()).count();
        if (left <= 0) {
            timed_out = true;
            break;
        }
        pollfd pfd{fds[0], POLLIN, 0};
        const int ready = ::poll(&pfd, 1, int(std::min<long long>(left, 1000)));
        if (ready < 0 && errno == EINTR) continue;
        if (ready <= 0) continue;
        const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) break;
        bytes.append(buffer, std::size_t(n));
    }
    ::close(fds[0]);
    if (timed_out) ::kill(child, SIGKILL);
    int status = 0;
    while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
    }
    if (timed_out) {
        char seconds[32];
        std::snprintf(seconds, sizeof seconds, "%g", limits.timeout_seconds);
        throw Error("mesh file '" + path + "': the importer did not finish within " + seconds +
                    " s (malformed file? SIMFFD_IMPORT_TIMEOUT sets the deadline)");
    }
    if (WIFSIGNALED(status) && WTERMSIG(status) == SIGXCPU)
        throw Error("mesh file '" + path + "': the importer used more than " +
                    std::to_string(cpu_limit_seconds(limits.timeout_seconds)) +
                    " s of CPU time (malformed file? SIMFFD_IMPORT_TIMEOUT sets the deadline)");
    if (WIFSIGNALED(status))
        throw Error("mesh file '" + path + "': the importer crashed (signal " +
                    std::to_string(WTERMSIG(status)) + "); the file is malformed");

    std::uint64_t header[4];
    if (bytes.size() < sizeof header)
        throw Error("mesh file '" + path + "': the importer stopped without an answer");
    std::memcpy(header, bytes.data(), sizeof header);
    if (header[0] != 0) throw Error(bytes.substr(sizeof header));
    const std::size_t expected = sizeof header + (header[1] + header[2]) * sizeof(glm::vec3) +
                                 header[3] * sizeof(std::uint32_t);
    if (bytes.size() != expected) throw Error("mesh file '" + path + "': the importer's answer was cut short");
    Mesh mesh;
    mesh.positions.resize(header[1]);
    mesh.normals.resize(header[2]);
    mesh.indices.resize(header[3]);
    const char* p = bytes.data() + sizeof header;
    std::memcpy(mesh.positions.data(), p, header[1] * sizeof(glm::vec3));
    p += header[1] * sizeof(glm::vec3);
    std::memcpy(mesh.normals.data(), p, header[2] * sizeof(glm::vec3));
    p += header[2] * sizeof(glm::vec3);
    std::memcpy(mesh.indices.data(), p, header[3] * sizeof(std::uint32_t));
    return mesh;
}

void normalize_mesh(Mesh& mesh, float longest, glm::vec3 center) {
    glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
    for (auto& p : mesh.positions) lo = glm::min(lo, p), hi = glm::max(hi, p);
    glm::vec3 size = hi - lo;
    float m = std::max(size.x, std::max(size.y, size.z));
    float s = m > 0.0f ? longest / m : 1.0f;
    glm::vec3 c = 0.5f * (lo + hi);
    for (auto& p : mesh.positions) p = (p - c) * s + center;
}

std::string obj_text(std::span<const glm::vec3> positions, std::span<const glm::vec3> normals,
                     std::span<const std::uint32_t> indices) {
    std::string out;
    out.reserve(positions.size() * 64 + indices.size() * 12);
    char line[160];
    out += "# simffd frame\n";
    for (auto& p : positions) {
        std::snprintf(line, sizeof line, "v %.6g %.6g %.6g\n", p.x, p.y, p.z);
        out += line;
    }
    const bool has_n = normals.size() == positions.size();
    if (has_n)
        for (auto& n : normals) {
            std::snprintf(line, sizeof line, "vn %.5g %.5g %.5g\n", n.x, n.y, n.z);
            out += line;
        }
    for (std::size_t t = 0; t + 2 < indices.size(); t += 3) {
        unsigned a = indices[t] + 1, b = indices[t + 1] + 1, c = indices[t + 2] + 1;
        if (has_n)
            std::snprintf(line, sizeof line, "f %u//%u %u//%u %u//%u\n", a, a, b, b, c, c);
        else
            std::snprintf(line, sizeof line, "f %u %u %u\n", a, b, c);
        out += line;
    }
    return out;
}

Mesh parse_obj(const std::string& text) {
    Mesh mesh;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
        if (line.rfind("v ", 0) == 0) {
            glm::vec3 p;
            if (std::sscanf(line.c_str() + 2, "%f %f %f", &p.x, &p.y, &p.z) == 3)
                mesh.positions.push_back(p);
        } else if (line.rfind("f ", 0) == 0) {
            std::istringstream f(line.substr(2));
            std::string tok;
            while (f >> tok) mesh.indices.push_back(std::uint32_t(std::stoul(tok) - 1));
        }
    }
    return mesh;
}

}  // namespace simffd::app
