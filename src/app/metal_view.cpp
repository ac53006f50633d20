#include "metal_view.hpp"

#include <algorithm>
#include <cmath>

#include <simffd/metal.hpp>

#include "colors.hpp"

namespace simffd::app {

VertexColor metal_color(float t, float risk) {
    // Steel grey, darkening with the oxide of a hot surface.
    const glm::vec3 grey(0.56f, 0.58f, 0.62f), oxide(0.22f, 0.2f, 0.2f);
    glm::vec3 albedo = glm::mix(grey, oxide, 0.6f * ease(500.0f, 900.0f, t));
    // Risk: blue from 0.7 to 1 (near yield), magenta beyond (bending plastically).
    const glm::vec3 near_yield(0.15f, 0.35f, 1.0f), yielding(0.95f, 0.15f, 0.85f);
    const glm::vec3 risk_color = glm::mix(near_yield, yielding, ease(1.0f, 1.3f, risk));
    albedo = glm::mix(albedo, risk_color, 0.85f * ease(0.7f, 1.0f, risk));
    // Incandescence from ~800 K: dark red → orange → yellow at 1400 K. Kept below full so
    // the risk tint still reads through a glowing cell.
    const float g = ease(750.0f, 1400.0f, t);
    const glm::vec3 glow = g < 0.5f ? glm::mix(glm::vec3(0.5f, 0.03f, 0.0f), glm::vec3(1.0f, 0.38f, 0.03f), g / 0.5f)
                                    : glm::mix(glm::vec3(1.0f, 0.38f, 0.03f), glm::vec3(1.0f, 0.85f, 0.4f), (g - 0.5f) / 0.5f);
    return {pack_color(albedo), pack_color(glow * (0.75f * g))};
}

MetalView::MetalView(const Binding& b, std::span<const glm::vec3> rest, const MetalParams& params)
    : binding_(b), params_(params), risk_(b.lattice.cell_count(), 0.0f) {
    cell_of_vertex_.resize(rest.size());
    for (std::size_t v = 0; v < rest.size(); ++v) {
        const float z = std::floor(b.lattice.to_grid(rest[v]).z);
        cell_of_vertex_[v] = std::clamp(std::isfinite(z) ? int(z) : 0, 0, b.lattice.cells.z - 1);
    }
}

void MetalView::update(std::span<const glm::vec4> face_values) {
    metal_risk(binding_, face_values, params_, risk_);
}

void MetalView::colors(std::span<const float> temperature, std::span<VertexColor> out) const {
    for (std::size_t v = 0; v < out.size() && v < temperature.size(); ++v)
        out[v] = metal_color(temperature[v], risk_[std::size_t(cell_of_vertex_[v])]);
}

bool MetalView::carries_no_moment() const {
    return std::all_of(binding_.cell_data.begin(), binding_.cell_data.end(),
                       [](const glm::vec4& c) { return c.x == 0.0f; });
}

float MetalView::max_risk() const {
    return risk_.empty() ? 0.0f : *std::max_element(risk_.begin(), risk_.end());
}

}  // namespace simffd::app
