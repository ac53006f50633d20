// The highlight run's inputs (docs/design.md §11): a built-in mesh, the static per-vertex
// field it shows (height, curvature or a text file), its colour ramp, and what the run
// reports about it. A user of the library, like src/burn.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json_fwd.hpp>

#include <simffd/lattice.hpp>
#include <simffd/mesh.hpp>

namespace simffd::app {

// The built-in highlight mesh: a sphere of radius 2 about (0, 0, 2) with four soft ridges
// around it (so that curvature varies too), about target_vertices vertices.
Mesh make_highlight_mesh(std::size_t target_vertices);

// A static per-vertex scalar and the range mapped onto the colour ramp and the model's
// [low, high] (the 1st and 99th percentiles, so that a few extreme vertices, e.g. the
// curvature at a crease, do not flatten the rest; a constant field gets a range centred on
// its value, which the model leaves neutral).
struct HighlightField {
    std::string name;           // height | curvature | the file's path
    std::vector<float> values;  // one per mesh vertex
    float min = 0, max = 0;     // over all vertices
    float low = 0, high = 1;    // the mapped range
};

// spec: "height" (the z coordinate, the up axis of every scene), "curvature" (the rank by
// area, 0..1, of the mean curvature magnitude |H|: the fraction of the surface flatter than
// the vertex; curvature_magnitude() is |H|), or the path
// of a text file of one finite float per vertex of the mesh as simffd loads it, separated by
// white space ('#' starts a comment to the end of its line). Throws simffd::Error naming
// the problem (file missing, a bad or non-finite value and its index, the wrong count).
HighlightField load_highlight_field(const std::string& spec, const Mesh& mesh);

// |H| per vertex (1/R on a sphere of radius R) from the cotangent Laplacian over barycentric
// areas, vertices welded by exact position (seams are no boundaries). Optionally each welded
// point's area (on its first vertex, 0 on the copies) and the vertex each one is welded to.
std::vector<float> curvature_magnitude(const Mesh& mesh, std::vector<double>* vertex_areas = nullptr,
                                       std::vector<std::uint32_t>* welded_to = nullptr);

// The ramp (viridis-like: dark blue → teal → yellow) at t in [0, 1], packed RGBA8.
std::uint32_t highlight_color(float t);

// summary.json's "highlight": the field and its ranges, and the volume ratio high/low:
// the mean volume change (deformed / rest, over the cell's 5 tets) of the quarter of the
// cells holding surface with the highest field mean (face_values[c].x), over that of the
// quarter with the lowest (null with fewer than 4 such cells).
nlohmann::json highlight_report(const HighlightField& field, const Lattice& lattice,
                                std::span<const glm::vec3> rest_lattice,
                                std::span<const glm::vec3> relaxed,
                                std::span<const glm::vec4> face_values);

}  // namespace simffd::app
