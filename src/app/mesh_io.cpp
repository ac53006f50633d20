#include "mesh_io.hpp"

#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <sstream>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <simffd/error.hpp>

namespace simffd::app {

namespace {

std::string lower_extension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& c : ext) c = char(std::tolower((unsigned char)c));
    return ext;
}

// Some loaders reserve memory from counts in the file header before reading any data, so
// a corrupt header (assimp's own invalid/OutOfMemory.off) makes them allocate gigabytes and
// the kernel kill the process. Every element takes at least a byte of the file: a header
// promising more elements than the file has bytes is rejected up front.
void check_header_counts(const std::string& path, std::uintmax_t file_size) {
    const std::string ext = lower_extension(path);
    std::ifstream in(path, std::ios::binary);
    auto too_many = [&](unsigned long long count, const char* what) {
        if (count > file_size)
            throw Error("mesh file '" + path + "' is malformed: its header promises " +
                        std::to_string(count) + " " + what + " in " + std::to_string(file_size) +
                        " bytes");
    };
    if (ext == ".off") {
        std::string magic;
        in >> magic;
        if (magic.find("OFF") == std::string::npos) return;
        unsigned long long nv = 0, nf = 0;
        if (in >> nv >> nf) {
            too_many(nv, "vertices");
            too_many(nf, "faces");
        }
    } else if (ext == ".ply") {
        std::string line;
        while (std::getline(in, line) && line.rfind("end_header", 0) != 0) {
            std::istringstream words(line);
            std::string keyword, name;
            unsigned long long count = 0;
            if (words >> keyword >> name >> count && keyword == "element") too_many(count, "elements");
        }
    } else if (ext == ".stl") {
        char header[84] = {};
        in.read(header, 84);
        if (in.gcount() == 84 && std::string(header, 5) != "solid") {
            std::uint32_t n;
            std::memcpy(&n, header + 80, 4);
            if (84ull + 50ull * n > file_size)
                throw Error("mesh file '" + path + "' is malformed: binary STL promises " +
                            std::to_string(n) + " triangles in " + std::to_string(file_size) + " bytes");
        }
    }
}

}  // namespace

Mesh load_mesh(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
        throw Error("mesh file '" + path + "' does not exist or is not a file");
    const std::uintmax_t file_size = std::filesystem::file_size(path, ec);
    if (ec || file_size == 0) throw Error("mesh file '" + path + "' is empty");
    check_header_counts(path, file_size);

    Assimp::Importer importer;
    // Drop points and lines; keep triangles only.
    importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
    const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                           aiProcess_PreTransformVertices | aiProcess_SortByPType |
                           aiProcess_ValidateDataStructure | aiProcess_FindDegenerates |
                           aiProcess_FindInvalidData;
    const aiScene* scene = importer.ReadFile(path, flags);
    if (!scene)
        throw Error("cannot read mesh file '" + path + "': " + importer.GetErrorString());
    if (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE)
        throw Error("mesh file '" + path + "' is incomplete or malformed");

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
    compute_vertex_normals(mesh);
    try {
        validate_mesh(mesh.view());
    } catch (const Error& e) {
        throw Error("mesh file '" + path + "': " + e.what());
    }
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
