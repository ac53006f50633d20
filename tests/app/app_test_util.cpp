#include "app_test_util.hpp"

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>

#include <unistd.h>

#include <simffd/vulkan.hpp>

#include "cli.hpp"
#include "mesh_io.hpp"

namespace simffd::app::test {

namespace fs = std::filesystem;

namespace {

fs::path fresh_dir(const std::string& name) {
    fs::path p = fs::temp_directory_path() / ("simffd_app_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
}

void remove_quietly(const fs::path& p) {
    std::error_code ec;
    fs::remove_all(p, ec);
}

// The directories temp_dir() made, removed at normal exit by the process that made them.
struct ExitCleanup {
    std::vector<std::unique_ptr<TempDir>> dirs;
};

ExitCleanup& exit_cleanup() {
    static ExitCleanup cleanup;
    return cleanup;
}

}  // namespace

TempDir::TempDir(const std::string& name) : path_(fresh_dir(name)), owner_pid_(int(::getpid())) {}

TempDir::~TempDir() {
    if (int(::getpid()) == owner_pid_) remove_quietly(path_);
}

fs::path temp_dir(const std::string& name) {
    auto& dirs = exit_cleanup().dirs;
    // The same name again starts from an empty directory (the old TempDir is dropped first,
    // so it cannot remove the new one later).
    const fs::path p = fs::temp_directory_path() / ("simffd_app_" + name + "_" + std::to_string(::getpid()));
    std::erase_if(dirs, [&](const std::unique_ptr<TempDir>& d) { return d->path() == p; });
    dirs.push_back(std::make_unique<TempDir>(name));
    return dirs.back()->path();
}

int cli(std::vector<std::string> args) {
    args.insert(args.begin(), "simffd");
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    return run_cli(int(args.size()), argv.data());
}

int cli_process(const std::string& args) {
    std::string cmd = std::string(SIMFFD_CLI_PATH) + " " + args + " >/dev/null 2>&1";
    int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool vulkan_available() {
    static int available = -1;
    if (available < 0) {
        try {
            auto ctx = vk::Context::create_headless();
            available = ctx ? 1 : 0;
        } catch (const std::exception&) {
            available = 0;
        }
    }
    return available == 1;
}

namespace {

void write(const fs::path& p, const std::string& text) {
    std::ofstream out(p, std::ios::binary);
    out << text;
}

std::string base64(const std::string& bytes) {
    static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    std::size_t i = 0;
    for (; i + 2 < bytes.size(); i += 3) {
        unsigned v = (unsigned char)bytes[i] << 16 | (unsigned char)bytes[i + 1] << 8 | (unsigned char)bytes[i + 2];
        out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], t[v & 63]};
    }
    if (i + 1 == bytes.size()) {
        unsigned v = (unsigned char)bytes[i] << 16;
        out += {t[v >> 18], t[(v >> 12) & 63], '=', '='};
    } else if (i + 2 == bytes.size()) {
        unsigned v = (unsigned char)bytes[i] << 16 | (unsigned char)bytes[i + 1] << 8;
        out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
    }
    return out;
}

}  // namespace

std::vector<std::string> write_all_formats(const Mesh& mesh, const fs::path& dir, const std::string& stem) {
    std::vector<std::string> paths;
    const std::size_t nv = mesh.positions.size(), nt = mesh.indices.size() / 3;
    char line[200];
    // OBJ
    fs::path obj = dir / (stem + ".obj");
    write(obj, obj_text(mesh.positions, {}, mesh.indices));
    paths.push_back(obj.string());
    // PLY (ascii)
    {
        std::string s = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(nv) +
                        "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                        std::to_string(nt) + "\nproperty list uchar int vertex_indices\nend_header\n";
        for (auto& p : mesh.positions) {
            std::snprintf(line, sizeof line, "%.7g %.7g %.7g\n", p.x, p.y, p.z);
            s += line;
        }
        for (std::size_t t = 0; t < nt; ++t) {
            std::snprintf(line, sizeof line, "3 %u %u %u\n", mesh.indices[3 * t], mesh.indices[3 * t + 1],
                          mesh.indices[3 * t + 2]);
            s += line;
        }
        fs::path p = dir / (stem + ".ply");
        write(p, s);
        paths.push_back(p.string());
    }
    // STL (ascii; unshared corners, welded again on import)
    {
        std::string s = "solid test\n";
        for (std::size_t t = 0; t < nt; ++t) {
            s += " facet normal 0 0 0\n  outer loop\n";
            for (int c = 0; c < 3; ++c) {
                glm::vec3 p = mesh.positions[mesh.indices[3 * t + c]];
                std::snprintf(line, sizeof line, "   vertex %.7g %.7g %.7g\n", p.x, p.y, p.z);
                s += line;
            }
            s += "  endloop\n endfacet\n";
        }
        s += "endsolid test\n";
        fs::path p = dir / (stem + ".stl");
        write(p, s);
        paths.push_back(p.string());
    }
    // OFF
    {
        std::string s = "OFF\n" + std::to_string(nv) + " " + std::to_string(nt) + " 0\n";
        for (auto& p : mesh.positions) {
            std::snprintf(line, sizeof line, "%.7g %.7g %.7g\n", p.x, p.y, p.z);
            s += line;
        }
        for (std::size_t t = 0; t < nt; ++t) {
            std::snprintf(line, sizeof line, "3 %u %u %u\n", mesh.indices[3 * t], mesh.indices[3 * t + 1],
                          mesh.indices[3 * t + 2]);
            s += line;
        }
        fs::path p = dir / (stem + ".off");
        write(p, s);
        paths.push_back(p.string());
    }
    // glTF 2.0 with an embedded buffer: positions then uint32 indices.
    {
        std::string bin(reinterpret_cast<const char*>(mesh.positions.data()), nv * 12);
        bin.append(reinterpret_cast<const char*>(mesh.indices.data()), mesh.indices.size() * 4);
        glm::vec3 lo(1e30f), hi(-1e30f);
        for (auto& p : mesh.positions) lo = glm::min(lo, p), hi = glm::max(hi, p);
        std::snprintf(line, sizeof line, "[%.7g,%.7g,%.7g],\"max\":[%.7g,%.7g,%.7g]", lo.x, lo.y, lo.z, hi.x,
                      hi.y, hi.z);
        std::string s =
            "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],"
            "\"nodes\":[{\"mesh\":0}],"
            "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1,\"mode\":4}]}],"
            "\"buffers\":[{\"byteLength\":" + std::to_string(bin.size()) +
            ",\"uri\":\"data:application/octet-stream;base64," + base64(bin) + "\"}],"
            "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":" + std::to_string(nv * 12) +
            ",\"target\":34962},{\"buffer\":0,\"byteOffset\":" + std::to_string(nv * 12) +
            ",\"byteLength\":" + std::to_string(mesh.indices.size() * 4) + ",\"target\":34963}],"
            "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":" + std::to_string(nv) +
            ",\"type\":\"VEC3\",\"min\":" + line + "},{\"bufferView\":1,\"componentType\":5125,\"count\":" +
            std::to_string(mesh.indices.size()) + ",\"type\":\"SCALAR\"}]}";
        fs::path p = dir / (stem + ".gltf");
        write(p, s);
        paths.push_back(p.string());
    }
    return paths;
}

std::string read_text(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

std::vector<glm::vec3> read_obj_positions(const fs::path& path) {
    return parse_obj(read_text(path)).positions;
}

}  // namespace simffd::app::test
