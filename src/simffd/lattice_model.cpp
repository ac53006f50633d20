// The plain FFD of every DCC tool (issue 14.5) as a model: an axis-aligned lattice of
// DeformerSettings::lattice_cells whose deformed points the caller sets
// (Deformer::set_lattice). No faces, drive, state or pins; the step only applies.
#include <cmath>
#include <string>

#include <simffd/error.hpp>
#include <simffd/models.hpp>

namespace simffd {

void validate_lattice_points(const Lattice& l, std::span<const glm::vec3> deformed) {
    if (deformed.size() != l.vertex_count())
        throw Error("set_lattice: " + std::to_string(deformed.size()) + " points given; the " +
                    std::to_string(l.cells.x) + "x" + std::to_string(l.cells.y) + "x" +
                    std::to_string(l.cells.z) + "-cell lattice has " +
                    std::to_string(l.vertex_count()));
    for (std::size_t v = 0; v < deformed.size(); ++v)
        for (int a = 0; a < 3; ++a)
            if (!(std::abs(deformed[v][a]) <= kMaxCoordinate))  // NaN fails too
                throw Error("set_lattice: point " + std::to_string(v) +
                            " is not finite or beyond ±1e15");
}

const ModelDefinition& lattice_model_definition() {
    static const ModelDefinition definition{
        .model = Model::lattice,
        .name = "lattice",
        .simulated = false,
        .cells = [](const DeformerSettings& s) { return s.lattice_cells; },
        .fit = [](const MeshView& mesh, const DeformerSettings& s) {
            return fit_lattice(mesh, Frame{}, s.lattice_cells, s.padding);  // world axes
        },
        .face_count = [](const Lattice&) { return std::size_t(0); },
        .face_of_triangle = [](const Lattice&, glm::vec3, glm::vec3) { return -1L; },
        .pinned = [](const Lattice& l, const DeformerSettings&) {
            return std::vector<std::uint8_t>(l.vertex_count(), 0);
        },
        .pivots = [](const Lattice&) { return std::vector<glm::vec3>{}; },
        .cell_data = nullptr,
        .drive = nullptr,  // not simulated: the step never asks
        .accumulation = nullptr,
        .deform = nullptr,
    };
    return definition;
}

}  // namespace simffd
