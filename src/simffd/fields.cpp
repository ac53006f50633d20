#include <simffd/fields.hpp>

#include <string>

#include <simffd/detail/shared_math.hpp>
#include <simffd/error.hpp>

namespace simffd {

void validate_fields(const FieldsView& fields, const MeshView& mesh) {
    if (!fields.temperature || !fields.pyrolysis_rate)
        throw Error("fields: temperature and pyrolysis_rate must both be given");
    const bool per_vertex = fields.domain == FieldDomain::per_vertex;
    const std::size_t expected = per_vertex ? mesh.vertex_count : mesh.triangle_count();
    if (fields.count != expected)
        throw Error("fields: " + std::to_string(fields.count) + " values given, the mesh has " +
                    std::to_string(expected) + (per_vertex ? " vertices" : " triangles"));
}

void average_faces(const FaceBins& bins, const MeshView& mesh, const FieldsView& fields,
                   std::vector<glm::vec4>& face_values) {
    validate_fields(fields, mesh);
    const bool per_vertex = fields.domain == FieldDomain::per_vertex;
    face_values.assign(bins.face_count(), glm::vec4(0.0f));
    for (std::size_t f = 0; f < bins.face_count(); ++f) {
        glm::vec3 sum(0.0f);
        for (std::uint32_t e = bins.offsets[f]; e < bins.offsets[f + 1]; ++e) {
            const std::uint32_t t = bins.triangles[e];
            float temperature, rate;
            if (per_vertex) {
                const std::uint32_t* tri = mesh.indices + 3 * std::size_t(t);
                temperature = shared::simffd_triangle_value(
                    fields.temperature[tri[0]], fields.temperature[tri[1]], fields.temperature[tri[2]]);
                rate = shared::simffd_triangle_value(fields.pyrolysis_rate[tri[0]],
                                                     fields.pyrolysis_rate[tri[1]],
                                                     fields.pyrolysis_rate[tri[2]]);
            } else {
                temperature = fields.temperature[t];
                rate = fields.pyrolysis_rate[t];
            }
            sum = shared::simffd_face_accumulate(sum, bins.areas[e], temperature, rate);
        }
        face_values[f] = shared::simffd_face_mean(sum);
    }
}

}  // namespace simffd
