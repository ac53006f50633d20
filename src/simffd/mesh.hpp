// Meshes as the caller's data (meshoptimizer style): strided float positions/normals and
// uint32 triangle indices the caller owns, plus procedural test meshes that simffd owns.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/export.hpp>

namespace simffd {

// A read-only view of a triangle mesh. Strides are in bytes, at least 3 floats and a
// multiple of 4. `normals` may be null. The data must outlive every call that takes the view.
//
// Thread safety: a non-owning view (plain data); concurrent reads are safe, and so is
// concurrent use by simffd calls, which only read through it. The viewed arrays must not
// change during a call that reads them.
struct MeshView {
    const float* positions = nullptr;
    std::size_t vertex_count = 0;
    std::size_t position_stride = 3 * sizeof(float);
    const float* normals = nullptr;
    std::size_t normal_stride = 3 * sizeof(float);
    const std::uint32_t* indices = nullptr;
    std::size_t index_count = 0;  // 3 per triangle

    std::size_t triangle_count() const { return index_count / 3; }
    glm::vec3 position(std::size_t v) const { return load(positions, position_stride, v); }
    glm::vec3 normal(std::size_t v) const { return load(normals, normal_stride, v); }

private:
    static glm::vec3 load(const float* base, std::size_t stride, std::size_t v) {
        const float* p = reinterpret_cast<const float*>(
            reinterpret_cast<const unsigned char*>(base) + v * stride);
        return {p[0], p[1], p[2]};
    }
};

// Largest |coordinate| accepted, so that no stage can overflow a float.
inline constexpr float kMaxCoordinate = 1e15f;

// Throws simffd::Error unless the view is usable: non-empty, strides valid, index count a
// multiple of 3, every index < vertex_count, positions finite and within ±kMaxCoordinate,
// normals finite, at least one
// triangle with non-zero area. The message names the first offending index.
SIMFFD_API void validate_mesh(const MeshView& mesh);

// A mesh simffd owns (procedural meshes, loaded files, test data).
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct SIMFFD_API Mesh {
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;  // empty or one per position
    std::vector<std::uint32_t> indices;

    MeshView view() const;
};

// Area-weighted smooth vertex normals; replaces mesh.normals.
SIMFFD_API void compute_vertex_normals(Mesh& mesh);

// Largest `target_vertices` the procedural meshes accept (2^24, about 0.4 GB of mesh).
inline constexpr std::size_t kMaxProceduralVertices = std::size_t(1) << 24;

// A matchstick lying along +x (head at +x, world up +z): a 5 × 0.22 × 0.22 box (units: cm)
// whose last 12% swells into a rounded head, a closed solid with about `target_vertices`
// vertices (at least ~100). Throws simffd::Error for target_vertices > kMaxProceduralVertices.
SIMFFD_API Mesh make_matchstick(std::size_t target_vertices);

// A sheet of paper in the xy plane: 8 × 6 × 0.02 (cm), a closed thin box with about
// `target_vertices` vertices (at least ~16). Throws simffd::Error for target_vertices >
// kMaxProceduralVertices.
SIMFFD_API Mesh make_sheet(std::size_t target_vertices);

// A metal bar along +x (held end at x = 0, world up +z): a 10 × 1 × 1 box (cm), a closed
// solid with about `target_vertices` vertices (at least ~50), ten times as many quads along
// its length as across, so it bends smoothly. Throws simffd::Error for target_vertices >
// kMaxProceduralVertices.
SIMFFD_API Mesh make_bar(std::size_t target_vertices);

}  // namespace simffd
