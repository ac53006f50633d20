#include <simffd/fields.hpp>

#include <algorithm>
#include <cstdint>
#include <string>

#include <simffd/detail/parallel.hpp>
#include <simffd/detail/shared_math.hpp>
#include <simffd/error.hpp>

namespace simffd {

void validate_fields(const FieldsView& fields, const MeshView& mesh) {
    if (!fields.temperature || !fields.pyrolysis_rate)
        throw Error("fields: temperature and pyrolysis_rate must both be given");
    if (fields.domain != FieldDomain::per_vertex && fields.domain != FieldDomain::per_triangle)
        throw Error("fields: unknown field domain " + std::to_string(int(fields.domain)));
    const bool per_vertex = fields.domain == FieldDomain::per_vertex;
    const std::size_t expected = per_vertex ? mesh.vertex_count : mesh.triangle_count();
    if (fields.count != expected)
        throw Error("fields: " + std::to_string(fields.count) + " values given, the mesh has " +
                    std::to_string(expected) + (per_vertex ? " vertices" : " triangles"));
}

namespace {

// The fixed pairwise tree over the lanes of one block or face (FaceBins): the same adds
// in the same order as the shared-memory tree of shaders/average.comp and
// average_faces.comp, so both backends round alike.
glm::vec3 lane_tree(glm::vec3 (&lanes)[kAverageLanes]) {
    for (std::uint32_t s = kAverageLanes / 2; s > 0; s /= 2)
        for (std::uint32_t i = 0; i < s; ++i) lanes[i] = lanes[i] + lanes[i + s];
    return lanes[0];
}

// One block's (Σ A·T, Σ A·dP/dt, Σ A) over its finite triangles. Lane i takes entries
// begin + i + k·kAverageLanes for k = 0, 1, ...: walking the entries in order visits each
// lane's entries in that same order. simffd_face_accumulate drops no-data triangles.
template <bool PerVertex>
glm::vec3 block_sum(const FaceBins& bins, const FieldsView& fields, std::uint32_t begin,
                    std::uint32_t end, glm::vec2 ref) {
    glm::vec3 lanes[kAverageLanes];
    for (glm::vec3& l : lanes) l = glm::vec3(0.0f);
    const float* const T = fields.temperature;
    const float* const P = fields.pyrolysis_rate;
    // Row k of the block is entries begin + k·kAverageLanes + i, i the lane: rows in order
    // give each lane its entries in order. The triangle values of a row are formed first
    // (independent gathers), then added lane by lane.
    float t[kAverageLanes], p[kAverageLanes];
    for (std::uint32_t row = begin; row < end; row += kAverageLanes) {
        const std::uint32_t n = std::min(kAverageLanes, end - row);
        for (std::uint32_t i = 0; i < n; ++i) {
            if constexpr (PerVertex) {
                const glm::uvec3 c = bins.corners[row + i];
                t[i] = shared::simffd_triangle_value(T[c.x], T[c.y], T[c.z]);
                p[i] = shared::simffd_triangle_value(P[c.x], P[c.y], P[c.z]);
            } else {
                const std::uint32_t tri = bins.triangles[row + i];
                t[i] = T[tri];
                p[i] = P[tri];
            }
        }
        for (std::uint32_t i = 0; i < n; ++i)
            lanes[i] = shared::simffd_face_accumulate(lanes[i], bins.areas[row + i], t[i] - ref.x,
                                                      p[i] - ref.y);
    }
    return lane_tree(lanes);
}

// One block in the per-vertex form: (Σ w·T, Σ w·dP/dt) over its distinct vertices, lane i
// taking vertices i, i + kAverageLanes, ..., then the tree; the block's area from the
// table. A non-finite sum means some vertex value is no data: the block is summed per
// triangle instead, which leaves out exactly the triangles that touch it.
glm::vec3 block_sum_per_vertex(const FaceBins& bins, const FieldsView& fields, std::size_t b,
                               glm::vec2 ref) {
    glm::vec2 lanes[kAverageLanes];
    for (glm::vec2& l : lanes) l = glm::vec2(0.0f);
    const float* const T = fields.temperature;
    const float* const P = fields.pyrolysis_rate;
    const std::uint32_t begin = bins.block_vertex_offsets[b], end = bins.block_vertex_offsets[b + 1];
    for (std::uint32_t row = begin; row < end; row += kAverageLanes) {
        const std::uint32_t n = std::min(kAverageLanes, end - row);
        for (std::uint32_t i = 0; i < n; ++i) {
            const std::uint32_t v = bins.block_vertices[row + i];
            const float w = bins.block_vertex_weights[row + i];
            lanes[i] = lanes[i] + glm::vec2(w * (T[v] - ref.x), w * (P[v] - ref.y));
        }
    }
    for (std::uint32_t s = kAverageLanes / 2; s > 0; s /= 2)
        for (std::uint32_t i = 0; i < s; ++i) lanes[i] = lanes[i] + lanes[i + s];
    if (!shared::simffd_is_finite(lanes[0].x) || !shared::simffd_is_finite(lanes[0].y))
        return block_sum<true>(bins, fields, bins.block_starts[b], bins.block_starts[b + 1], ref);
    return glm::vec3(lanes[0], bins.block_areas[b]);
}

// A face's mean from its blocks' sums: lane i sums blocks i, i + kAverageLanes, ... in
// order, then the tree.
glm::vec4 face_mean(const std::vector<glm::vec3>& block_sums, std::uint32_t begin,
                    std::uint32_t end, glm::vec2 ref) {
    glm::vec3 lanes[kAverageLanes];
    for (glm::vec3& l : lanes) l = glm::vec3(0.0f);
    for (std::uint32_t b = begin, lane = 0; b < end; ++b, lane = (lane + 1) % kAverageLanes)
        lanes[lane] = lanes[lane] + block_sums[b];
    const glm::vec3 sum = lane_tree(lanes);
    return sum.z > 0.0f ? glm::vec4(ref.x + sum.x / sum.z, ref.y + sum.y / sum.z, sum.z, 0.0f)
                        : glm::vec4(0.0f);
}

// A face's reference value (FaceBins): its reference vertex's or triangle's, 0 for a
// component that is no data.
glm::vec2 face_ref(const FaceBins& bins, const FieldsView& fields, std::size_t f) {
    const std::uint32_t i =
        fields.domain == FieldDomain::per_vertex ? bins.face_refs[f].x : bins.face_refs[f].y;
    const float t = fields.temperature[i], p = fields.pyrolysis_rate[i];
    return {shared::simffd_is_finite(t) ? t : 0.0f, shared::simffd_is_finite(p) ? p : 0.0f};
}

}  // namespace

void average_faces(const FaceBins& bins, const MeshView& mesh, const FieldsView& fields,
                   std::vector<glm::vec4>& face_values, int threads) {
    validate_fields(fields, mesh);
    const bool per_vertex = fields.domain == FieldDomain::per_vertex;
    const std::size_t faces = bins.face_count();
    face_values.assign(faces, glm::vec4(0.0f));
    if (faces == 0) return;
    if (per_vertex && (bins.corners.size() != bins.triangles.size() ||
                       bins.block_vertex_offsets.size() != bins.block_count() + 1))
        throw Error("average_faces: the bins have no vertex tables (build them with bin_triangles)");
    if (bins.block_offsets.size() != faces + 1 || bins.face_refs.size() != faces)
        throw Error("average_faces: the bins have no blocks (call build_average_blocks)");
    // Every block is a pure function of its entries, every face of its blocks' sums, so
    // the split over threads cannot change a bit.
    const std::size_t blocks = bins.block_count();
    std::vector<glm::vec2> refs(faces);
    for (std::size_t f = 0; f < faces; ++f)
        refs[f] = bins.offsets[f] < bins.offsets[f + 1] ? face_ref(bins, fields, f) : glm::vec2(0.0f);
    std::vector<glm::vec3> block_sums(blocks);
    detail::parallel_for(blocks, threads, 16, [&](std::size_t b, std::size_t e) {
        for (std::size_t k = b; k < e; ++k)
            block_sums[k] = per_vertex
                                ? block_sum_per_vertex(bins, fields, k, refs[bins.block_faces[k]])
                                : block_sum<false>(bins, fields, bins.block_starts[k],
                                                   bins.block_starts[k + 1], refs[bins.block_faces[k]]);
    });
    detail::parallel_for(faces, threads, 1024, [&](std::size_t b, std::size_t e) {
        for (std::size_t f = b; f < e; ++f)
            face_values[f] = face_mean(block_sums, bins.block_offsets[f], bins.block_offsets[f + 1], refs[f]);
    });
}

}  // namespace simffd
