// The stages as descriptor sets and recorded dispatches: the static sets (drive, lattice,
// relax, stats), the averaging's per-bin-chunk sets (rebuilt with the field source), the
// apply and normals sets per vertex chunk (rebuilt with the output target), record() and
// the dispatch shapes.
#include <algorithm>
#include <functional>
#include <cstring>
#include <string>

#include <simffd/tets.hpp>

#include "check.hpp"
#include "deformer_impl.hpp"

namespace simffd::vk {

DescriptorPool create_pool(VkDevice device, std::uint32_t sets, std::uint32_t storage_per_set) {
    const std::array<VkDescriptorPoolSize, 2> sizes{{
        {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, sets},
        {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, sets * storage_per_set},
    }};
    VkDescriptorPoolCreateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    info.maxSets = sets;
    info.poolSizeCount = std::uint32_t(sizes.size());
    info.pPoolSizes = sizes.data();
    VkDescriptorPool pool = VK_NULL_HANDLE;
    detail::check(vkCreateDescriptorPool(device, &info, nullptr, &pool), "vkCreateDescriptorPool");
    return DescriptorPool(device, pool);
}

VkDescriptorSet allocate_set(VkDevice device, const DescriptorPool& pool, const Kernel& kernel) {
    VkDescriptorSetLayout layout = kernel.set_layout();
    VkDescriptorSetAllocateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    info.descriptorPool = pool.get();
    info.descriptorSetCount = 1;
    info.pSetLayouts = &layout;
    VkDescriptorSet set = VK_NULL_HANDLE;
    detail::check(vkAllocateDescriptorSets(device, &info, &set), "vkAllocateDescriptorSets");
    return set;
}

void VulkanDeformer::Impl::build_static_sets() {
    using namespace gpu;
    static_pool = create_pool(device, 8, 7);
    const BufferRange p = whole(params);

    if (drive_kernel) {  // simulated models (gpu_models.cpp)
        drive_set = allocate_set(device, static_pool, *drive_kernel);
        const BufferRange drive_bindings[] = {whole(face_values), whole(drive), whole(state),
                                              whole(cell_data)};
        detail::write_set(device, drive_set, p, drive_bindings);
    }

    if (lattice_kernel) {  // models with a lattice kernel (gpu_models.cpp)
        lattice_set = allocate_set(device, static_pool, *lattice_kernel);
        const BufferRange lattice_bindings[] = {whole(state), whole(rest_lattice), whole(pivots),
                                                whole(lattice_deformed)};
        detail::write_set(device, lattice_set, p, lattice_bindings);
    }

    const Buffer* ins[3] = {&lattice_deformed, &relaxed[0], &relaxed[1]};
    const Buffer* outs[3] = {&relaxed[0], &relaxed[1], &relaxed[0]};
    for (int s = 0; s < 3; ++s) {
        relax_sets[s] = allocate_set(device, static_pool, *relax_kernel);
        const BufferRange relax_bindings[] = {
            whole(spring_offsets), whole(spring_neighbours), whole(spring_rest_lengths),
            whole(pinned),         whole(*ins[s]),           whole(*outs[s]),
            whole(relaxed[1])};
        detail::write_set(device, relax_sets[s], p, relax_bindings);
    }

    if (spring_kernel)  // sweeps ping-pong through relaxed[0], which relaxation rewrites later
        for (int s = 0; s < 2; ++s) {
            spring_sets[s] = allocate_set(device, static_pool, *spring_kernel);
            const BufferRange spring_bindings[] = {
                whole(spring_offsets), whole(spring_neighbours), whole(rest_lattice), whole(state),
                whole(s == 0 ? lattice_deformed : relaxed[0]),
                whole(s == 0 ? relaxed[0] : lattice_deformed)};
            detail::write_set(device, spring_sets[s], p, spring_bindings);
        }

    stats_set = allocate_set(device, static_pool, *stats_kernel);
    const BufferRange stats_bindings[] = {whole(edges),
                                          whole(edge_rest_lengths),
                                          whole(rest_lattice),
                                          whole(lattice_deformed),
                                          whole(relaxed_result()),
                                          whole(stats)};
    detail::write_set(device, stats_set, p, stats_bindings);
}

void VulkanDeformer::Impl::build_average_sets() {
    const bool per_triangle = domain == FieldDomain::per_triangle;
    const VkDeviceSize field_bytes = field_count() * sizeof(float);

    // Where each field array is bound: simffd's own buffer, or the caller's aligned down.
    struct FieldBinding {
        BufferRange range;
        std::uint32_t base;  // first element within the binding
    };
    auto bind_field = [&](VkBuffer buffer, VkDeviceSize offset) {
        const VkDeviceSize start = align_down(offset, offset_alignment);
        const VkDeviceSize range = offset - start + std::max<VkDeviceSize>(field_bytes, 4);
        check_binding_size(range, per_triangle ? "a field array (one float per triangle)"
                                               : "a field array (one float per vertex)");
        return FieldBinding{{buffer, start, range},
                            std::uint32_t((offset - start) / sizeof(float))};
    };
    const FieldBinding temperature =
        fields_on_host ? bind_field(fields.handle(), 0)
                       : bind_field(device_fields.temperature, device_fields.temperature_offset);
    const FieldBinding pyrolysis = fields_on_host ? bind_field(fields.handle(), pyrolysis_offset)
                                                  : bind_field(device_fields.pyrolysis_rate,
                                                               device_fields.pyrolysis_rate_offset);

    // Bound whole, like the field arrays (a little more than one entry per vertex).
    check_binding_size(binding.faces.block_vertices.size() * sizeof(float),
                       "the averaging's per-vertex table (4 bytes a block vertex)");
    DescriptorPool pool = create_pool(device, std::uint32_t(bin_chunks.size()) + 1, 12);
    std::vector<VkDescriptorSet> sets;
    std::vector<gpu::AveragePush> pushes;
    {
        const std::vector<std::uint32_t>& starts = binding.faces.block_starts;
        const std::size_t blocks = binding.faces.block_count();
        for (std::size_t c = 0; c < bin_chunks.size(); ++c) {
            const Chunk& chunk = bin_chunks[c];
            VkDescriptorSet set = allocate_set(device, pool, *average_kernel);
            const VkDeviceSize n =
                std::max<VkDeviceSize>(chunk.count, 1);  // empty tables bind one element
            const BufferRange bindings[] = {
                whole(block_starts),
                {bin_entries.handle(), chunk.first * kBinEntryBytes, n * kBinEntryBytes},
                {bin_areas.handle(), chunk.first * sizeof(float), n * sizeof(float)},
                temperature.range,
                pyrolysis.range,
                whole(block_sums),
                whole(block_vertex_offsets),
                whole(block_vertices),
                whole(block_vertex_weights),
                whole(block_areas),
                whole(face_refs),
                whole(block_faces)};
            detail::write_set(device, set, whole(params), bindings);
            // The chunk's blocks: those starting within its entries.
            const auto first_block_at = [&](std::uint32_t entry) {
                return std::uint32_t(std::lower_bound(starts.begin(), starts.begin() + blocks, entry) -
                                     starts.begin());
            };
            gpu::AveragePush push{};
            push.block_begin = first_block_at(chunk.first);
            push.block_count = first_block_at(chunk.first + chunk.count) - push.block_begin;
            push.entry_begin = chunk.first;
            push.per_triangle = per_triangle ? 1u : 0u;
            push.temperature_base = temperature.base;
            push.pyrolysis_base = pyrolysis.base;
            sets.push_back(set);
            pushes.push_back(push);
        }
        VkDescriptorSet set = allocate_set(device, pool, *average_faces_kernel);
        const BufferRange bindings[] = {whole(block_offsets), whole(block_sums),
                                        whole(face_values),   temperature.range,
                                        pyrolysis.range,      whole(face_refs)};
        detail::write_set(device, set, whole(params), bindings);
        sets.push_back(set);
        average_faces_push = {std::uint32_t(binding.faces.face_count()), per_triangle ? 1u : 0u,
                              temperature.base, pyrolysis.base};
    }
    average_pool = std::move(pool);
    average_sets = std::move(sets);
    average_pushes = std::move(pushes);
}

std::vector<Chunk> VulkanDeformer::Impl::split_by_corners(const std::vector<Chunk>& chunks) const {
    const std::vector<std::uint32_t>& offsets = binding.corners.offsets;
    // A chunk's corners are bound from an aligned start: up to offset_alignment − 8 bytes more.
    const auto fits = [&](std::size_t first, std::size_t count) {
        return VkDeviceSize(offsets[first + count] - offsets[first]) * sizeof(glm::uvec2) +
                   offset_alignment <= max_binding;
    };
    std::vector<Chunk> out;
    for (const Chunk& c : chunks) {
        std::size_t first = c.first, left = c.count;
        while (left > 0) {
            // Whole granules (the rest-vertex bindings' alignment), as many as fit.
            std::size_t count = left;
            while (count > kChunkGranule && !fits(first, count))
                count = std::max<std::size_t>(kChunkGranule, align_down(count / 2, kChunkGranule));
            if (!fits(first, count))
                throw Error("VulkanDeformer: the corners of vertices " + std::to_string(first) +
                            ".. exceed the " + std::to_string(max_binding) +
                            "-byte binding limit (NormalMode::tet needs no corner table)");
            out.push_back({std::uint32_t(first), std::uint32_t(count)});
            first += count;
            left -= count;
        }
    }
    return out;
}

void VulkanDeformer::Impl::build_apply_sets(const VertexBufferTarget& requested) {
    const VertexBufferTarget t = effective_target(requested);
    const VkDeviceSize extent =
        std::max<VkDeviceSize>(t.position_offset + 12, t.write_normals ? t.normal_offset + 12 : 0);
    // Vertices per chunk: the rest vertices and the chunk's output range each fit a binding
    // (the output range may start up to offset_alignment − 4 bytes early).
    const VkDeviceSize by_rest = max_binding / kRestVertexBytes;
    const VkDeviceSize by_output = max_binding < extent + offset_alignment
                                       ? 0
                                       : (max_binding - extent - offset_alignment) / t.stride + 1;
    const VkDeviceSize per_chunk = align_down(std::min(by_rest, by_output), kChunkGranule);
    if (per_chunk == 0)
        throw Error("VulkanDeformer: set_output: stride " + std::to_string(t.stride) +
                    " is too large for chunks of " + std::to_string(kChunkGranule) +
                    " vertices within the " + std::to_string(max_binding) + "-byte binding limit");
    std::vector<Chunk> chunks = split(vertex_count, per_chunk);
    const bool smooth = smooth_normals && t.write_normals;
    if (smooth) chunks = split_by_corners(chunks);

    DescriptorPool pool = create_pool(device, std::uint32_t(chunks.size() * (smooth ? 2 : 1)), 5);
    std::vector<VkDescriptorSet> sets, smooth_sets;
    std::vector<gpu::ApplyPush> pushes;
    std::vector<gpu::NormalsPush> smooth_pushes;
    {
        for (const Chunk& chunk : chunks) {
            const VkDeviceSize begin = t.offset + VkDeviceSize(chunk.first) * t.stride;
            const VkDeviceSize start = align_down(begin, offset_alignment);
            const VkDeviceSize range =
                begin - start + VkDeviceSize(chunk.count - 1) * t.stride + extent;
            VkDescriptorSet set = allocate_set(device, pool, *apply_kernel);
            const BufferRange bindings[] = {whole(rest_lattice),
                                            whole(relaxed_result()),
                                            {rest_vertices.handle(), chunk.first * kRestVertexBytes,
                                             chunk.count * kRestVertexBytes},
                                            {t.buffer, start, range},
                                            whole(world_positions)};
            detail::write_set(device, set, whole(params), bindings);
            gpu::ApplyPush push{};
            push.vertex_count = chunk.count;
            push.output_base = std::uint32_t((begin - start) / 4);
            push.output_stride = t.stride / 4;
            push.position_offset = t.position_offset / 4;
            push.normal_offset = t.normal_offset / 4;
            push.write_normals = t.write_normals && !smooth ? 1u : 0u;
            push.first_vertex = chunk.first;
            push.write_world = smooth ? 1u : 0u;
            sets.push_back(set);
            pushes.push_back(push);
            if (!smooth) continue;
            VkDescriptorSet normals_set = allocate_set(device, pool, *normals_kernel);
            const VertexCorners& vc = binding.corners;
            const VkDeviceSize corner_begin = vc.offsets[chunk.first] * sizeof(glm::uvec2);
            const VkDeviceSize corner_start = align_down(corner_begin, offset_alignment);
            const VkDeviceSize corner_end = vc.offsets[chunk.first + chunk.count] * sizeof(glm::uvec2);
            const BufferRange normals_bindings[] = {whole(corner_offsets),
                                                    {corners.handle(), corner_start,
                                                     std::max<VkDeviceSize>(corner_end - corner_start, 16)},
                                                    whole(world_positions),
                                                    bindings[2],
                                                    bindings[3]};
            detail::write_set(device, normals_set, whole(params), normals_bindings);
            gpu::NormalsPush normals_push{};
            normals_push.vertex_count = chunk.count;
            normals_push.first_vertex = chunk.first;
            normals_push.output_base = push.output_base;
            normals_push.output_stride = push.output_stride;
            normals_push.normal_offset = push.normal_offset;
            normals_push.orientation = normal_orientation(settings.object_to_world);
            normals_push.corner_base = std::uint32_t(corner_start / sizeof(glm::uvec2));
            smooth_sets.push_back(normals_set);
            smooth_pushes.push_back(normals_push);
        }
    }
    apply_pool = std::move(pool);
    apply_sets = std::move(sets);
    apply_pushes = std::move(pushes);
    normals_sets = std::move(smooth_sets);
    normals_pushes = std::move(smooth_pushes);
    vertex_chunks = chunks;
    target = requested;
}

void VulkanDeformer::Impl::record_average(VkCommandBuffer cmd) const {
    // Level 1: the chunks write disjoint block sums, so they need no barrier between them.
    for (std::size_t c = 0; c < average_pushes.size(); ++c)
        average_kernel->dispatch(cmd, average_sets[c], &average_pushes[c],
                                 average_pushes[c].block_count * gpu::SIMFFD_AVERAGE_LANES);
    detail::barrier_compute_to_compute(cmd);
    average_faces_kernel->dispatch(cmd, average_sets.back(), &average_faces_push,
                                   average_faces_push.face_count * gpu::SIMFFD_AVERAGE_LANES);
}

void VulkanDeformer::Impl::record_apply(VkCommandBuffer cmd) const {
    for (std::size_t c = 0; c < apply_sets.size(); ++c) {
        // Neighbouring chunks' output bindings can overlap by the alignment slack (never in
        // the words written); the barrier keeps that provably hazard-free.
        if (c > 0) detail::barrier_compute_to_compute(cmd);
        apply_kernel->dispatch(cmd, apply_sets[c], &apply_pushes[c], apply_pushes[c].vertex_count);
    }
    if (normals_sets.empty()) return;
    detail::barrier_compute_to_compute(cmd);  // every world position is written
    for (std::size_t c = 0; c < normals_sets.size(); ++c) {
        if (c > 0) detail::barrier_compute_to_compute(cmd);  // chunks' output ranges may overlap
        normals_kernel->dispatch(cmd, normals_sets[c], &normals_pushes[c],
                                 normals_pushes[c].vertex_count);
    }
}

// Average → drive → lattice → relax; timestamps 1 and 2 between them.
void VulkanDeformer::Impl::record_simulation(VkCommandBuffer cmd, float dt,
                                             const std::function<void(std::uint32_t)>& timestamp) const {
    const std::uint32_t lattice_vertices = std::uint32_t(binding.lattice.vertex_count());
    const std::uint32_t cells = std::uint32_t(binding.lattice.cell_count());
    record_average(cmd);
    detail::barrier_compute_to_compute(cmd);
    timestamp(1);

    const gpu::DrivePush drive_push{dt, cells};
    drive_kernel->dispatch(cmd, drive_set, &drive_push, cells);
    detail::barrier_compute_to_compute(cmd);
    if (spring_kernel) {  // spring model: even sweep count, ends in lattice_deformed
        const gpu::RelaxPush spring_push{lattice_vertices};
        for (int it = 0; it < settings.sheet.spring_iterations; ++it) {
            if (it > 0) detail::barrier_compute_to_compute(cmd);
            spring_kernel->dispatch(cmd, spring_sets[it % 2], &spring_push, lattice_vertices);
        }
    } else {
        const gpu::LatticePush lattice_push{lattice_vertices, cells};
        lattice_kernel->dispatch(cmd, lattice_set, &lattice_push, lattice_vertices);
    }
    detail::barrier_compute_to_compute(cmd);
    timestamp(2);

    const gpu::RelaxPush relax_push{lattice_vertices, 0};
    if (relax_all_kernel) {
        const gpu::RelaxPush all{lattice_vertices, std::uint32_t(settings.relax.iterations)};
        relax_all_kernel->dispatch(cmd, relax_sets[0], &all, relax_all_size);
    }
    for (int it = 0; !relax_all_kernel && it < settings.relax.iterations; ++it) {
        if (it > 0) detail::barrier_compute_to_compute(cmd);
        const VkDescriptorSet set = relax_sets[it == 0 ? 0 : (it % 2 == 1 ? 1 : 2)];
        relax_kernel->dispatch(cmd, set, &relax_push, lattice_vertices);
    }
}

void VulkanDeformer::record(VkCommandBuffer cmd, float dt) {
    if (!(std::isfinite(dt) && dt > 0.0f))
        throw Error("VulkanDeformer::record: dt must be > 0 and finite, got " + std::to_string(dt));
    if (impl_->simulated && !impl_->fields_ready)
        throw Error(
            "VulkanDeformer::record: no fields yet (call upload_fields or set_device_fields)");
    Impl& m = *impl_;
    ++m.lattice_epoch;  // the inverse map's tables are stale from here on
    // This record's stats slot holds nothing until its command buffer has run (and its own
    // reset, copy and set below have executed).
    detail::check(vkResetEvent(m.device, m.stats_events[m.records % 2].get()), "vkResetEvent");
    const std::uint32_t cells = std::uint32_t(m.binding.lattice.cell_count());
    auto timestamp = [&](std::uint32_t query) {
        if (m.timestamps.get())
            vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, m.timestamps.get(),
                                query);
    };

    detail::barrier_after_everything(cmd);
    if (m.timestamps.get()) vkCmdResetQueryPool(cmd, m.timestamps.get(), 0, kTimestampCount);
    if (m.simulated && m.fields_on_host) {
        const VkDeviceSize bytes = m.field_count() * sizeof(float);
        const VkBufferCopy regions[2] = {{0, 0, bytes},
                                         {m.pyrolysis_offset, m.pyrolysis_offset, bytes}};
        vkCmdCopyBuffer(cmd, m.field_staging.handle(), m.fields.handle(), 2, regions);
    }
    vkCmdFillBuffer(cmd, m.stats.handle(), 0, VK_WHOLE_SIZE, 0);  // max stretch 0, no inverted tets
    detail::barrier_transfer_to_compute(cmd);
    timestamp(0);

    if (m.simulated) m.record_simulation(cmd, dt, timestamp);
    else {  // the caller's lattice (set_lattice) is in lattice_deformed and relaxed[]
        timestamp(1);
        timestamp(2);
    }
    detail::barrier_compute_to_compute(cmd);
    const gpu::StatsPush stats_push{std::uint32_t(m.binding.springs.edges.size()), cells};
    m.stats_kernel->dispatch(cmd, m.stats_set, &stats_push,
                             std::max(stats_push.edge_count, cells * std::uint32_t(kTetsPerCell)));
    timestamp(3);

    m.record_apply(cmd);
    timestamp(4);
    detail::barrier_compute_to_transfer_and_host(cmd);
    // The stats and this record's number into its slot, then its event: stats() reads only a
    // set slot (a read that overlaps the reset below sees it on its second look and is dropped).
    const std::size_t slot = m.records % 2;
    vkCmdResetEvent(cmd, m.stats_events[slot].get(), VK_PIPELINE_STAGE_TRANSFER_BIT);
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT,
                         0, 0, nullptr, 0, nullptr, 0, nullptr);
    const VkBufferCopy stats_region{0, slot * kStatsSlotBytes,
                                    gpu::SIMFFD_STAT_COUNT * sizeof(std::uint32_t)};
    vkCmdCopyBuffer(cmd, m.stats.handle(), m.stats_readback.handle(), 1, &stats_region);
    const std::uint64_t record = ++m.records;
    vkCmdUpdateBuffer(cmd, m.stats_readback.handle(), slot * kStatsSlotBytes + kStatsRecordOffset,
                      sizeof record, &record);
    VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_PIPELINE_STAGE_HOST_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1,
                         &to_host, 0, nullptr, 0, nullptr);
    vkCmdSetEvent(cmd, m.stats_events[slot].get(), VK_PIPELINE_STAGE_TRANSFER_BIT);
    m.timings_pending = m.timestamps.get() != VK_NULL_HANDLE;
}

VulkanDeformer::DispatchShapes VulkanDeformer::dispatch_shapes() const {
    const Impl& m = *impl_;
    const FaceBins& bins = m.binding.faces;
    const std::uint32_t lanes = gpu::SIMFFD_AVERAGE_LANES;
    DispatchShapes d;
    // Averaging: a workgroup per block (a lane loops over <= BLOCK / LANES entries), then a
    // workgroup per face (a lane loops over ceil(blocks of the face / LANES) block sums).
    std::uint32_t longest_block = 0;
    for (std::size_t b = 0; b < bins.block_count(); ++b)
        longest_block = std::max(longest_block, bins.block_starts[b + 1] - bins.block_starts[b]);
    for (const gpu::AveragePush& p : m.average_pushes) {
        if (!m.simulated) break;  // the lattice model averages nothing
        d.average.invocations += m.average_kernel->dispatched_invocations(p.block_count * lanes);
        d.average.dispatches += p.block_count > 0;
    }
    const std::uint32_t faces = std::uint32_t(bins.face_count());
    if (m.simulated) {
        d.average.invocations += m.average_faces_kernel->dispatched_invocations(faces * lanes);
        d.average.dispatches += faces > 0;
    }
    // A block with no-data values runs both its passes: vertices, then triangles.
    d.average.serial_max = std::max((bins.max_block_vertices() + lanes - 1) / lanes +
                                        (longest_block + lanes - 1) / lanes,
                                    (bins.max_face_blocks() + lanes - 1) / lanes);
    // Drive (per cell) and lattice (per lattice vertex): no mesh data.
    const std::uint32_t cells = std::uint32_t(m.binding.lattice.cell_count());
    const std::uint32_t lattice_vertices = std::uint32_t(m.binding.lattice.vertex_count());
    if (m.simulated) {
        d.deform.invocations = m.drive_kernel->dispatched_invocations(cells);
        d.deform.dispatches = 1;
        if (m.spring_kernel) {  // the sheet's spring sweeps replace the lattice kernel
            const auto sweeps = std::uint32_t(m.settings.sheet.spring_iterations);
            d.deform.invocations += sweeps * m.spring_kernel->dispatched_invocations(lattice_vertices);
            d.deform.dispatches += sweeps;
        } else if (m.lattice_kernel) {
            d.deform.invocations += m.lattice_kernel->dispatched_invocations(lattice_vertices);
            d.deform.dispatches += 1;
        }
    }
    // Relaxation (per lattice vertex, K iterations), then the stats: no mesh data.
    const std::uint32_t edges = std::uint32_t(m.binding.springs.edges.size());
    const std::uint32_t K = std::uint32_t(m.settings.relax.iterations);
    d.relax.invocations =
        m.stats_kernel->dispatched_invocations(std::max(edges, cells * std::uint32_t(kTetsPerCell)));
    d.relax.dispatches = 1;
    if (m.simulated) {
        d.relax.invocations +=
            m.relax_all_kernel ? m.relax_all_kernel->dispatched_invocations(m.relax_all_size)
                               : K * m.relax_kernel->dispatched_invocations(lattice_vertices);
        d.relax.dispatches += m.relax_all_kernel ? 1 : K;
    }
    // Apply: one invocation per vertex.
    for (const gpu::ApplyPush& p : m.apply_pushes) {
        d.apply.invocations += m.apply_kernel->dispatched_invocations(p.vertex_count);
        d.apply.dispatches += p.vertex_count > 0;
    }
    d.apply.serial_max = m.vertex_count > 0 ? 1 : 0;
    return d;
}

}  // namespace simffd::vk
