#include "gpu_tables.hpp"

#include <cstring>

#include <simffd/models.hpp>

#include "gpu_models.hpp"

namespace simffd::vk::detail {

namespace {

glm::vec4 v4(glm::vec3 v) {
    return glm::vec4(v, 0.0f);
}

}  // namespace

Mesh copy_rest_mesh(const MeshView& view) {
    validate_mesh(view);
    Mesh m;
    m.positions.resize(view.vertex_count);
    for (std::size_t v = 0; v < view.vertex_count; ++v) m.positions[v] = view.position(v);
    m.indices.assign(view.indices, view.indices + view.index_count);
    if (view.normals) {
        m.normals.resize(view.vertex_count);
        for (std::size_t v = 0; v < view.vertex_count; ++v) m.normals[v] = view.normal(v);
    } else {
        compute_vertex_normals(m);
    }
    return m;
}

gpu::GpuParams make_params(const Binding& b, const DeformerSettings& s) {
    const Lattice& l = b.lattice;
    gpu::GpuParams p{};
    p.lattice_origin = v4(l.frame.origin);
    p.lattice_x = l.grid_axis(0);
    p.lattice_y = l.grid_axis(1);
    p.lattice_z = l.grid_axis(2);
    p.lattice_cell_size = v4(l.cell_size());
    p.lattice_cells = glm::ivec4(l.cells, 0);
    p.object_to_world = s.object_to_world;
    // As apply_deformation: the inverse transpose of the upper 3×3.
    p.normal_to_world = glm::mat4(glm::transpose(glm::inverse(glm::mat3(s.object_to_world))));
    p.sheet_shape = {s.sheet.lift, s.sheet.pull, s.sheet.falloff, s.sheet.reach};
    p.sheet_policy = {std::uint32_t(s.sheet.window), std::uint32_t(s.sheet.axis_policy),
                      s.sheet.seed,
                      std::uint32_t(s.sheet.fold_mode) | (std::uint32_t(s.sheet.method) << 4)};
    p.relax = {s.relax.tau, s.relax.omega, s.sheet.sink, 0.0f};
    gpu_model(b.model).pack(b, s, p);  // drive, accumulate, model_layout, model_params
    return p;
}

GpuTables build_gpu_tables(const Binding& b, const Mesh& rest, const DeformerSettings& s) {
    GpuTables t;
    t.params = make_params(b, s);
    const std::size_t entries = b.faces.triangles.size();
    t.bin_entries.resize(entries);
    for (std::size_t e = 0; e < entries; ++e)
        t.bin_entries[e] = glm::uvec4(b.faces.triangles[e], b.faces.corners[e]);
    t.rest_lattice.reserve(b.rest_lattice.size());
    for (glm::vec3 v : b.rest_lattice) t.rest_lattice.push_back(v4(v));
    for (glm::vec3 c : model_definition(b.model).pivots(b.lattice)) t.pivots.push_back(v4(c));
    t.cell_data = b.cell_data;
    if (t.cell_data.empty()) t.cell_data.emplace_back(0.0f);  // a binding is never empty
    t.pinned.assign(b.rest_lattice.size(), 0);
    for (std::size_t v = 0; v < b.pinned.size() && v < t.pinned.size(); ++v) t.pinned[v] = b.pinned[v];
    const std::size_t vertices = rest.positions.size();
    t.rest_vertices.resize(6 * vertices);
    for (std::size_t v = 0; v < vertices; ++v) {
        std::memcpy(&t.rest_vertices[6 * v], &rest.positions[v], 3 * sizeof(float));
        std::memcpy(&t.rest_vertices[6 * v + 3], &rest.normals[v], 3 * sizeof(float));
    }
    return t;
}

}  // namespace simffd::vk::detail
