#include <simffd/normals.hpp>

#include <string>

#include <simffd/detail/parallel.hpp>
#include <simffd/detail/shared_math.hpp>
#include <simffd/error.hpp>

namespace simffd {

namespace {

// Σ corner terms of vertex v at positions `p` (the one loop both builders and the step use).
glm::vec3 corner_sum(const VertexCorners& c, std::span<const glm::vec3> p, std::size_t v) {
    glm::vec3 sum(0.0f);
    for (std::uint32_t e = c.offsets[v]; e < c.offsets[v + 1]; ++e)
        sum += shared::simffd_corner_normal(p[v], p[c.corners[e].x], p[c.corners[e].y]);
    return sum;
}

}  // namespace

VertexCorners build_vertex_corners(const MeshView& rest) {
    const std::size_t vertices = rest.vertex_count, triangles = rest.index_count / 3;
    if (3 * triangles > UINT32_MAX) throw Error("smooth normals: more than 2^32 corners");
    VertexCorners c;
    c.offsets.assign(vertices + 1, 0);
    for (std::size_t i = 0; i < 3 * triangles; ++i) ++c.offsets[rest.indices[i] + 1];
    for (std::size_t v = 0; v < vertices; ++v) c.offsets[v + 1] += c.offsets[v];
    c.corners.resize(3 * triangles);
    std::vector<std::uint32_t> fill(c.offsets.begin(), c.offsets.end() - 1);
    for (std::size_t t = 0; t < triangles; ++t)
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t v = rest.indices[3 * t + k];
            c.corners[fill[v]++] = {rest.indices[3 * t + (k + 1) % 3], rest.indices[3 * t + (k + 2) % 3]};
        }
    if (!rest.normals) return c;
    std::vector<glm::vec3> p(vertices);
    for (std::size_t v = 0; v < vertices; ++v) p[v] = rest.position(v);
    for (std::size_t v = 0; v < vertices; ++v)
        if (glm::dot(corner_sum(c, p, v), rest.normal(v)) < 0.0f)
            for (std::uint32_t e = c.offsets[v]; e < c.offsets[v + 1]; ++e)
                c.corners[e] = {c.corners[e].y, c.corners[e].x};
    return c;
}

float normal_orientation(const glm::mat4& object_to_world) {
    return glm::determinant(glm::mat3(object_to_world)) < 0.0f ? -1.0f : 1.0f;
}

void smooth_normals(const VertexCorners& corners, std::span<const glm::vec3> world_positions,
                    const MeshView& rest, const glm::mat4& object_to_world,
                    std::span<glm::vec3> out, int threads) {
    const std::size_t n = corners.vertex_count();
    if (world_positions.size() != n || out.size() != n || rest.vertex_count != n)
        throw Error("smooth_normals: " + std::to_string(n) + " vertices in the table, " +
                    std::to_string(world_positions.size()) + " positions, " +
                    std::to_string(out.size()) + " outputs, " +
                    std::to_string(rest.vertex_count) + " rest vertices");
    const float orientation = normal_orientation(object_to_world);
    const glm::mat3 normal_world = glm::transpose(glm::inverse(glm::mat3(object_to_world)));
    detail::parallel_for(n, threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t v = begin; v < end; ++v) {
            glm::vec3 fallback(0.0f);
            if (rest.normals) {
                const glm::vec3 m = normal_world * rest.normal(v);
                const float len2 = glm::dot(m, m);
                if (len2 > 0.0f) fallback = m * (1.0f / std::sqrt(len2));
            }
            out[v] = shared::simffd_finish_normal(corner_sum(corners, world_positions, v),
                                                  orientation, fallback);
        }
    });
}

}  // namespace simffd
