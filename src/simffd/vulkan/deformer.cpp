// VulkanDeformer: the stages of DESIGN §7 as compute dispatches on one queue. The binding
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
// Batch maps (DESIGN §8): map_forward / map_inverse, one invocation per query point, the
// points chunked the same way. The inverse uses simffd::InverseMap's tables, built on the
// CPU from the read-back relaxed lattice once per step and uploaded unchanged.
#include <simffd/vulkan.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <string>

#include <simffd/inverse.hpp>
#include <simffd/models.hpp>
#include <simffd/tets.hpp>

#include "check.hpp"
#include "gpu_models.hpp"
#include "layout.hpp"
#include "resources.hpp"

#include "apply_spv.h"
#include "average_faces_spv.h"
#include "average_spv.h"
#include "drive_spv.h"
#include "map_forward_spv.h"
#include "map_inverse_spv.h"
#include "normals_spv.h"
#include "relax_spv.h"
#include "spring_model_spv.h"
#include "stats_spv.h"

namespace simffd::vk {

using detail::Buffer;
using detail::BufferRange;
using detail::DescriptorPool;
using detail::Kernel;
using detail::MemoryUse;

namespace {

constexpr VkDeviceSize kChunkGranule = 256;
constexpr VkDeviceSize kRestVertexBytes = 6 * sizeof(float);  // position, normal
constexpr VkDeviceSize kBinEntryBytes = sizeof(glm::uvec4);   // triangle, v0, v1, v2
constexpr VkDeviceSize kMapPointBytes = 3 * sizeof(float);     // a query point in
constexpr VkDeviceSize kMapResultBytes = sizeof(glm::vec4);    // its result out (at most)
constexpr VkDeviceSize kTableAlignment = 256;  // >= any minStorageBufferOffsetAlignment
static_assert(sizeof(glm::vec3) == kMapPointBytes, "query points are tightly packed vec3s");
// Timestamps: before averaging, after averaging, after drive+lattice, after relax+stats,
// after apply.
constexpr std::uint32_t kTimestampCount = 5;
constexpr VkDeviceSize kStatsSlotBytes = 256;  // one stats() slot of stats_readback

constexpr VkBufferUsageFlags kStorage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT |
                                        VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                                        VK_BUFFER_USAGE_TRANSFER_DST_BIT;

// A run of elements [first, first + count) handled by one dispatch.
struct Chunk {
    std::uint32_t first = 0;
    std::uint32_t count = 0;
};

// Splits `total` elements into chunks of at most `per_chunk` (at least one chunk).
std::vector<Chunk> split(std::size_t total, std::size_t per_chunk) {
    std::vector<Chunk> chunks;
    for (std::size_t first = 0; first < total || chunks.empty(); first += per_chunk)
        chunks.push_back({std::uint32_t(first), std::uint32_t(std::min(per_chunk, total - first))});
    return chunks;
}

VkDeviceSize align_down(VkDeviceSize value, VkDeviceSize alignment) {
    return value - value % alignment;
}

VkDeviceSize align_up(VkDeviceSize value, VkDeviceSize alignment) {
    return (value + alignment - 1) / alignment * alignment;
}

BufferRange whole(const Buffer& b) {
    return {b.handle(), 0, VK_WHOLE_SIZE};
}

glm::vec4 v4(glm::vec3 v) {
    return glm::vec4(v, 0.0f);
}

// A descriptor pool sized for `sets` sets of kernels with up to `storage_per_set` storage
// buffers each (and one uniform buffer).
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

// The rest mesh as the CPU reference keeps it (CpuDeformer copies the view and computes
// area-weighted normals when it has none), so both backends bind the same data.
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
    detail::gpu_model(b.model).pack(b, s, p);  // drive, accumulate, model_layout
    return p;
}

// Host data bound for upload into a device buffer.
struct Upload {
    Buffer* target;
    const void* data;
    VkDeviceSize bytes;
};

}  // namespace

struct VulkanDeformer::Impl {
    std::shared_ptr<Context> ctx;
    VkDevice device = VK_NULL_HANDLE;
    DeformerSettings settings;
    Binding binding;
    std::size_t vertex_count = 0;
    std::size_t triangle_count = 0;
    VkDeviceSize max_binding = 0;       // bytes of the largest binding simffd makes
    VkDeviceSize offset_alignment = 0;  // minStorageBufferOffsetAlignment

    // The memory of every buffer below that lives as long as the deformer (declared first:
    // destroyed after them).
    detail::MemoryArena arena;

    // Kernels, created once.
    std::unique_ptr<Kernel> average_kernel, average_faces_kernel, drive_kernel, lattice_kernel,
        relax_kernel, relax_all_kernel, stats_kernel, apply_kernel, normals_kernel, forward_kernel,
        inverse_kernel;
    std::unique_ptr<Kernel> spring_kernel;  // sheet method springs only
    std::array<VkDescriptorSet, 2> spring_sets{};  // deformed→r0, r0→deformed
    bool springs() const { return detail::gpu_model(binding.model).uses_spring_kernel(settings); }

    // Built once: parameters, mesh and binding tables.
    Buffer params, block_starts, block_offsets, block_vertex_offsets, block_vertices,
        block_vertex_weights, block_areas, block_faces, face_refs, bin_entries, bin_areas, rest_lattice, pivots, spring_offsets,
        spring_neighbours, spring_rest_lengths, pinned, edges, edge_rest_lengths, rest_vertices;
    // Smooth normals (NormalMode::smooth): the vertex → corner table, and the world positions
    // apply.comp writes for normals.comp to gather (16-byte placeholders in tet mode).
    bool smooth_normals = false;
    Buffer corner_offsets, corners, world_positions;
    // Per-step stage outputs; relaxed[(K−1)%2] holds the relaxed lattice.
    Buffer block_sums, face_values, drive, state, lattice_deformed, relaxed[2];
    Buffer field_staging, fields;  // host fields: staging → device, both arrays in one buffer
    VkDeviceSize pyrolysis_offset = 0;  // of the pyrolysis array within field_staging/fields
    Buffer stats;                       // written by stats.comp
    // stats() reads only completed steps: each record() copies `stats` into the next of two
    // host-visible slots and then sets that slot's event; stats() takes the newest slot
    // whose event is set (and still set after the read), else the last values it returned.
    Buffer stats_readback;
    std::array<detail::Event, 2> stats_events;
    std::array<std::uint64_t, 2> stats_slot_record{};  // which record() filled each slot
    std::uint64_t records = 0;                          // record() calls so far
    mutable StepStats last_stats;
    mutable std::uint64_t last_stats_record = 0;
    Buffer internal_output;
    detail::QueryPool timestamps;

    std::vector<Chunk> bin_chunks, vertex_chunks;

    // What the per-chunk sets bind, and where the fields come from.
    VertexBufferTarget target;
    bool fields_on_host = true;                    // false after set_device_fields()
    bool fields_ready = false;                     // some fields were given
    FieldDomain domain = FieldDomain::per_vertex;  // of the fields in use
    DeviceFields device_fields;

    DescriptorPool static_pool;   // drive, lattice, relax, stats
    DescriptorPool average_pool;  // rebuilt with the field source
    DescriptorPool apply_pool;    // rebuilt with the output target
    VkDescriptorSet drive_set = VK_NULL_HANDLE, lattice_set = VK_NULL_HANDLE,
                    stats_set = VK_NULL_HANDLE;
    std::array<VkDescriptorSet, 3> relax_sets{};  // deformed→r0, r0→r1, r1→r0 (spare: r1)
    std::uint32_t relax_all_size = 0;             // workgroup size of relax_all_kernel
    std::vector<VkDescriptorSet> average_sets;  // one per bin chunk, then the faces' set
    std::vector<gpu::AveragePush> average_pushes;
    gpu::AverageFacesPush average_faces_push{};
    std::vector<VkDescriptorSet> apply_sets;
    std::vector<gpu::ApplyPush> apply_pushes;
    std::vector<VkDescriptorSet> normals_sets;  // empty unless smooth normals are written
    std::vector<gpu::NormalsPush> normals_pushes;

    StageTimings last_timings;

    // Batch maps. Host-visible point buffers (in: vec3s, out: vec3s or vec4s), grown to the
    // largest call and reused; their descriptor sets are allocated per call from map_pool.
    Buffer map_points, map_results;
    std::size_t map_capacity = 0;  // points
    DescriptorPool map_pool;
    std::uint32_t map_pool_sets = 0;
    // The inverse map's tables for the lattice of step `inverse_epoch`: built on the CPU
    // from the read-back relaxed lattice, uploaded into one device buffer (sections bound
    // separately). lattice_epoch counts the lattice's changes (record(), reset()).
    std::uint64_t lattice_epoch = 0, inverse_epoch = ~std::uint64_t(0);
    Buffer lattice_readback, inverse_tables, inverse_staging;
    std::array<BufferRange, 5> inverse_ranges{};  // grid, geometry, vertices, offsets, tets

    std::size_t map_chunk_points() const {  // points per chunk: every binding fits
        return std::size_t(align_down(max_binding / kMapResultBytes, kChunkGranule));
    }
    void ensure_map_capacity(std::size_t points);
    std::vector<VkDescriptorSet> allocate_map_sets(const Kernel& kernel, std::size_t chunks);
    void ensure_inverse_tables();

    Impl(std::shared_ptr<Context> context, const MeshView& mesh, const DeformerSettings& s,
         const VulkanDeformerOptions& options);
    ~Impl();

    const Buffer& relaxed_result() const { return relaxed[(settings.relax.iterations - 1) % 2]; }
    MeshView counts_view() const;      // a view with only the counts, for validate_fields
    std::size_t field_count() const {  // values per field array in the current domain
        return domain == FieldDomain::per_triangle ? triangle_count : vertex_count;
    }
    void check_binding_size(VkDeviceSize bytes, const char* what) const;

    void create_kernels(std::uint32_t workgroup_size, VkPipelineCache pipeline_cache);
    void upload_all(std::span<const Upload> uploads);
    void build_static_sets();
    void build_average_sets();
    void build_apply_sets(const VertexBufferTarget& t);
    // Splits vertex chunks further so that each one's corners fit a binding.
    std::vector<Chunk> split_by_corners(const std::vector<Chunk>& chunks) const;
    // The caller's target, or the internal buffer's layout: tightly packed position, normal.
    VertexBufferTarget effective_target(const VertexBufferTarget& t) const {
        if (t.buffer) return t;
        VertexBufferTarget internal;
        internal.buffer = internal_output.handle();
        internal.size = internal_output.size();
        return internal;
    }

    void record_average(VkCommandBuffer cmd) const;
    void record_apply(VkCommandBuffer cmd) const;
    // Reads the timestamps of the latest recorded step, if it has completed (or waits).
    void read_timings(bool wait);
    bool timings_pending = false;  // record() wrote timestamps not read yet
};

MeshView VulkanDeformer::Impl::counts_view() const {
    MeshView m;
    m.vertex_count = vertex_count;
    m.index_count = 3 * triangle_count;
    return m;
}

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

    const Mesh rest = copy_rest_mesh(view);
    binding = make_binding(rest.view(), settings);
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
    const gpu::GpuParams host_params = make_params(binding, settings);
    std::vector<glm::uvec4> host_entries(entries);
    for (std::size_t e = 0; e < entries; ++e)
        host_entries[e] = glm::uvec4(binding.faces.triangles[e], binding.faces.corners[e]);
    std::vector<glm::vec4> host_rest_lattice(lattice_vertices);
    for (std::size_t v = 0; v < lattice_vertices; ++v)
        host_rest_lattice[v] = v4(binding.rest_lattice[v]);
    std::vector<glm::vec4> host_pivots;
    for (glm::vec3 c : model_definition(binding.model).pivots(l)) host_pivots.push_back(v4(c));
    std::vector<std::uint32_t> host_pinned(lattice_vertices, 0);
    for (std::size_t v = 0; v < binding.pinned.size(); ++v) host_pinned[v] = binding.pinned[v];
    std::vector<float> host_rest_vertices(6 * vertex_count);
    for (std::size_t v = 0; v < vertex_count; ++v) {
        std::memcpy(&host_rest_vertices[6 * v], &rest.positions[v], 3 * sizeof(float));
        std::memcpy(&host_rest_vertices[6 * v + 3], &rest.normals[v], 3 * sizeof(float));
    }
    const Springs& sp = binding.springs;
    auto bytes = [](const auto& vec) { return VkDeviceSize(vec.size() * sizeof(vec[0])); };

    // Every buffer that lives as long as the deformer, in one allocation per memory type.
    arena = detail::MemoryArena(*ctx);
    arena.create(params, sizeof host_params,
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
    arena.create(bin_entries, bytes(host_entries), kStorage, MemoryUse::device);
    arena.create(bin_areas, bytes(binding.faces.areas), kStorage, MemoryUse::device);
    arena.create(rest_lattice, bytes(host_rest_lattice), kStorage, MemoryUse::device);
    arena.create(pivots, bytes(host_pivots), kStorage, MemoryUse::device);
    arena.create(spring_offsets, bytes(sp.offsets), kStorage, MemoryUse::device);
    arena.create(spring_neighbours, bytes(sp.neighbours), kStorage, MemoryUse::device);
    arena.create(spring_rest_lengths, bytes(sp.rest_lengths), kStorage, MemoryUse::device);
    arena.create(pinned, bytes(host_pinned), kStorage, MemoryUse::device);
    arena.create(edges, bytes(sp.edges), kStorage, MemoryUse::device);
    arena.create(edge_rest_lengths, bytes(sp.edge_rest_lengths), kStorage, MemoryUse::device);
    arena.create(rest_vertices, bytes(host_rest_vertices), kStorage, MemoryUse::device);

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
        {&params, &host_params, sizeof host_params},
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
        {&bin_entries, host_entries.data(), bytes(host_entries)},
        {&bin_areas, binding.faces.areas.data(), bytes(binding.faces.areas)},
        {&rest_lattice, host_rest_lattice.data(), bytes(host_rest_lattice)},
        {&pivots, host_pivots.data(), bytes(host_pivots)},
        {&spring_offsets, sp.offsets.data(), bytes(sp.offsets)},
        {&spring_neighbours, sp.neighbours.data(), bytes(sp.neighbours)},
        {&spring_rest_lengths, sp.rest_lengths.data(), bytes(sp.rest_lengths)},
        {&pinned, host_pinned.data(), bytes(host_pinned)},
        {&edges, sp.edges.data(), bytes(sp.edges)},
        {&edge_rest_lengths, sp.edge_rest_lengths.data(), bytes(sp.edge_rest_lengths)},
        {&rest_vertices, host_rest_vertices.data(), bytes(host_rest_vertices)},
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
    drive_kernel = make(simffd_spv_drive, SIMFFD_DRIVE_STATE, sizeof(DrivePush), "drive");
    const detail::GpuModel& model = detail::gpu_model(binding.model);
    lattice_kernel = make(model.lattice_spirv, SIMFFD_LATTICE_DEFORMED, sizeof(LatticePush),
                          model.lattice_kernel_name);
    relax_kernel = make(simffd_spv_relax, SIMFFD_RELAX_SPARE, sizeof(RelaxPush), "relax");
    // A lattice with at most one vertex per invocation of the largest workgroup relaxes all
    // K iterations in one dispatch of one workgroup (DESIGN §6).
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

void VulkanDeformer::Impl::build_static_sets() {
    using namespace gpu;
    static_pool = create_pool(device, 8, 7);
    const BufferRange p = whole(params);

    drive_set = allocate_set(device, static_pool, *drive_kernel);
    const BufferRange drive_bindings[] = {whole(face_values), whole(drive), whole(state)};
    detail::write_set(device, drive_set, p, drive_bindings);

    lattice_set = allocate_set(device, static_pool, *lattice_kernel);
    const BufferRange lattice_bindings[] = {whole(state), whole(rest_lattice), whole(pivots),
                                            whole(lattice_deformed)};
    detail::write_set(device, lattice_set, p, lattice_bindings);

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

void VulkanDeformer::Impl::read_timings(bool wait) {
    if (!timestamps.get() || !timings_pending) return;
    std::array<std::uint64_t, kTimestampCount> ticks{};
    // Without waiting, a step still in flight answers VK_NOT_READY: keep the last timings.
    const VkResult result = vkGetQueryPoolResults(
        device, timestamps.get(), 0, kTimestampCount, sizeof ticks, ticks.data(),
        sizeof(std::uint64_t), VK_QUERY_RESULT_64_BIT | (wait ? VK_QUERY_RESULT_WAIT_BIT : 0));
    if (result == VK_NOT_READY) return;
    detail::check(result, "vkGetQueryPoolResults");
    timings_pending = false;
    const std::uint32_t bits = ctx->timestamp_valid_bits();
    const std::uint64_t mask = bits >= 64 ? ~std::uint64_t(0) : (std::uint64_t(1) << bits) - 1;
    const double ms_per_tick = double(ctx->properties().limits.timestampPeriod) * 1e-6;
    auto ms = [&](int a, int b) { return double((ticks[b] - ticks[a]) & mask) * ms_per_tick; };
    last_timings = {ms(0, 1), ms(1, 2), ms(2, 3), ms(3, 4), ms(0, 4)};
}

VulkanDeformer::VulkanDeformer(std::shared_ptr<Context> context, const MeshView& mesh,
                               const DeformerSettings& settings,
                               const VulkanDeformerOptions& options)
    : impl_(std::make_unique<Impl>(std::move(context), mesh, settings, options)) {
    reset();
}

VulkanDeformer::~VulkanDeformer() = default;

void VulkanDeformer::set_output(const VertexBufferTarget& t) {
    const std::string where = "VulkanDeformer::set_output: ";
    if (!t.buffer) throw Error(where + "buffer is VK_NULL_HANDLE");
    if (t.stride < 12 || t.stride % 4)
        throw Error(where + "stride " + std::to_string(t.stride) +
                    " must be >= 12 and a multiple of 4");
    if (t.offset % 4 || t.position_offset % 4 || t.normal_offset % 4)
        throw Error(where + "offset, position_offset and normal_offset must be multiples of 4");
    if (t.position_offset + 12 > t.stride)
        throw Error(where + "position_offset " + std::to_string(t.position_offset) +
                    " + 12 bytes exceeds the stride " + std::to_string(t.stride));
    if (t.write_normals) {
        if (t.normal_offset + 12 > t.stride)
            throw Error(where + "normal_offset " + std::to_string(t.normal_offset) +
                        " + 12 bytes exceeds the stride " + std::to_string(t.stride));
        if (t.normal_offset < t.position_offset + 12 && t.position_offset < t.normal_offset + 12)
            throw Error(where + "position (at " + std::to_string(t.position_offset) +
                        ") and normal (at " + std::to_string(t.normal_offset) + ") overlap");
    }
    const VkDeviceSize extent =
        std::max<VkDeviceSize>(t.position_offset + 12, t.write_normals ? t.normal_offset + 12 : 0);
    const VkDeviceSize needed = VkDeviceSize(impl_->vertex_count - 1) * t.stride + extent;
    if (t.size < needed)
        throw Error(where + "the buffer is too small: " + std::to_string(impl_->vertex_count) +
                    " vertices at stride " + std::to_string(t.stride) + " need " +
                    std::to_string(needed) + " bytes from the offset, size is " +
                    std::to_string(t.size));
    impl_->build_apply_sets(t);
}

void VulkanDeformer::set_device_fields(const DeviceFields& f) {
    const std::string where = "VulkanDeformer::set_device_fields: ";
    if (!f.temperature || !f.pyrolysis_rate)
        throw Error(where + "temperature and pyrolysis_rate buffers must both be given");
    if (f.temperature_offset % 4 || f.pyrolysis_rate_offset % 4)
        throw Error(where + "offsets must be multiples of 4");
    const bool per_vertex = f.domain == FieldDomain::per_vertex;
    const VkDeviceSize needed =
        (per_vertex ? impl_->vertex_count : impl_->triangle_count) * sizeof(float);
    auto check_size = [&](VkDeviceSize size, const char* name) {
        if (size != VK_WHOLE_SIZE && size < needed)
            throw Error(where + name + " holds " + std::to_string(size) + " bytes; " +
                        std::to_string(needed) + " are needed (one float per " +
                        (per_vertex ? "vertex)" : "triangle)"));
    };
    check_size(f.temperature_size, "temperature");
    check_size(f.pyrolysis_rate_size, "pyrolysis_rate");
    Impl& m = *impl_;
    const DeviceFields previous = m.device_fields;
    const bool previous_on_host = m.fields_on_host;
    const FieldDomain previous_domain = m.domain;
    m.device_fields = f;
    m.fields_on_host = false;
    m.domain = f.domain;
    try {
        m.build_average_sets();
    } catch (...) {  // keep the previous, working source
        m.device_fields = previous;
        m.fields_on_host = previous_on_host;
        m.domain = previous_domain;
        throw;
    }
    impl_->fields_ready = true;
}

void VulkanDeformer::upload_fields(const FieldsView& f) {
    validate_fields(f, impl_->counts_view());
    if (f.domain != FieldDomain::per_vertex && f.domain != FieldDomain::per_triangle)
        throw Error("VulkanDeformer::upload_fields: unknown field domain");
    char* staging = static_cast<char*>(impl_->field_staging.mapped());
    std::memcpy(staging, f.temperature, f.count * sizeof(float));
    std::memcpy(staging + impl_->pyrolysis_offset, f.pyrolysis_rate, f.count * sizeof(float));
    if (!impl_->fields_on_host || impl_->domain != f.domain) {
        impl_->fields_on_host = true;
        impl_->domain = f.domain;
        impl_->build_average_sets();
    }
    impl_->fields_ready = true;
}

void VulkanDeformer::record(VkCommandBuffer cmd, float dt) {
    if (!(std::isfinite(dt) && dt > 0.0f))
        throw Error("VulkanDeformer::record: dt must be > 0 and finite, got " + std::to_string(dt));
    if (!impl_->fields_ready)
        throw Error(
            "VulkanDeformer::record: no fields yet (call upload_fields or set_device_fields)");
    Impl& m = *impl_;
    ++m.lattice_epoch;  // the inverse map's tables are stale from here on
    // This record's stats slot holds nothing until its command buffer has run (and its own
    // reset, copy and set below have executed).
    detail::check(vkResetEvent(m.device, m.stats_events[m.records % 2].get()), "vkResetEvent");
    const Lattice& l = m.binding.lattice;
    const std::uint32_t lattice_vertices = std::uint32_t(l.vertex_count());
    const std::uint32_t cells = std::uint32_t(l.cell_count());
    auto timestamp = [&](std::uint32_t query) {
        if (m.timestamps.get())
            vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, m.timestamps.get(),
                                query);
    };

    detail::barrier_after_everything(cmd);
    if (m.timestamps.get()) vkCmdResetQueryPool(cmd, m.timestamps.get(), 0, kTimestampCount);
    if (m.fields_on_host) {
        const VkDeviceSize bytes = m.field_count() * sizeof(float);
        const VkBufferCopy regions[2] = {{0, 0, bytes},
                                         {m.pyrolysis_offset, m.pyrolysis_offset, bytes}};
        vkCmdCopyBuffer(cmd, m.field_staging.handle(), m.fields.handle(), 2, regions);
    }
    vkCmdFillBuffer(cmd, m.stats.handle(), 0, VK_WHOLE_SIZE, 0);  // max stretch 0, no inverted tets
    detail::barrier_transfer_to_compute(cmd);
    timestamp(0);

    m.record_average(cmd);
    detail::barrier_compute_to_compute(cmd);
    timestamp(1);

    const gpu::DrivePush drive_push{dt, cells};
    m.drive_kernel->dispatch(cmd, m.drive_set, &drive_push, cells);
    detail::barrier_compute_to_compute(cmd);
    if (m.spring_kernel) {  // spring model: even sweep count, ends in lattice_deformed
        const gpu::RelaxPush spring_push{lattice_vertices};
        for (int it = 0; it < m.settings.sheet.spring_iterations; ++it) {
            if (it > 0) detail::barrier_compute_to_compute(cmd);
            m.spring_kernel->dispatch(cmd, m.spring_sets[it % 2], &spring_push, lattice_vertices);
        }
    } else {
        const gpu::LatticePush lattice_push{lattice_vertices, cells};
        m.lattice_kernel->dispatch(cmd, m.lattice_set, &lattice_push, lattice_vertices);
    }
    detail::barrier_compute_to_compute(cmd);
    timestamp(2);

    const gpu::RelaxPush relax_push{lattice_vertices, 0};
    if (m.relax_all_kernel) {
        const gpu::RelaxPush all{lattice_vertices, std::uint32_t(m.settings.relax.iterations)};
        m.relax_all_kernel->dispatch(cmd, m.relax_sets[0], &all, m.relax_all_size);
    }
    for (int it = 0; !m.relax_all_kernel && it < m.settings.relax.iterations; ++it) {
        if (it > 0) detail::barrier_compute_to_compute(cmd);
        const VkDescriptorSet set = m.relax_sets[it == 0 ? 0 : (it % 2 == 1 ? 1 : 2)];
        m.relax_kernel->dispatch(cmd, set, &relax_push, lattice_vertices);
    }
    detail::barrier_compute_to_compute(cmd);
    const gpu::StatsPush stats_push{std::uint32_t(m.binding.springs.edges.size()), cells};
    m.stats_kernel->dispatch(cmd, m.stats_set, &stats_push,
                             std::max(stats_push.edge_count, cells * std::uint32_t(kTetsPerCell)));
    timestamp(3);

    m.record_apply(cmd);
    timestamp(4);
    detail::barrier_compute_to_transfer_and_host(cmd);
    // The stats into this record's slot, then its event: stats() reads only a set slot (a
    // read that overlaps the reset below sees it on its second look and is dropped).
    const std::size_t slot = m.records % 2;
    vkCmdResetEvent(cmd, m.stats_events[slot].get(), VK_PIPELINE_STAGE_TRANSFER_BIT);
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT,
                         0, 0, nullptr, 0, nullptr, 0, nullptr);
    const VkBufferCopy stats_region{0, slot * kStatsSlotBytes,
                                    gpu::SIMFFD_STAT_COUNT * sizeof(std::uint32_t)};
    vkCmdCopyBuffer(cmd, m.stats.handle(), m.stats_readback.handle(), 1, &stats_region);
    VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_PIPELINE_STAGE_HOST_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1,
                         &to_host, 0, nullptr, 0, nullptr);
    vkCmdSetEvent(cmd, m.stats_events[slot].get(), VK_PIPELINE_STAGE_TRANSFER_BIT);
    m.stats_slot_record[slot] = ++m.records;
    m.timings_pending = m.timestamps.get() != VK_NULL_HANDLE;
}

void VulkanDeformer::step(const FieldsView& fields, float dt) {
    if (!(std::isfinite(dt) && dt > 0.0f))
        throw Error("step: dt must be > 0 and finite, got " + std::to_string(dt));
    upload_fields(fields);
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

void VulkanDeformer::read_stages(StageData& out) {
    Impl& m = *impl_;
    const std::size_t faces = m.binding.faces.face_count();
    const std::size_t cells = m.binding.lattice.cell_count();
    const std::size_t lattice_vertices = m.binding.lattice.vertex_count();
    const VertexBufferTarget t = m.effective_target(m.target);
    const VkDeviceSize output_bytes =
        VkDeviceSize(m.vertex_count - 1) * t.stride +
        std::max<VkDeviceSize>(t.position_offset + 12, t.write_normals ? t.normal_offset + 12 : 0);
    struct Read {
        VkBuffer buffer;
        VkDeviceSize offset, bytes, at;
    };
    std::vector<Read> reads = {
        {m.face_values.handle(), 0, faces * sizeof(glm::vec4), 0},
        {m.drive.handle(), 0, cells * sizeof(glm::vec2), 0},
        {m.state.handle(), 0, cells * sizeof(glm::vec2), 0},
        {m.lattice_deformed.handle(), 0, lattice_vertices * sizeof(glm::vec4), 0},
        {m.relaxed_result().handle(), 0, lattice_vertices * sizeof(glm::vec4), 0},
        {t.buffer, t.offset, output_bytes, 0},
    };
    VkDeviceSize total = 0;
    for (Read& r : reads) {
        r.at = total;
        total += align_up(r.bytes, 16);
    }
    Buffer staging(*m.ctx, total, VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryUse::readback);
    m.ctx->submit_and_wait([&](VkCommandBuffer cmd) {
        detail::barrier_after_everything(cmd);
        for (const Read& r : reads) {
            const VkBufferCopy region{r.offset, r.at, r.bytes};
            vkCmdCopyBuffer(cmd, r.buffer, staging.handle(), 1, &region);
        }
        VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1,
                             &to_host, 0, nullptr, 0, nullptr);
    });
    const char* base = static_cast<const char*>(staging.mapped());
    auto vec4s_to_vec3s = [&](const Read& r, std::vector<glm::vec3>& dst) {
        dst.resize(r.bytes / sizeof(glm::vec4));
        for (std::size_t i = 0; i < dst.size(); ++i)
            std::memcpy(&dst[i], base + r.at + i * sizeof(glm::vec4), 12);
    };
    out.face_values.resize(faces);
    std::memcpy(out.face_values.data(), base + reads[0].at, reads[0].bytes);
    out.drive.resize(cells);
    std::memcpy(out.drive.data(), base + reads[1].at, reads[1].bytes);
    out.state.resize(cells);
    std::memcpy(out.state.data(), base + reads[2].at, reads[2].bytes);
    vec4s_to_vec3s(reads[3], out.lattice_deformed);
    vec4s_to_vec3s(reads[4], out.lattice_relaxed);
    out.positions.resize(m.vertex_count);
    out.normals.resize(t.write_normals ? m.vertex_count : 0);
    const char* vertices = base + reads[5].at;
    for (std::size_t v = 0; v < m.vertex_count; ++v) {
        std::memcpy(&out.positions[v], vertices + v * t.stride + t.position_offset, 12);
        if (t.write_normals)
            std::memcpy(&out.normals[v], vertices + v * t.stride + t.normal_offset, 12);
    }
}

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

StepStats VulkanDeformer::stats() const {
    const Impl& m = *impl_;
    // The newest slot first; a slot counts once its event is set, and its values only if
    // the event is still set after they were copied (a later record() did not reuse it).
    const std::size_t newest = (m.records + 1) % 2;
    for (std::size_t slot : {newest, 1 - newest}) {
        const std::uint64_t record = m.stats_slot_record[slot];
        if (record <= m.last_stats_record) continue;
        if (vkGetEventStatus(m.device, m.stats_events[slot].get()) != VK_EVENT_SET) continue;
        std::uint32_t words[gpu::SIMFFD_STAT_COUNT];
        std::memcpy(words, static_cast<const char*>(m.stats_readback.mapped()) + slot * kStatsSlotBytes,
                    sizeof words);
        if (vkGetEventStatus(m.device, m.stats_events[slot].get()) != VK_EVENT_SET) continue;
        StepStats s;
        std::memcpy(&s.max_stretch_before, &words[gpu::SIMFFD_STAT_MAX_STRETCH_BEFORE], sizeof(float));
        std::memcpy(&s.max_stretch_after, &words[gpu::SIMFFD_STAT_MAX_STRETCH_AFTER], sizeof(float));
        s.inverted_tets = words[gpu::SIMFFD_STAT_INVERTED_TETS];
        m.last_stats = s;
        m.last_stats_record = record;
        break;
    }
    return m.last_stats;
}

const Binding& VulkanDeformer::binding() const {
    return impl_->binding;
}
StageTimings VulkanDeformer::timings() const {
    impl_->read_timings(false);
    return impl_->last_timings;
}
std::size_t VulkanDeformer::vertex_chunk_count() const {
    return impl_->vertex_chunks.size();
}
std::size_t VulkanDeformer::bin_chunk_count() const {
    return impl_->bin_chunks.size();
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
        d.average.invocations += m.average_kernel->dispatched_invocations(p.block_count * lanes);
        d.average.dispatches += p.block_count > 0;
    }
    const std::uint32_t faces = std::uint32_t(bins.face_count());
    d.average.invocations += m.average_faces_kernel->dispatched_invocations(faces * lanes);
    d.average.dispatches += faces > 0;
    // A block with no-data values runs both its passes: vertices, then triangles.
    d.average.serial_max = std::max((bins.max_block_vertices() + lanes - 1) / lanes +
                                        (longest_block + lanes - 1) / lanes,
                                    (bins.max_face_blocks() + lanes - 1) / lanes);
    // Drive (per cell) and lattice (per lattice vertex): no mesh data.
    const std::uint32_t cells = std::uint32_t(m.binding.lattice.cell_count());
    const std::uint32_t lattice_vertices = std::uint32_t(m.binding.lattice.vertex_count());
    d.deform.invocations = m.drive_kernel->dispatched_invocations(cells) +
                           m.lattice_kernel->dispatched_invocations(lattice_vertices);
    d.deform.dispatches = 2;
    // Relaxation (per lattice vertex, K iterations), then the stats: no mesh data.
    const std::uint32_t edges = std::uint32_t(m.binding.springs.edges.size());
    const std::uint32_t K = std::uint32_t(m.settings.relax.iterations);
    d.relax.invocations =
        (m.relax_all_kernel ? m.relax_all_kernel->dispatched_invocations(m.relax_all_size)
                            : K * m.relax_kernel->dispatched_invocations(lattice_vertices)) +
        m.stats_kernel->dispatched_invocations(std::max(edges, cells * std::uint32_t(kTetsPerCell)));
    d.relax.dispatches = (m.relax_all_kernel ? 1 : K) + 1;
    // Apply: one invocation per vertex.
    for (const gpu::ApplyPush& p : m.apply_pushes) {
        d.apply.invocations += m.apply_kernel->dispatched_invocations(p.vertex_count);
        d.apply.dispatches += p.vertex_count > 0;
    }
    d.apply.serial_max = m.vertex_count > 0 ? 1 : 0;
    return d;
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
