// VulkanDeformer::Impl, shared by the files that implement the Vulkan deformer by job:
//   deformer.cpp    construction (buffers, kernels, uploads), step, reset
//   gpu_tables.cpp  the host tables built from the Binding (no device needed)
//   stages.cpp      descriptor sets, recording the stages, dispatch shapes
//   io.cpp          fields in, the output target, read_stages, stats, timings
//   maps.cpp        the batch point maps (docs/design.md §8)
// Internal to simffd::vulkan.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include <simffd/vulkan.hpp>

#include "gpu_models.hpp"
#include "layout.hpp"
#include "resources.hpp"

namespace simffd::vk {

using detail::Buffer;
using detail::BufferRange;
using detail::DescriptorPool;
using detail::Kernel;
using detail::MemoryUse;

inline constexpr VkDeviceSize kChunkGranule = 256;
inline constexpr VkDeviceSize kRestVertexBytes = 6 * sizeof(float);  // position, normal
inline constexpr VkDeviceSize kBinEntryBytes = sizeof(glm::uvec4);   // triangle, v0, v1, v2
inline constexpr VkDeviceSize kMapPointBytes = 3 * sizeof(float);     // a query point in
inline constexpr VkDeviceSize kMapResultBytes = sizeof(glm::vec4);    // its result out (at most)
inline constexpr VkDeviceSize kTableAlignment = 256;  // >= any minStorageBufferOffsetAlignment
static_assert(sizeof(glm::vec3) == kMapPointBytes, "query points are tightly packed vec3s");
// Timestamps: before averaging, after averaging, after drive+lattice, after relax+stats,
// after apply.
inline constexpr std::uint32_t kTimestampCount = 5;
inline constexpr VkDeviceSize kStatsSlotBytes = 256;  // one stats() slot of stats_readback
// Where in a slot the GPU writes the number of the record() that filled it (a uint64).
inline constexpr VkDeviceSize kStatsRecordOffset = 128;

inline constexpr VkBufferUsageFlags kStorage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT |
                                        VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                                        VK_BUFFER_USAGE_TRANSFER_DST_BIT;

// A run of elements [first, first + count) handled by one dispatch.
struct Chunk {
    std::uint32_t first = 0;
    std::uint32_t count = 0;
};

// Splits `total` elements into chunks of at most `per_chunk` (at least one chunk).
inline std::vector<Chunk> split(std::size_t total, std::size_t per_chunk) {
    std::vector<Chunk> chunks;
    for (std::size_t first = 0; first < total || chunks.empty(); first += per_chunk)
        chunks.push_back({std::uint32_t(first), std::uint32_t(std::min(per_chunk, total - first))});
    return chunks;
}

inline VkDeviceSize align_down(VkDeviceSize value, VkDeviceSize alignment) {
    return value - value % alignment;
}

inline VkDeviceSize align_up(VkDeviceSize value, VkDeviceSize alignment) {
    return (value + alignment - 1) / alignment * alignment;
}

inline BufferRange whole(const Buffer& b) {
    return {b.handle(), 0, VK_WHOLE_SIZE};
}

inline glm::vec4 v4(glm::vec3 v) {
    return glm::vec4(v, 0.0f);
}

// A descriptor pool sized for `sets` sets of kernels with up to `storage_per_set` storage
// buffers each (and one uniform buffer); a set of `kernel`'s layout from it (stages.cpp).
DescriptorPool create_pool(VkDevice device, std::uint32_t sets, std::uint32_t storage_per_set);
VkDescriptorSet allocate_set(VkDevice device, const DescriptorPool& pool, const Kernel& kernel);

// Host data bound for upload into a device buffer.
struct Upload {
    Buffer* target;
    const void* data;
    VkDeviceSize bytes;
};

struct VulkanDeformer::Impl {
    std::shared_ptr<Context> ctx;
    VkDevice device = VK_NULL_HANDLE;
    DeformerSettings settings;
    Binding binding;
    bool simulated = true;  // false: the caller's lattice (Model::lattice, set_lattice)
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
        block_vertex_weights, block_areas, block_faces, face_refs, bin_entries, bin_areas, rest_lattice, pivots, cell_data, spring_offsets,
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
    // stats() reads only completed steps: each record() copies `stats` and its own record
    // number into the next of two host-visible slots and then sets that slot's event;
    // stats() takes the newest slot whose event is set (and still set after the read) and
    // whose GPU-written number is newer than the last it returned, else those last values.
    // The number comes from the GPU, so a slot filled by an older record() that was still in
    // flight when a later one reused the slot is read as that older step, never as the later.
    Buffer stats_readback;
    std::array<detail::Event, 2> stats_events;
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
    // The simulated models' stages: average, drive, lattice, relax (stages.cpp).
    void record_simulation(VkCommandBuffer cmd, float dt,
                           const std::function<void(std::uint32_t)>& timestamp) const;
    void record_apply(VkCommandBuffer cmd) const;
    // Reads the timestamps of the latest recorded step, if it has completed (or waits).
    void read_timings(bool wait);
    bool timings_pending = false;  // record() wrote timestamps not read yet
};

}  // namespace simffd::vk
