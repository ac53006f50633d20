// VulkanDeformer: the stages of docs/design.md §7 as compute dispatches on one queue. The binding
// (simffd::make_binding, the same tables the CPU reference gathers over) is uploaded once;
// each step is average → drive → lattice → relax (K dispatches) → stats → apply.
//
// Large meshes: a storage-buffer binding may not exceed maxStorageBufferRange, so the
// per-vertex buffers (rest vertices, output) and the bin tables are split into chunks, one
// descriptor set and dispatch each. Chunk starts are multiples of kChunkGranule elements,
// which keeps every binding offset of simffd's own buffers a multiple of 256 bytes (the
// largest minStorageBufferOffsetAlignment allowed); offsets into the caller's buffers are
// aligned down and the remainder passed to the kernel as a word offset.
//
// The files by job are listed in deformer_impl.hpp; this one builds the deformer.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include <simffd/models.hpp>
#include <simffd/tets.hpp>

#include "check.hpp"
#include "deformer_impl.hpp"
#include "gpu_models.hpp"
#include "gpu_tables.hpp"

#include "apply_spv.h"
#include "average_faces_spv.h"
#include "average_spv.h"
#include "map_forward_spv.h"
#include "map_inverse_spv.h"
#include "normals_spv.h"
#include "relax_spv.h"
#include "spring_model_spv.h"
#include "stats_spv.h"

namespace simffd::vk {

void VulkanDeformer::Impl::check_binding_size(VkDeviceSize bytes, const char* what) const {
    if (bytes > max_binding)
        throw Error(std::string("VulkanDeformer: ") + what + " needs a " + std::to_string(bytes) +
                    "-byte storage-buffer binding; the limit is " + std::to_string(max_binding) +
                    " bytes (maxStorageBufferRange or VulkanDeformerOptions::max_binding_bytes)");
}

VulkanDeformer::Impl::Impl(std::shared_ptr<Context> context, const MeshView& view,
                           const DeformerSettings& s, const VulkanDeformerOptions& options)
    : ctx(std::move(context)), settings(s) {
    if (!ctx) throw Error("VulkanDeformer: the context is null");
    device = ctx->device();
    const VkPhysicalDeviceLimits& limits = ctx->properties().limits;
    max_binding = limits.maxStorageBufferRange;
    if (options.max_binding_bytes > 0)
        max_binding = std::min(max_binding, options.max_binding_bytes);
    offset_alignment = std::max<VkDeviceSize>(limits.minStorageBufferOffsetAlignment, 4);
    if (options.workgroup_size < 1 || options.workgroup_size > limits.maxComputeWorkGroupSize[0] ||
        options.workgroup_size > limits.maxComputeWorkGroupInvocations)
        throw Error("VulkanDeformer: workgroup_size " + std::to_string(options.workgroup_size) +
                    " is outside 1.." + std::to_string(limits.maxComputeWorkGroupSize[0]));

    const Mesh rest = detail::copy_rest_mesh(view);
    binding = make_binding(rest.view(), settings);
    simulated = model_definition(binding.model).simulated;
    vertex_count = rest.positions.size();
    triangle_count = rest.indices.size() / 3;
    const Lattice& l = binding.lattice;
    const std::size_t lattice_vertices = l.vertex_count();
    const std::size_t cells = l.cell_count();
    const std::size_t faces = binding.faces.face_count();
    const std::size_t entries = binding.faces.triangles.size();
    if (vertex_count > UINT32_MAX / 8 || entries > UINT32_MAX / 8)
        throw Error("VulkanDeformer: meshes above 2^29 vertices or triangles are not supported");

    // Whole-bound buffers must each fit one binding (the field arrays are checked when
    // bound, for their domain); the chunked ones are split below.
    const std::size_t largest_field = std::max(vertex_count, triangle_count);
    check_binding_size(binding.springs.neighbours.size() * sizeof(std::uint32_t),
                       "the spring adjacency");
    check_binding_size(binding.springs.edges.size() * sizeof(glm::uvec2), "the spring list");
    check_binding_size(std::max(lattice_vertices * sizeof(glm::vec4), faces * sizeof(glm::vec4)),
                       "the lattice");
    smooth_normals = settings.normals == NormalMode::smooth;
    if (smooth_normals) {
        // Neighbours' positions are read at random: that array is bound whole (the corner
        // table is bound per chunk of vertices).
        check_binding_size(vertex_count * 3 * sizeof(float),
                           "the smooth normals' world positions (NormalMode::tet needs none)");
        check_binding_size((vertex_count + 1) * sizeof(std::uint32_t),
                           "the smooth normals' corner offsets (NormalMode::tet needs none)");
    }
    const VkDeviceSize granule_bytes = kChunkGranule * std::max(kRestVertexBytes, kBinEntryBytes);
    if (max_binding < granule_bytes)
        throw Error("VulkanDeformer: max_binding_bytes " + std::to_string(max_binding) +
                    " is below the smallest chunk (" + std::to_string(granule_bytes) + " bytes)");
    bin_chunks = split(entries, align_down(max_binding / kBinEntryBytes, kChunkGranule));
    static_assert(gpu::SIMFFD_AVERAGE_LANES == kAverageLanes &&
                  gpu::SIMFFD_AVERAGE_BLOCK == kAverageBlock, "one reduction order for both");
    static_assert(kChunkGranule % gpu::SIMFFD_AVERAGE_BLOCK == 0,
                  "bin chunks hold whole averaging blocks");
    check_binding_size(binding.faces.block_count() * sizeof(glm::vec4), "the averaging block sums");

    create_kernels(options.workgroup_size, options.pipeline_cache);

    // The tables, in the layouts the kernels read (vec4 for vec3: std430 pads vec3 to 16).
    const detail::GpuTables host = detail::build_gpu_tables(binding, rest, settings);
    const Springs& sp = binding.springs;
    auto bytes = [](const auto& vec) { return VkDeviceSize(vec.size() * sizeof(vec[0])); };

    // Every buffer that lives as long as the deformer, in one allocation per memory type.
    arena = detail::MemoryArena(*ctx);
    arena.create(params, sizeof host.params,
                 VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                 MemoryUse::device);
    arena.create(block_starts, bytes(binding.faces.block_starts), kStorage, MemoryUse::device);
    arena.create(block_offsets, bytes(binding.faces.block_offsets), kStorage, MemoryUse::device);
    arena.create(block_vertex_offsets, bytes(binding.faces.block_vertex_offsets), kStorage,
                 MemoryUse::device);
    arena.create(block_vertices, bytes(binding.faces.block_vertices), kStorage, MemoryUse::device);
    arena.create(block_vertex_weights, bytes(binding.faces.block_vertex_weights), kStorage,
                 MemoryUse::device);
    arena.create(block_areas, bytes(binding.faces.block_areas), kStorage, MemoryUse::device);
    arena.create(block_faces, bytes(binding.faces.block_faces), kStorage, MemoryUse::device);
    arena.create(face_refs, bytes(binding.faces.face_refs), kStorage, MemoryUse::device);
    arena.create(bin_entries, bytes(host.bin_entries), kStorage, MemoryUse::device);
    arena.create(bin_areas, bytes(binding.faces.areas), kStorage, MemoryUse::device);
    arena.create(rest_lattice, bytes(host.rest_lattice), kStorage, MemoryUse::device);
    arena.create(pivots, bytes(host.pivots), kStorage, MemoryUse::device);
    arena.create(cell_data, bytes(host.cell_data), kStorage, MemoryUse::device);
    arena.create(spring_offsets, bytes(sp.offsets), kStorage, MemoryUse::device);
    arena.create(spring_neighbours, bytes(sp.neighbours), kStorage, MemoryUse::device);
    arena.create(spring_rest_lengths, bytes(sp.rest_lengths), kStorage, MemoryUse::device);
    arena.create(pinned, bytes(host.pinned), kStorage, MemoryUse::device);
    arena.create(edges, bytes(sp.edges), kStorage, MemoryUse::device);
    arena.create(edge_rest_lengths, bytes(sp.edge_rest_lengths), kStorage, MemoryUse::device);
    arena.create(rest_vertices, bytes(host.rest_vertices), kStorage, MemoryUse::device);

    arena.create(block_sums, binding.faces.block_count() * sizeof(glm::vec4), kStorage,
                 MemoryUse::device);
    arena.create(face_values, faces * sizeof(glm::vec4), kStorage, MemoryUse::device);
    arena.create(drive, cells * sizeof(glm::vec2), kStorage, MemoryUse::device);
    arena.create(state, cells * sizeof(glm::vec2), kStorage, MemoryUse::device);
    arena.create(lattice_deformed, lattice_vertices * sizeof(glm::vec4), kStorage, MemoryUse::device);
    arena.create(relaxed[0], lattice_vertices * sizeof(glm::vec4), kStorage, MemoryUse::device);
    arena.create(relaxed[1], lattice_vertices * sizeof(glm::vec4), kStorage, MemoryUse::device);
    pyrolysis_offset = align_up(largest_field * sizeof(float), kChunkGranule);
    arena.create(field_staging, 2 * pyrolysis_offset, VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                 MemoryUse::upload);
    arena.create(fields, 2 * pyrolysis_offset, kStorage, MemoryUse::device);
    arena.create(stats, gpu::SIMFFD_STAT_COUNT * sizeof(std::uint32_t), kStorage, MemoryUse::device);
    arena.create(stats_readback, 2 * kStatsSlotBytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                 MemoryUse::readback);
    arena.create(internal_output, vertex_count * 24, kStorage, MemoryUse::device);
    const VertexCorners& vc = binding.corners;
    arena.create(corner_offsets, smooth_normals ? bytes(vc.offsets) : 16, kStorage, MemoryUse::device);
    arena.create(corners, smooth_normals ? std::max<VkDeviceSize>(bytes(vc.corners), 16) : 16, kStorage,
                 MemoryUse::device);
    arena.create(world_positions, smooth_normals ? vertex_count * 3 * sizeof(float) : 16, kStorage,
                 MemoryUse::device);

    arena.commit();

    const Upload uploads[] = {
        {&params, &host.params, sizeof host.params},
        {&block_starts, binding.faces.block_starts.data(), bytes(binding.faces.block_starts)},
        {&block_offsets, binding.faces.block_offsets.data(), bytes(binding.faces.block_offsets)},
        {&block_vertex_offsets, binding.faces.block_vertex_offsets.data(),
         bytes(binding.faces.block_vertex_offsets)},
        {&block_vertices, binding.faces.block_vertices.data(), bytes(binding.faces.block_vertices)},
        {&block_vertex_weights, binding.faces.block_vertex_weights.data(),
         bytes(binding.faces.block_vertex_weights)},
        {&block_areas, binding.faces.block_areas.data(), bytes(binding.faces.block_areas)},
        {&block_faces, binding.faces.block_faces.data(), bytes(binding.faces.block_faces)},
        {&face_refs, binding.faces.face_refs.data(), bytes(binding.faces.face_refs)},
        {&bin_entries, host.bin_entries.data(), bytes(host.bin_entries)},
        {&bin_areas, binding.faces.areas.data(), bytes(binding.faces.areas)},
        {&rest_lattice, host.rest_lattice.data(), bytes(host.rest_lattice)},
        {&pivots, host.pivots.data(), bytes(host.pivots)},
        {&cell_data, host.cell_data.data(), bytes(host.cell_data)},
        {&spring_offsets, sp.offsets.data(), bytes(sp.offsets)},
        {&spring_neighbours, sp.neighbours.data(), bytes(sp.neighbours)},
        {&spring_rest_lengths, sp.rest_lengths.data(), bytes(sp.rest_lengths)},
        {&pinned, host.pinned.data(), bytes(host.pinned)},
        {&edges, sp.edges.data(), bytes(sp.edges)},
        {&edge_rest_lengths, sp.edge_rest_lengths.data(), bytes(sp.edge_rest_lengths)},
        {&rest_vertices, host.rest_vertices.data(), bytes(host.rest_vertices)},
        {&corner_offsets, vc.offsets.data(), smooth_normals ? bytes(vc.offsets) : 0},
        {&corners, vc.corners.data(), smooth_normals ? bytes(vc.corners) : 0},
    };
    upload_all(uploads);

    if (ctx->timestamp_valid_bits() > 0) {
        VkQueryPoolCreateInfo info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
        info.queryType = VK_QUERY_TYPE_TIMESTAMP;
        info.queryCount = kTimestampCount;
        VkQueryPool pool = VK_NULL_HANDLE;
        detail::check(vkCreateQueryPool(device, &info, nullptr, &pool), "vkCreateQueryPool");
        timestamps = detail::QueryPool(device, pool);
    }
    for (detail::Event& e : stats_events) {
        VkEventCreateInfo info{VK_STRUCTURE_TYPE_EVENT_CREATE_INFO};
        VkEvent event = VK_NULL_HANDLE;
        detail::check(vkCreateEvent(device, &info, nullptr, &event), "vkCreateEvent");
        e = detail::Event(device, event);
    }
    build_static_sets();
    build_average_sets();
    build_apply_sets(VertexBufferTarget{});
}

VulkanDeformer::Impl::~Impl() {
    // No vkDeviceWaitIdle: the device may be the caller's, busy with its own work. simffd's
    // own submissions have all completed (Context::submit_and_wait waits on simffd's fence
    // before it returns); command buffers the caller recorded with record() must have
    // completed before the deformer is destroyed, as for any Vulkan object they use.
}

void VulkanDeformer::Impl::create_kernels(std::uint32_t wg, VkPipelineCache pipeline_cache) {
    using namespace gpu;
    auto make = [&](std::span<const std::uint32_t> spirv, std::uint32_t storage, std::uint32_t push,
                    const char* name, std::uint32_t size = 0) {
        return std::make_unique<Kernel>(*ctx, spirv, storage, push, size ? size : wg, name,
                                        pipeline_cache);
    };
    // The averaging kernels' workgroup is the reduction's lane count, whatever `wg`.
    average_kernel = make(simffd_spv_average, SIMFFD_AVERAGE_BLOCK_FACES, sizeof(AveragePush),
                          "average", SIMFFD_AVERAGE_LANES);
    average_faces_kernel =
        make(simffd_spv_average_faces, SIMFFD_AVERAGE_FACES_FACE_REFS,
             sizeof(AverageFacesPush), "average_faces", SIMFFD_AVERAGE_LANES);
    const detail::GpuModel& model = detail::gpu_model(binding.model);
    if (!model.drive_spirv.empty())
        drive_kernel = make(model.drive_spirv, SIMFFD_DRIVE_CELL_DATA, sizeof(DrivePush),
                            model.drive_kernel_name);
    if (!model.lattice_spirv.empty() && !springs())
        lattice_kernel = make(model.lattice_spirv, SIMFFD_LATTICE_DEFORMED, sizeof(LatticePush),
                              model.lattice_kernel_name);
    relax_kernel = make(simffd_spv_relax, SIMFFD_RELAX_SPARE, sizeof(RelaxPush), "relax");
    // A lattice with at most one vertex per invocation of the largest workgroup relaxes all
    // K iterations in one dispatch of one workgroup (docs/design.md §6).
    const VkPhysicalDeviceLimits& limits = ctx->properties().limits;
    relax_all_size = std::min({limits.maxComputeWorkGroupInvocations,
                               limits.maxComputeWorkGroupSize[0], 1024u});
    if (binding.lattice.vertex_count() <= relax_all_size)
        relax_all_kernel = make(simffd_spv_relax, SIMFFD_RELAX_SPARE, sizeof(RelaxPush),
                                "relax (all iterations)", relax_all_size);
    if (springs())
        spring_kernel =
            make(simffd_spv_spring_model, SIMFFD_SPRING_OUT, sizeof(RelaxPush), "spring_model");
    stats_kernel = make(simffd_spv_stats, SIMFFD_STATS_RESULT, sizeof(StatsPush), "stats");
    apply_kernel = make(simffd_spv_apply, SIMFFD_APPLY_WORLD_POSITIONS, sizeof(ApplyPush), "apply");
    normals_kernel = make(simffd_spv_normals, SIMFFD_NORMALS_OUTPUT, sizeof(NormalsPush), "normals");
    forward_kernel =
        make(simffd_spv_map_forward, SIMFFD_FORWARD_OUTPUT, sizeof(MapPush), "map_forward");
    inverse_kernel =
        make(simffd_spv_map_inverse, SIMFFD_INVERSE_OUTPUT, sizeof(MapPush), "map_inverse");
}

void VulkanDeformer::Impl::upload_all(std::span<const Upload> uploads) {
    VkDeviceSize total = 0;
    for (const Upload& u : uploads) total += align_up(u.bytes, 16);
    Buffer staging(*ctx, total, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryUse::upload);
    VkDeviceSize at = 0;
    std::vector<VkDeviceSize> offsets;
    for (const Upload& u : uploads) {
        if (u.bytes) std::memcpy(static_cast<char*>(staging.mapped()) + at, u.data, u.bytes);
        offsets.push_back(at);
        at += align_up(u.bytes, 16);
    }
    ctx->submit_and_wait([&](VkCommandBuffer cmd) {
        detail::barrier_after_everything(cmd);
        for (std::size_t i = 0; i < uploads.size(); ++i) {
            if (!uploads[i].bytes) continue;
            VkBufferCopy region{offsets[i], 0, uploads[i].bytes};
            vkCmdCopyBuffer(cmd, staging.handle(), uploads[i].target->handle(), 1, &region);
        }
    });
}

VulkanDeformer::VulkanDeformer(std::shared_ptr<Context> context, const MeshView& mesh,
                               const DeformerSettings& settings,
                               const VulkanDeformerOptions& options)
    : impl_(std::make_unique<Impl>(std::move(context), mesh, settings, options)) {
    reset();
}

VulkanDeformer::~VulkanDeformer() = default;

void VulkanDeformer::step(const FieldsView& fields, float dt) {
    if (!(std::isfinite(dt) && dt > 0.0f))
        throw Error("step: dt must be > 0 and finite, got " + std::to_string(dt));
    if (impl_->simulated) upload_fields(fields);  // the lattice model needs none
    impl_->ctx->submit_and_wait([&](VkCommandBuffer cmd) { record(cmd, dt); });
    impl_->read_timings(true);
}

void VulkanDeformer::reset() {
    Impl& m = *impl_;
    ++m.lattice_epoch;
    const VkDeviceSize lattice_bytes = m.binding.lattice.vertex_count() * sizeof(glm::vec4);
    m.ctx->submit_and_wait([&](VkCommandBuffer cmd) {
        detail::barrier_after_everything(cmd);
        for (const Buffer* b : {&m.face_values, &m.drive, &m.state})
            vkCmdFillBuffer(cmd, b->handle(), 0, VK_WHOLE_SIZE, 0);
        const VkBufferCopy region{0, 0, lattice_bytes};
        for (const Buffer* b : {&m.lattice_deformed, &m.relaxed[0], &m.relaxed[1]})
            vkCmdCopyBuffer(cmd, m.rest_lattice.handle(), b->handle(), 1, &region);
        detail::barrier_transfer_to_compute(cmd);
        // The output shows the undeformed mesh (in world space) until the next step.
        m.record_apply(cmd);
        detail::barrier_compute_to_transfer_and_host(cmd);
    });
    m.last_stats = StepStats{};  // the rest shape; earlier steps' slots are stale
    m.last_stats_record = m.records;
    m.last_timings = {};
    m.timings_pending = false;
}

std::size_t VulkanDeformer::memory_allocation_count() const {
    const Impl& m = *impl_;
    std::size_t n = m.arena.allocation_count();
    for (const Buffer* b : {&m.map_points, &m.map_results, &m.lattice_readback, &m.inverse_tables,
                            &m.inverse_staging})
        n += b->handle() != VK_NULL_HANDLE;
    return n;
}

}  // namespace simffd::vk
