// `--verify`: how far the Vulkan backend's stages are from the CPU reference's
// (docs/design.md §10).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <nlohmann/json.hpp>

#include <simffd/deformer.hpp>

namespace simffd::app {

// max |gpu − cpu| / max |cpu| over every component (floor 1e-6); a size mismatch, or a NaN
// on one side only, is infinite.
template <class V>
double relative_error(const std::vector<V>& gpu, const std::vector<V>& cpu) {
    if (gpu.size() != cpu.size()) return std::numeric_limits<double>::infinity();
    double diff = 0, scale = 0;
    for (std::size_t i = 0; i < cpu.size(); ++i)
        for (int c = 0; c < V::length(); ++c) {
            double a = gpu[i][c], b = cpu[i][c];
            if (std::isnan(a) != std::isnan(b)) return std::numeric_limits<double>::infinity();
            if (std::isnan(b)) continue;
            diff = std::max(diff, std::abs(a - b));
            scale = std::max(scale, std::abs(b));
        }
    return diff / std::max(scale, 1e-6);
}

// Max GPU−CPU difference per stage, relative to the largest magnitude of the CPU stage
// (so 1e-3 means 0.1% of the stage's range), over every step of the run.
struct StageErrors {
    double face_values = 0, drive = 0, state = 0, lattice_deformed = 0, lattice_relaxed = 0,
           positions = 0, normals = 0;
    double max() const;
    nlohmann::json to_json() const;
};
StageErrors compare_stages(const StageData& gpu, const StageData& cpu);

}  // namespace simffd::app
