#include "gpu_models.hpp"

#include <string>

#include <simffd/error.hpp>
#include <simffd/match.hpp>

#include "drive_spv.h"
#include "highlight_drive_spv.h"
#include "highlight_lattice_spv.h"
#include "match_lattice_spv.h"
#include "metal_drive_spv.h"
#include "metal_lattice_spv.h"
#include "sheet_lattice_spv.h"

namespace simffd::vk::detail {

namespace {

bool never(const DeformerSettings&) {
    return false;
}

const GpuModel kMatch{
    .model = Model::match,
    .drive_spirv = ::simffd_spv_drive,
    .drive_kernel_name = "drive",
    .lattice_spirv = ::simffd_spv_match_lattice,
    .lattice_kernel_name = "match_lattice",
    .uses_spring_kernel = never,
    .pack = [](const Binding& b, const DeformerSettings& s, gpu::GpuParams& p) {
        p.drive = {s.match.alpha, s.match.beta, s.match.temperature_threshold,
                   s.match.pyrolysis_threshold};
        const glm::vec2 limits = match_bend_limits(b.lattice, s.match);
        p.accumulate = {s.match.max_angle, s.match.instantaneous ? 1.0f : 0.0f, limits.x, limits.y};
        p.model_layout = {anchor_slice(b.lattice, s.match.anchor), 2, 1, 0};
    },
};

const GpuModel kSheet{
    .model = Model::sheet,
    .drive_spirv = ::simffd_spv_drive,
    .drive_kernel_name = "drive",
    .lattice_spirv = ::simffd_spv_sheet_lattice,
    .lattice_kernel_name = "sheet_lattice",
    .uses_spring_kernel = [](const DeformerSettings& s) {
        return s.sheet.method == SheetMethod::springs;
    },
    .pack = [](const Binding&, const DeformerSettings& s, gpu::GpuParams& p) {
        p.drive = {s.sheet.alpha, s.sheet.beta, s.sheet.temperature_threshold,
                   s.sheet.pyrolysis_threshold};
        p.accumulate = {s.sheet.max_fold, s.sheet.instantaneous ? 1.0f : 0.0f, 0.0f, 0.0f};
        p.model_params[0] = {s.sheet.contraction, s.sheet.max_contraction, 0.0f, 0.0f};  // springs
        p.model_layout = {0, 1, 0, 0};
    },
};

// The caller's lattice: no kernel, nothing to pack (no drive, no accumulation).
const GpuModel kLattice{
    .model = Model::lattice,
    .drive_spirv = {},
    .drive_kernel_name = nullptr,
    .lattice_spirv = {},
    .lattice_kernel_name = nullptr,
    .uses_spring_kernel = never,
    .pack = [](const Binding&, const DeformerSettings&, gpu::GpuParams& p) {
        p.drive = glm::vec4(0.0f);
        p.accumulate = glm::vec4(0.0f);
        p.model_layout = glm::ivec4(0);
    },
};

// Its own drive (the neighbourhood mean and the clock) and lattice kernels; the constants in
// model_params: [0] = (low, high, gain, radius), [1] = (ramp time, keep bounds, 0, 0).
const GpuModel kHighlight{
    .model = Model::highlight,
    .drive_spirv = ::simffd_spv_highlight_drive,
    .drive_kernel_name = "highlight_drive",
    .lattice_spirv = ::simffd_spv_highlight_lattice,
    .lattice_kernel_name = "highlight_lattice",
    .uses_spring_kernel = never,
    .pack = [](const Binding&, const DeformerSettings& s, gpu::GpuParams& p) {
        const HighlightParams& h = s.highlight;
        p.drive = glm::vec4(0.0f);
        p.accumulate = glm::vec4(0.0f);  // no clamp, not instantaneous
        p.model_layout = glm::ivec4(0);
        p.model_params[0] = {h.low, h.high, h.gain, float(h.radius)};
        p.model_params[1] = {h.ramp_time, h.keep_bounds ? 1.0f : 0.0f, 0.0f, 0.0f};
    },
};

// The metal: its own drive (metal_drive.comp, the material in `drive`) and lattice kernel
// (the match's chain, and a roller's turn when both ends are held).
const GpuModel kMetal{
    .model = Model::metal,
    .drive_spirv = ::simffd_spv_metal_drive,
    .drive_kernel_name = "metal_drive",
    .lattice_spirv = ::simffd_spv_metal_lattice,
    .lattice_kernel_name = "metal_lattice",
    .uses_spring_kernel = never,
    .pack = [](const Binding& b, const DeformerSettings& s, gpu::GpuParams& p) {
        const MetalParams& m = s.metal;
        const glm::vec2 down = b.cell_data.empty() ? glm::vec2(0.0f) : glm::vec2(b.cell_data[0].z, b.cell_data[0].w);
        const int anchor = anchor_slice(b.lattice, m.anchor);
        p.drive = {m.yield_strength, m.reference_temperature, m.softening_temperature,
                   m.min_yield_fraction};
        p.accumulate = {m.max_angle, 0.0f, 0.0f, 0.0f};
        p.model_params[0] = {m.plastic_rate, m.reference_temperature, down.x, down.y};
        // x: the anchor (pin) slice, y: the roller slice, w: both ends held.
        p.model_layout = {anchor, anchor == 0 ? b.lattice.cells.z : 0, 0, m.both_ends ? 1 : 0};
    },
};

}  // namespace

const GpuModel& gpu_model(Model model) {
    // The one registry: one line per model, in enum order.
    static const GpuModel* const registry[] = {&kMatch, &kSheet, &kLattice, &kHighlight, &kMetal};
    const auto index = static_cast<std::size_t>(model);
    if (index >= std::size(registry) || registry[index]->model != model)
        throw Error("VulkanDeformer: unknown model " + std::to_string(static_cast<int>(model)));
    return *registry[index];
}

}  // namespace simffd::vk::detail
