#include <simffd/mesh.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include <simffd/error.hpp>

namespace simffd {

namespace {

bool finite3(glm::vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

bool in_range(glm::vec3 v) {
    return finite3(v) && std::abs(v.x) <= kMaxCoordinate && std::abs(v.y) <= kMaxCoordinate &&
           std::abs(v.z) <= kMaxCoordinate;
}

void check_stride(std::size_t stride, const char* what) {
    if (stride < 3 * sizeof(float) || stride % sizeof(float) != 0)
        throw Error(std::string(what) + " stride " + std::to_string(stride) +
                    " bytes is invalid: it must be >= 12 and a multiple of 4");
}

}  // namespace

void validate_mesh(const MeshView& mesh) {
    if (mesh.vertex_count == 0 || mesh.positions == nullptr)
        throw Error("mesh has no vertices");
    if (mesh.index_count == 0 || mesh.indices == nullptr) throw Error("mesh has no triangles");
    if (mesh.index_count % 3 != 0)
        throw Error("mesh index count " + std::to_string(mesh.index_count) +
                    " is not a multiple of 3");
    if (mesh.vertex_count > std::size_t(UINT32_MAX))
        throw Error("mesh has more vertices than uint32 indices can address");
    check_stride(mesh.position_stride, "position");
    if (mesh.normals) check_stride(mesh.normal_stride, "normal");
    for (std::size_t v = 0; v < mesh.vertex_count; ++v) {
        if (!in_range(mesh.position(v)))
            throw Error("mesh position " + std::to_string(v) + " is not finite or beyond ±1e15");
        if (mesh.normals && !finite3(mesh.normal(v)))
            throw Error("mesh normal " + std::to_string(v) + " is not finite");
    }
    bool any_area = false;
    for (std::size_t i = 0; i < mesh.index_count; ++i)
        if (mesh.indices[i] >= mesh.vertex_count)
            throw Error("mesh index " + std::to_string(i) + " (= " +
                        std::to_string(mesh.indices[i]) + ") is out of range: " +
                        std::to_string(mesh.vertex_count) + " vertices");
    for (std::size_t t = 0; t < mesh.triangle_count() && !any_area; ++t) {
        glm::vec3 a = mesh.position(mesh.indices[3 * t]), b = mesh.position(mesh.indices[3 * t + 1]),
                  c = mesh.position(mesh.indices[3 * t + 2]);
        any_area = glm::length(glm::cross(b - a, c - a)) > 0.0f;
    }
    if (!any_area) throw Error("mesh has only zero-area triangles");
}

MeshView Mesh::view() const {
    MeshView v;
    v.positions = positions.empty() ? nullptr : &positions[0].x;
    v.vertex_count = positions.size();
    v.position_stride = sizeof(glm::vec3);
    v.normals = normals.size() == positions.size() && !normals.empty() ? &normals[0].x : nullptr;
    v.normal_stride = sizeof(glm::vec3);
    v.indices = indices.empty() ? nullptr : indices.data();
    v.index_count = indices.size();
    return v;
}

void compute_vertex_normals(Mesh& mesh) {
    mesh.normals.assign(mesh.positions.size(), glm::vec3(0.0f));
    for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
        std::uint32_t i0 = mesh.indices[t], i1 = mesh.indices[t + 1], i2 = mesh.indices[t + 2];
        // Unnormalized cross product = 2·area·normal: area weighting for free.
        glm::vec3 n = glm::cross(mesh.positions[i1] - mesh.positions[i0],
                                 mesh.positions[i2] - mesh.positions[i0]);
        mesh.normals[i0] += n;
        mesh.normals[i1] += n;
        mesh.normals[i2] += n;
    }
    for (auto& n : mesh.normals) {
        float len = glm::length(n);
        n = len > 0.0f ? n / len : glm::vec3(0.0f, 0.0f, 1.0f);
    }
}

namespace {

// The surface of an axis-aligned box [0,1]^3 subdivided into a×b×c quads per side, as a
// closed, watertight triangle mesh (shared vertices along edges and corners).
Mesh subdivided_box(int a, int b, int c) {
    Mesh m;
    auto id = [&](int i, int j, int k) { return (std::size_t(k) * (b + 1) + j) * (a + 1) + i; };
    std::vector<std::uint32_t> index(std::size_t(a + 1) * (b + 1) * (c + 1), UINT32_MAX);
    for (int k = 0; k <= c; ++k)
        for (int j = 0; j <= b; ++j)
            for (int i = 0; i <= a; ++i) {
                bool surface = i == 0 || i == a || j == 0 || j == b || k == 0 || k == c;
                if (!surface) continue;
                index[id(i, j, k)] = std::uint32_t(m.positions.size());
                m.positions.push_back(glm::vec3(float(i) / a, float(j) / b, float(k) / c));
            }
    // A quad (p00, p10, p11, p01) counter-clockwise seen from outside → two triangles.
    auto quad = [&](std::size_t p00, std::size_t p10, std::size_t p11, std::size_t p01) {
        std::uint32_t q[4] = {index[p00], index[p10], index[p11], index[p01]};
        m.indices.insert(m.indices.end(), {q[0], q[1], q[2], q[0], q[2], q[3]});
    };
    for (int j = 0; j < b; ++j)
        for (int i = 0; i < a; ++i) {
            quad(id(i, j, 0), id(i, j + 1, 0), id(i + 1, j + 1, 0), id(i + 1, j, 0));  // -z
            quad(id(i, j, c), id(i + 1, j, c), id(i + 1, j + 1, c), id(i, j + 1, c));  // +z
        }
    for (int k = 0; k < c; ++k)
        for (int i = 0; i < a; ++i) {
            quad(id(i, 0, k), id(i + 1, 0, k), id(i + 1, 0, k + 1), id(i, 0, k + 1));  // -y
            quad(id(i, b, k), id(i, b, k + 1), id(i + 1, b, k + 1), id(i + 1, b, k));  // +y
        }
    for (int k = 0; k < c; ++k)
        for (int j = 0; j < b; ++j) {
            quad(id(0, j, k), id(0, j, k + 1), id(0, j + 1, k + 1), id(0, j + 1, k));  // -x
            quad(id(a, j, k), id(a, j + 1, k), id(a, j + 1, k + 1), id(a, j, k + 1));  // +x
        }
    return m;
}

std::size_t box_surface_vertices(int a, int b, int c) {
    return std::size_t(a + 1) * (b + 1) * (c + 1) -
           std::size_t(std::max(a - 1, 0)) * std::max(b - 1, 0) * std::max(c - 1, 0);
}

void check_procedural_size(std::size_t target_vertices, const char* what) {
    if (target_vertices > kMaxProceduralVertices)
        throw Error(std::string(what) + ": target_vertices " + std::to_string(target_vertices) +
                    " is beyond the limit of " + std::to_string(kMaxProceduralVertices));
}

}  // namespace

Mesh make_matchstick(std::size_t target_vertices) {
    check_procedural_size(target_vertices, "make_matchstick");
    const float length = 5.0f, width = 0.22f, head = 0.12f;  // cm; head = fraction of length
    // Cross-section m×m quads, m·ratio along the length; pick the largest m that fits.
    const int ratio = 12;
    int m = 1;
    while (box_surface_vertices(ratio * (m + 1), m + 1, m + 1) <= std::max<std::size_t>(target_vertices, 1))
        ++m;
    Mesh mesh = subdivided_box(ratio * m, m, m);
    for (auto& p : mesh.positions) {
        float t = p.x;  // 0..1 along the stick
        float y = p.y - 0.5f, z = p.z - 0.5f;
        float scale = 1.0f;
        float h = (t - (1.0f - head)) / head;  // 0..1 over the head
        if (h > 0.0f) {
            // The head swells to 1.6× and rounds off: a half-ellipse profile, and the
            // square section blends toward a circle.
            scale = 1.0f + 0.6f * std::sin(3.14159265f * std::min(h, 1.0f) * 0.75f);
            float r = std::max(std::abs(y), std::abs(z));
            float rc = std::sqrt(y * y + z * z);
            if (rc > 0.0f) {
                float round = std::min(h * 2.0f, 1.0f);
                float f = (1.0f - round) + round * (r / rc);
                y *= f;
                z *= f;
            }
            if (t >= 1.0f) scale *= 0.55f;  // the tip face shrinks: a rounded end
        }
        p = glm::vec3(t * length, y * width * scale, z * width * scale);
    }
    compute_vertex_normals(mesh);
    return mesh;
}

Mesh make_sheet(std::size_t target_vertices) {
    check_procedural_size(target_vertices, "make_sheet");
    const float sx = 8.0f, sy = 6.0f, sz = 0.02f;
    int m = 1;
    while (box_surface_vertices(4 * (m + 1), 3 * (m + 1), 1) <= std::max<std::size_t>(target_vertices, 1))
        ++m;
    Mesh mesh = subdivided_box(4 * m, 3 * m, 1);
    for (auto& p : mesh.positions) p = glm::vec3(p.x * sx, p.y * sy, p.z * sz);
    compute_vertex_normals(mesh);
    return mesh;
}

Mesh make_bar(std::size_t target_vertices) {
    check_procedural_size(target_vertices, "make_bar");
    const float length = 10.0f, width = 1.0f;  // cm
    int m = 1;
    while (box_surface_vertices(10 * (m + 1), m + 1, m + 1) <= std::max<std::size_t>(target_vertices, 1))
        ++m;
    Mesh mesh = subdivided_box(10 * m, m, m);
    for (auto& p : mesh.positions) p = glm::vec3(p.x * length, (p.y - 0.5f) * width, (p.z - 0.5f) * width);
    compute_vertex_normals(mesh);
    return mesh;
}

}  // namespace simffd
