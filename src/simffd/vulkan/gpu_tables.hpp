// The host side of the tables the kernels read, built from a Binding (the same tables the
// CPU reference gathers over) in the GPU's layouts: vec4 for vec3 (std430 pads vec3 to 16
// bytes), uint for bytes. Needs no device: tests/gpu/test_gpu_tables.cpp checks them on
// the CPU. Internal to simffd::vulkan (not exported from a shared build).
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/deformer.hpp>

#include "layout.hpp"

namespace simffd::vk::detail {

// Thread safety: plain data.
struct GpuTables {
    gpu::GpuParams params{};                // the parameter block (uniform, std140)
    std::vector<glm::uvec4> bin_entries;    // per bin entry: triangle, its 3 vertex indices
    std::vector<glm::vec4> rest_lattice;    // per lattice vertex
    std::vector<glm::vec4> pivots;          // per cell: the model's pivots
    std::vector<glm::vec4> cell_data;       // Binding::cell_data, at least one element
    std::vector<std::uint32_t> pinned;      // per lattice vertex: 0/1
    std::vector<float> rest_vertices;       // per mesh vertex: position xyz, normal xyz
};

// The rest mesh as the CPU reference keeps it (CpuDeformer copies the view and computes
// area-weighted normals when it has none), so both backends bind the same data.
Mesh copy_rest_mesh(const MeshView& view);

// The parameter block: the lattice and transforms, then the model's own part (gpu_models).
gpu::GpuParams make_params(const Binding& binding, const DeformerSettings& settings);

// Every table above; `rest` is copy_rest_mesh of the mesh `binding` was made from.
GpuTables build_gpu_tables(const Binding& binding, const Mesh& rest,
                           const DeformerSettings& settings);

}  // namespace simffd::vk::detail
