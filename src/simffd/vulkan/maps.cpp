// Batch maps (docs/design.md §8): map_forward / map_inverse, one invocation per query point, the
// points chunked like the mesh. The inverse uses simffd::InverseMap's tables, built on the
// CPU from the read-back relaxed lattice once per step and uploaded unchanged.
#include <algorithm>
#include <cstring>
#include <string>

#include "check.hpp"
#include "deformer_impl.hpp"

#include <simffd/inverse.hpp>

namespace simffd::vk {

void VulkanDeformer::Impl::ensure_map_capacity(std::size_t points) {
    if (points > UINT32_MAX)
        throw Error("VulkanDeformer: a map call takes at most 2^32 - 1 points, got " +
                    std::to_string(points));
    const std::size_t per_chunk = map_chunk_points();
    if (points > map_capacity) {
        // Grow geometrically (whole chunk granules), so a caller's growing batches reallocate
        // a logarithmic number of times.
        const std::size_t capacity =
            align_up(std::max(points, 2 * map_capacity), kChunkGranule);
        Buffer in(*ctx, capacity * kMapPointBytes, kStorage, MemoryUse::upload);
        Buffer out(*ctx, capacity * kMapResultBytes, kStorage, MemoryUse::readback);
        map_points = std::move(in);
        map_results = std::move(out);
        map_capacity = capacity;
    }
    const std::uint32_t sets = std::uint32_t((map_capacity + per_chunk - 1) / per_chunk);
    if (sets > map_pool_sets) {
        map_pool = create_pool(device, sets, gpu::SIMFFD_INVERSE_OUTPUT);
        map_pool_sets = sets;
    }
}

std::vector<VkDescriptorSet> VulkanDeformer::Impl::allocate_map_sets(const Kernel& kernel,
                                                                     std::size_t chunks) {
    // The previous call's sets are done with (every map call waits for its work).
    detail::check(vkResetDescriptorPool(device, map_pool.get(), 0), "vkResetDescriptorPool");
    std::vector<VkDescriptorSet> sets(chunks);
    for (VkDescriptorSet& set : sets) set = allocate_set(device, map_pool, kernel);
    return sets;
}

void VulkanDeformer::Impl::ensure_inverse_tables() {
    if (inverse_epoch == lattice_epoch) return;
    const Lattice& l = binding.lattice;
    const std::size_t lattice_vertices = l.vertex_count();
    const VkDeviceSize lattice_bytes = lattice_vertices * sizeof(glm::vec4);
    if (!lattice_readback.handle())
        lattice_readback =
            Buffer(*ctx, lattice_bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryUse::readback);
    ctx->submit_and_wait([&](VkCommandBuffer cmd) {
        detail::barrier_after_everything(cmd);
        const VkBufferCopy region{0, 0, lattice_bytes};
        vkCmdCopyBuffer(cmd, relaxed_result().handle(), lattice_readback.handle(), 1, &region);
        VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1,
                             &to_host, 0, nullptr, 0, nullptr);
    });
    std::vector<glm::vec3> deformed(lattice_vertices);
    const char* words = static_cast<const char*>(lattice_readback.mapped());
    for (std::size_t v = 0; v < lattice_vertices; ++v)
        std::memcpy(&deformed[v], words + v * sizeof(glm::vec4), sizeof(glm::vec3));
    inverse_epoch = ~std::uint64_t(0);  // stale until the new tables are up
    InverseMap map(l, deformed, settings.object_to_world);
    const InverseMapTables t = map.tables();

    // The tables in the kernel's layouts (vec4 for vec3), one section each.
    const std::size_t tets = t.x0.size();
    gpu::InverseGrid grid{};
    grid.world_to_object = t.world_to_object;
    grid.grid_origin = v4(t.grid_origin);
    grid.grid_cell_size = v4(t.grid_cell_size);
    grid.grid_resolution = glm::ivec4(t.grid_resolution, int(tets));
    std::vector<glm::vec4> geometry(4 * tets);
    std::vector<glm::uvec4> vertices(t.tet_vertices.begin(), t.tet_vertices.end());
    for (std::size_t e = 0; e < tets; ++e) {
        geometry[4 * e] = v4(t.x0[e]);
        for (int c = 0; c < 3; ++c) geometry[4 * e + 1 + c] = v4(t.inverse_edges[e][c]);
    }
    struct Section {
        const void* data;
        VkDeviceSize bytes;
        const char* what;
    };
    const std::array<Section, 5> sections{{
        {&grid, sizeof grid, "the inverse map's grid"},
        {geometry.data(), geometry.size() * sizeof(glm::vec4), "the inverse map's tet geometry"},
        {vertices.data(), vertices.size() * sizeof(glm::uvec4), "the inverse map's tet vertices"},
        {t.cell_offsets.data(), t.cell_offsets.size_bytes(), "the inverse map's grid offsets"},
        {t.cell_tets.data(), t.cell_tets.size_bytes(), "the inverse map's grid entries"},
    }};
    std::array<VkDeviceSize, 5> at{};
    VkDeviceSize total = 0;
    for (std::size_t i = 0; i < sections.size(); ++i) {
        check_binding_size(sections[i].bytes, sections[i].what);
        at[i] = total;
        total += align_up(std::max<VkDeviceSize>(sections[i].bytes, 4), kTableAlignment);
    }
    if (inverse_tables.size() < total || !inverse_tables.handle()) {
        inverse_tables = Buffer(*ctx, total, kStorage, MemoryUse::device);
        inverse_staging = Buffer(*ctx, total, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryUse::upload);
    }
    char* staging = static_cast<char*>(inverse_staging.mapped());
    for (std::size_t i = 0; i < sections.size(); ++i) {
        if (sections[i].bytes) std::memcpy(staging + at[i], sections[i].data, sections[i].bytes);
        // An empty table (no grid entries: every tet flat) still binds one word, never read.
        inverse_ranges[i] = {inverse_tables.handle(), at[i],
                             std::max<VkDeviceSize>(sections[i].bytes, 4)};
    }
    ctx->submit_and_wait([&](VkCommandBuffer cmd) {
        detail::barrier_after_everything(cmd);  // earlier queries are done reading the tables
        const VkBufferCopy region{0, 0, total};
        vkCmdCopyBuffer(cmd, inverse_staging.handle(), inverse_tables.handle(), 1, &region);
        detail::barrier_transfer_to_compute(cmd);
    });
    inverse_epoch = lattice_epoch;
}

void VulkanDeformer::map_rest_to_world(std::span<const glm::vec3> rest,
                                       std::span<glm::vec3> world) {
    if (rest.size() != world.size())
        throw Error("VulkanDeformer::map_rest_to_world: " + std::to_string(rest.size()) +
                    " rest points but room for " + std::to_string(world.size()));
    if (rest.empty()) return;
    Impl& m = *impl_;
    m.ensure_map_capacity(rest.size());
    std::memcpy(m.map_points.mapped(), rest.data(), rest.size_bytes());
    const std::vector<Chunk> chunks = split(rest.size(), m.map_chunk_points());
    const std::vector<VkDescriptorSet> sets = m.allocate_map_sets(*m.forward_kernel, chunks.size());
    for (std::size_t c = 0; c < chunks.size(); ++c) {
        const VkDeviceSize first = chunks[c].first, count = chunks[c].count;
        const BufferRange bindings[] = {
            whole(m.relaxed_result()),
            {m.map_points.handle(), first * kMapPointBytes, count * kMapPointBytes},
            {m.map_results.handle(), first * kMapPointBytes, count * kMapPointBytes}};
        detail::write_set(m.device, sets[c], whole(m.params), bindings);
    }
    m.ctx->submit_and_wait([&](VkCommandBuffer cmd) {
        detail::barrier_after_everything(cmd);  // after the step that made the lattice
        for (std::size_t c = 0; c < chunks.size(); ++c) {
            const gpu::MapPush push{chunks[c].count};
            m.forward_kernel->dispatch(cmd, sets[c], &push, push.point_count);
        }
        detail::barrier_compute_to_transfer_and_host(cmd);
    });
    std::memcpy(world.data(), m.map_results.mapped(), world.size_bytes());
}

void VulkanDeformer::map_world_to_rest(std::span<const glm::vec3> world,
                                       std::span<glm::vec3> rest, std::span<std::uint8_t> inside) {
    if (world.size() != rest.size() || (!inside.empty() && inside.size() != world.size()))
        throw Error("VulkanDeformer::map_world_to_rest: " + std::to_string(world.size()) +
                    " world points but room for " + std::to_string(rest.size()) +
                    " rest points and " + std::to_string(inside.size()) + " inside flags");
    if (world.empty()) return;
    Impl& m = *impl_;
    m.ensure_inverse_tables();
    m.ensure_map_capacity(world.size());
    std::memcpy(m.map_points.mapped(), world.data(), world.size_bytes());
    const std::vector<Chunk> chunks = split(world.size(), m.map_chunk_points());
    const std::vector<VkDescriptorSet> sets = m.allocate_map_sets(*m.inverse_kernel, chunks.size());
    for (std::size_t c = 0; c < chunks.size(); ++c) {
        const VkDeviceSize first = chunks[c].first, count = chunks[c].count;
        const BufferRange bindings[] = {
            m.inverse_ranges[0], m.inverse_ranges[1], m.inverse_ranges[2], m.inverse_ranges[3],
            m.inverse_ranges[4], whole(m.rest_lattice),
            {m.map_points.handle(), first * kMapPointBytes, count * kMapPointBytes},
            {m.map_results.handle(), first * kMapResultBytes, count * kMapResultBytes}};
        detail::write_set(m.device, sets[c], whole(m.params), bindings);
    }
    m.ctx->submit_and_wait([&](VkCommandBuffer cmd) {
        detail::barrier_after_everything(cmd);
        for (std::size_t c = 0; c < chunks.size(); ++c) {
            const gpu::MapPush push{chunks[c].count};
            m.inverse_kernel->dispatch(cmd, sets[c], &push, push.point_count);
        }
        detail::barrier_compute_to_transfer_and_host(cmd);
    });
    const auto* results = static_cast<const glm::vec4*>(m.map_results.mapped());
    for (std::size_t i = 0; i < world.size(); ++i) {
        rest[i] = glm::vec3(results[i]);
        if (!inside.empty()) inside[i] = results[i].w != 0.0f ? 1 : 0;
    }
}

}  // namespace simffd::vk
