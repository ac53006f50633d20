// Deterministic inputs shared by the CPU and Vulkan benchmarks.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/simffd.hpp>

namespace simffd::bench {

// A lattice bent like a burning match halfway through: a smooth arc of ~60° overall.
inline std::vector<glm::vec3> bent_match_lattice(const Lattice& lattice) {
    std::vector<glm::vec2> bend(std::size_t(lattice.cells.z), glm::vec2(0.01f, 1.0f / lattice.cells.z));
    std::vector<glm::vec3> out;
    match_lattice(lattice, bend, Anchor::start, out);
    return out;
}

// Per-vertex fields of a burn front travelling from the +x end, hotter on top (+z).
struct Fields {
    std::vector<float> temperature, pyrolysis_rate;
    FieldsView view() const { return {temperature.data(), pyrolysis_rate.data(), temperature.size()}; }
};
inline Fields burn_front_fields(const Mesh& mesh) {
    glm::vec3 lo(1e30f), hi(-1e30f);
    for (auto p : mesh.positions) lo = glm::min(lo, p), hi = glm::max(hi, p);
    Fields f;
    f.temperature.resize(mesh.positions.size());
    f.pyrolysis_rate.resize(mesh.positions.size());
    for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
        glm::vec3 t = (mesh.positions[v] - lo) / glm::max(hi - lo, glm::vec3(1e-6f));
        f.temperature[v] = 400.0f + 500.0f * t.x + 150.0f * t.z;
        f.pyrolysis_rate[v] = 0.02f * t.x;
    }
    return f;
}

// Bytes the apply stage moves per vertex: rest position + normal in, position + normal out
// (12 bytes each); the lattice itself is small and cached.
inline constexpr double kApplyBytesPerVertex = 4 * 12.0;

}  // namespace simffd::bench
