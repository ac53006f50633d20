#include <simffd/fields.hpp>

#include <algorithm>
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

// One face's sum, in CSR order: simffd_face_accumulate is the sequential chain the GPU
// runs too. (Forming the triangle values a block ahead of the chain, with or without
// software prefetch, and interleaving several faces were both measured slower.)
template <bool PerVertex>
glm::vec4 face_value(const FaceBins& bins, const MeshView& mesh, const FieldsView& fields,
                     std::size_t f) {
    glm::vec3 sum(0.0f);
    for (std::uint32_t e = bins.offsets[f]; e < bins.offsets[f + 1]; ++e) {
        const std::uint32_t t = bins.triangles[e];
        float temperature, rate;
        if constexpr (PerVertex) {
            const std::uint32_t* tri = mesh.indices + 3 * std::size_t(t);
            temperature = shared::simffd_triangle_value(fields.temperature[tri[0]], fields.temperature[tri[1]],
                                                        fields.temperature[tri[2]]);
            rate = shared::simffd_triangle_value(fields.pyrolysis_rate[tri[0]], fields.pyrolysis_rate[tri[1]],
                                                 fields.pyrolysis_rate[tri[2]]);
        } else {
            temperature = fields.temperature[t];
            rate = fields.pyrolysis_rate[t];
        }
        sum = shared::simffd_face_accumulate(sum, bins.areas[e], temperature, rate);
    }
    return shared::simffd_face_mean(sum);
}

}  // namespace

void average_faces(const FaceBins& bins, const MeshView& mesh, const FieldsView& fields,
                   std::vector<glm::vec4>& face_values, int threads) {
    validate_fields(fields, mesh);
    const bool per_vertex = fields.domain == FieldDomain::per_vertex;
    const std::size_t faces = bins.face_count();
    face_values.assign(faces, glm::vec4(0.0f));
    if (faces == 0) return;
    // Split by triangles, not faces (their sizes differ widely): the chunk [b, e) of bin
    // entries owns the faces whose lists start in it; the last chunk also owns the empty
    // faces at the end.
    const std::size_t entries = bins.offsets[faces];
    const auto first_face_at = [&](std::size_t entry) {
        return std::size_t(std::lower_bound(bins.offsets.begin(), bins.offsets.begin() + std::ptrdiff_t(faces),
                                            std::uint32_t(entry)) - bins.offsets.begin());
    };
    detail::parallel_for(std::max<std::size_t>(entries, 1), threads, [&](std::size_t b, std::size_t e) {
        const std::size_t f_end = e >= entries ? faces : first_face_at(e);
        for (std::size_t f = first_face_at(b); f < f_end; ++f)
            face_values[f] = per_vertex ? face_value<true>(bins, mesh, fields, f)
                                        : face_value<false>(bins, mesh, fields, f);
    });
}

}  // namespace simffd
