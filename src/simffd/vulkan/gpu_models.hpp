// The GPU half of each model (models.hpp has the CPU half): the kernel that builds its
// deformed lattice and how its parameters are packed into GpuParams. One entry per model,
// registered once in gpu_models.cpp. Internal to simffd::vulkan.
#pragma once

#include <cstdint>
#include <span>

#include <simffd/deformer.hpp>

#include "layout.hpp"

namespace simffd::vk::detail {

struct GpuModel {
    Model model;
    // face values → drive and state, one invocation per cell (bindings SIMFFD_DRIVE_*; the
    // shared drive.comp or the model's own); empty for a model without a simulation.
    std::span<const std::uint32_t> drive_spirv;
    const char* drive_kernel_name;
    // state → lattice_deformed, one invocation per lattice vertex (bindings
    // SIMFFD_LATTICE_*); empty for a model without one (the caller's lattice).
    std::span<const std::uint32_t> lattice_spirv;
    const char* lattice_kernel_name;
    // True where the lattice comes from spring_model.comp's sweeps instead of the kernel
    // above (the sheet's spring method).
    bool (*uses_spring_kernel)(const DeformerSettings& settings);
    // The model's part of the parameter block: drive, accumulate, model_layout, model_params.
    void (*pack)(const Binding& binding, const DeformerSettings& settings, gpu::GpuParams& params);
};

// Throws simffd::Error for a value that is no registered model.
const GpuModel& gpu_model(Model model);

}  // namespace simffd::vk::detail
