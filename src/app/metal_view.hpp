// The metal scene's view of a run (docs/design.md §12): the fracture risk per cell from the
// deformer's face values (either backend: the risk is a function of them), the cell of every
// vertex, and the colours: grey metal glowing dark red → orange → yellow with temperature,
// tinted blue as a cell nears its yield moment (risk 0.7 … 1) and magenta where it yields.
#pragma once

#include <span>
#include <vector>

#include <simffd/deformer.hpp>

#include "renderer.hpp"

namespace simffd::app {

// Glow and risk colour of one vertex at temperature T (K) in a cell of risk r.
VertexColor metal_color(float temperature, float risk);

class MetalView {
public:
    // The rest mesh (object space) and the deformer's binding and settings (Model::metal).
    MetalView(const Binding& binding, std::span<const glm::vec3> rest_positions, const MetalParams& params);
    // The risk per cell from this step's face values.
    void update(std::span<const glm::vec4> face_values);
    // Per vertex colours from the burn's temperatures.
    void colors(std::span<const float> temperature, std::span<VertexColor> out) const;
    const std::vector<float>& risk() const { return risk_; }
    // True when no cell carries a bending moment (gravity along the bar: a --mesh file is
    // scaled and centred, not rotated, so a bar along z never sags).
    bool carries_no_moment() const;
    float max_risk() const;

private:
    const Binding& binding_;
    MetalParams params_;
    std::vector<int> cell_of_vertex_;
    std::vector<float> risk_;
};

}  // namespace simffd::app
