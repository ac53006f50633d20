// simffd::vulkan — the Vulkan compute backend (docs/design.md §7). "Bring your own Vulkan": the
// library can create a headless context or wrap the caller's instance/device/queue, and can
// write deformed positions/normals straight into the caller's vertex buffer.
// Public API uses plain C handles from <vulkan/vulkan.h>. Needs Vulkan 1.1.
//
// Threading: a Context and the deformers on it are used from one thread at a time (see
// Context); different Contexts are independent.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include <glm/glm.hpp>

#include <simffd/deformer.hpp>
#include <simffd/error.hpp>
#include <simffd/vulkan_export.hpp>

namespace simffd::vk {

// A failed Vulkan call: the message says what was being done and names the VkResult.
//
// Thread safety: as std::runtime_error (immutable once thrown).
class SIMFFD_VULKAN_API VulkanError : public simffd::Error {
public:
    VulkanError(const std::string& what_was_done, VkResult result);
    VkResult result() const { return result_; }

private:
    VkResult result_;
};

// No usable Vulkan device (no driver, none with Vulkan 1.1 and a compute queue, or none
// matching the requested filter). Tests skip on it locally and fail on it in CI.
//
// Thread safety: as std::runtime_error (immutable once thrown).
class SIMFFD_VULKAN_API NoDeviceError : public simffd::Error {
public:
    using simffd::Error::Error;
};

// The name of a VkResult ("VK_ERROR_DEVICE_LOST"), for messages.
SIMFFD_VULKAN_API const char* result_name(VkResult result);

// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
// on_validation_message may be called on any thread that uses the Context.
struct ContextOptions {
    bool validation = false;                  // VK_LAYER_KHRONOS_validation + debug messenger
    bool synchronization_validation = false;  // implies validation (VK_EXT_validation_features)
    // Device choice: discrete > integrated > virtual > CPU. A filter is a substring of the
    // device name or a decimal index into vkEnumeratePhysicalDevices' list; the environment
    // variable SIMFFD_DEVICE, when set, overrides this field.
    std::string device_filter;
    // For a renderer sharing the headless device: device extensions to enable (creation
    // fails with an Error naming a missing one) and a feature chain (e.g. a
    // VkPhysicalDeviceFeatures2 with Vulkan 1.2/1.3 feature structs) passed to vkCreateDevice
    // as its pNext; it must outlive create_headless. The instance asks for the highest API
    // version the loader offers, up to 1.3.
    std::vector<std::string> device_extensions;
    const void* device_features_chain = nullptr;
    // Called for every validation warning/error (loader info chatter is filtered out), on
    // the thread that made the offending call. Also called for messages reported while the
    // Context is destroyed (leaked objects), so a test can count them after teardown.
    std::function<void(const std::string&)> on_validation_message;
};

// The caller's objects, for Context::wrap. The queue must support compute; simffd records
// nothing on it but its own submissions (step(), uploads, read-backs) or into the caller's
// command buffers.
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
// The caller must not use the queue while a simffd call that submits to it is running
// (Vulkan requires external synchronization of a VkQueue).
struct ExternalDevice {
    VkInstance instance = VK_NULL_HANDLE;
    VkPhysicalDevice physical_device = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;
    std::uint32_t queue_family_index = 0;
};

// Thread safety: not thread-safe. A Context and every deformer created on it are used from
// one thread at a time (all of them share its queue, command pool and fence): calls on
// them must not overlap. Different Contexts are independent. The const accessors of a
// Context may run concurrently with each other.
class SIMFFD_VULKAN_API Context {
public:
    // Creates instance, device and one queue of a family with graphics and compute (so a
    // renderer can share it), else compute only. Throws NoDeviceError when there is no
    // usable device, VulkanError when a Vulkan call fails, Error when validation was asked
    // for and the layer is missing.
    static std::shared_ptr<Context> create_headless(const ContextOptions& options = {});
    // Wraps the caller's objects (they must outlive the Context); the Context creates only a
    // command pool and a fence of its own and destroys nothing else.
    static std::shared_ptr<Context> wrap(const ExternalDevice& external);
    ~Context();
    Context(const Context&) = delete;
    Context& operator=(const Context&) = delete;

    VkInstance instance() const;
    VkPhysicalDevice physical_device() const;
    VkDevice device() const;
    VkQueue queue() const;
    std::uint32_t queue_family_index() const;
    const VkPhysicalDeviceProperties& properties() const;
    std::string device_name() const;
    // Valid bits of timestamps on the queue's family (0: no timestamps).
    std::uint32_t timestamp_valid_bits() const;
    // Number of validation messages seen so far (headless contexts with validation only).
    std::size_t validation_message_count() const;

    // A memory type index with these properties among `type_bits`; throws if none.
    std::uint32_t find_memory_type(std::uint32_t type_bits, VkMemoryPropertyFlags flags) const;
    // Records with `record` into a one-time command buffer, submits and waits.
    void submit_and_wait(const std::function<void(VkCommandBuffer)>& record);

    struct SIMFFD_VULKAN_NO_EXPORT Impl;  // not exported, though nested in an exported class

private:
    explicit Context(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

// Where the apply stage writes in the caller's buffer (needs VK_BUFFER_USAGE_STORAGE_BUFFER
// _BIT; read_stages() also needs VK_BUFFER_USAGE_TRANSFER_SRC_BIT): vertex v's position
// goes to offset + v·stride + position_offset (3 floats), its normal to offset + v·stride +
// normal_offset. All multiples of 4 bytes; position and normal must not overlap, each must
// fit within the stride. `size` must cover (vertex_count−1)·stride + the end of the last
// vertex's written floats. Other bytes are left untouched.
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct VertexBufferTarget {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceSize offset = 0;
    VkDeviceSize size = 0;  // bytes usable from `offset`
    std::uint32_t stride = 24;
    std::uint32_t position_offset = 0;
    std::uint32_t normal_offset = 12;
    bool write_normals = true;
};

// Fields that a GPU simulation wrote: float arrays (one per vertex or per triangle) starting
// at the given byte offsets (multiples of 4), each holding the mesh's vertex (or triangle)
// count of values. Sizes, when given, are checked; VK_WHOLE_SIZE means "trust the caller".
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct DeviceFields {
    VkBuffer temperature = VK_NULL_HANDLE;
    VkDeviceSize temperature_offset = 0;
    VkDeviceSize temperature_size = VK_WHOLE_SIZE;  // bytes usable from the offset
    VkBuffer pyrolysis_rate = VK_NULL_HANDLE;
    VkDeviceSize pyrolysis_rate_offset = 0;
    VkDeviceSize pyrolysis_rate_size = VK_WHOLE_SIZE;
    FieldDomain domain = FieldDomain::per_vertex;
};

// GPU time per stage of the latest step(), from timestamp queries (0 where unsupported).
// On lavapipe these are CPU-driver times, not GPU speed.
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct StageTimings {
    double average_ms = 0, deform_ms = 0, relax_ms = 0, apply_ms = 0, total_ms = 0;
};

// Tuning and test knobs of the Vulkan deformer; the defaults suit every device.
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct VulkanDeformerOptions {
    // Largest storage-buffer binding simffd uses, in bytes: 0 means the device's
    // maxStorageBufferRange (128 MiB on lavapipe, 4 GiB on most desktop GPUs); a smaller
    // value caps it, so tests exercise the chunked path on small meshes.
    VkDeviceSize max_binding_bytes = 0;
    std::uint32_t workgroup_size = 64;  // local_size_x of every kernel (but the averaging's)
    // The renderer's pipeline cache, used when simffd creates its compute pipelines (once,
    // in the constructor), so they load from and add to it; VK_NULL_HANDLE: none. simffd
    // does not keep it: it may be destroyed once the constructor has returned. The caller
    // synchronizes access to it (Vulkan's rule for pipeline caches).
    VkPipelineCache pipeline_cache = VK_NULL_HANDLE;
};

// The Vulkan backend: the same stages, inputs and per-stage outputs as simffd::CpuDeformer.
//
// Size limits: per-vertex data (rest positions/normals, 24 bytes a vertex; the output at its
// stride) and the triangle bin tables (20 bytes a binned triangle) are split into chunks
// that each fit one storage-buffer binding, so mesh size is bounded by device memory and
// maxBufferSize only. The field arrays are bound whole: count·4 bytes must fit one binding
// (32M vertices or triangles at 128 MiB), as must the lattice tables (always small) and the
// averaging's per-vertex table (4 bytes per block vertex, about 1.2 per mesh vertex).
//
// Averaging (docs/design.md §3): a two-level fixed-order reduction over blocks of at most 256 bin
// entries (simffd::FaceBins), 64 invocations per block and per face, the same additions
// as simffd::average_faces: bit-identical reruns, and the CPU's bits where the driver
// rounds division correctly and contracts nothing marked `precise` (lavapipe does).
//
// Thread safety: as Deformer, and as its Context: no call on it may overlap a call on
// any other object of the same Context (including map_rest_to_world/map_world_to_rest and
// record()). Deformers on different Contexts may be used concurrently.
class SIMFFD_VULKAN_API VulkanDeformer final : public simffd::Deformer {
public:
    // Builds the binding (simffd::make_binding), uploads mesh and tables once and creates
    // every pipeline. The output goes to an internal buffer until set_output() is called.
    VulkanDeformer(std::shared_ptr<Context> context, const MeshView& mesh,
                   const DeformerSettings& settings, const VulkanDeformerOptions& options = {});
    // Waits for nothing: simffd's own submissions are complete when its calls return; work
    // the caller submitted with record()'s command buffers must have completed (simffd
    // never calls vkDeviceWaitIdle, the device may be busy with the renderer's work).
    ~VulkanDeformer() override;
    VulkanDeformer(const VulkanDeformer&) = delete;
    VulkanDeformer& operator=(const VulkanDeformer&) = delete;

    // Output into the caller's buffer instead of simffd's own; throws Error (naming the
    // problem) for a null buffer, a bad stride/offset or a buffer too small. Do not call
    // while a command buffer recorded by record() is pending.
    void set_output(const VertexBufferTarget& target);
    // Read fields from the caller's buffers at record() time instead of uploaded ones.
    // Same pending-work rule as set_output.
    void set_device_fields(const DeviceFields& fields);
    // Copies host fields into simffd's staging buffer; the next record() copies them to the
    // device and reads them (and switches back from device fields). The previous submission
    // of record() must have completed.
    void upload_fields(const FieldsView& fields);

    // Records every dispatch of one step and the barriers between them; dt > 0 and finite.
    // The recording begins with a barrier after all earlier work on the queue (so earlier
    // reads of the output are done before it is overwritten). Before a vertex stage reads
    // the output the caller adds: src COMPUTE_SHADER / SHADER_WRITE → dst VERTEX_INPUT /
    // VERTEX_ATTRIBUTE_READ. The command buffer must be on the Context's queue family.
    void record(VkCommandBuffer cmd, float dt);

    // upload_fields + record + submit + wait.
    void step(const FieldsView& fields, float dt) override;
    // Clears the accumulated state (waits for the device); the next step starts from rest.
    void reset() override;
    // Reads every stage's latest output back (waits for the device).
    void read_stages(StageData& out) override;
    // Model::lattice (see simffd::Deformer::set_lattice): uploads the caller's lattice and
    // applies it into the output (submits and waits; no record() may be pending). record()
    // and step() then apply it again, need no fields and dispatch only stats and apply.
    void set_lattice(std::span<const glm::vec3> deformed) override;
    // Statistics of the latest completed step (step(), or a record() whose submission has
    // finished: each record() ends by setting an event that this checks; never blocks, and
    // never reads a step still in flight). After reset(): the rest shape's (1, 1, 0).
    StepStats stats() const override;
    const Binding& binding() const override;
    // GPU times of the latest step whose submission has completed: step() waits for them;
    // after a caller's own record() + submit they appear once that work has finished
    // (until then the previous step's are returned). Never blocks.
    StageTimings timings() const;

    // Batch maps between rest space and the world (docs/design.md §8), on the device, for arbitrary
    // query points (a simulator's particles, probes). Both use the latest step's relaxed
    // lattice and settings.object_to_world: that of the last step() or reset(), or of the last
    // record() — whose command buffer must have been submitted to the Context's queue before
    // a map is called (the maps' own submissions are ordered after it). Each call submits and
    // waits; `rest` and `world` are tightly packed glm::vec3 arrays of equal size (Error
    // otherwise; nothing happens for zero points). Point buffers are split into chunks of at
    // most one storage-buffer binding (as the apply stage), so the point count is bounded by
    // device memory only. Pipelines exist from construction; the host-visible point buffers
    // grow to the largest call so far and are reused.
    //
    // Forward: world[i] = object_to_world · Σ λ_a·L'[corner_a] for rest[i], the apply
    // stage's position math (points outside the lattice are extrapolated affinely, §2);
    // agrees with simffd::map_rest_to_world on the same lattice to float rounding.
    void map_rest_to_world(std::span<const glm::vec3> rest, std::span<glm::vec3> world);
    // Inverse: rest[i] for world[i], and inside[i] = 1 when the point lies in a deformed
    // tet, 0 otherwise (`inside` may be empty, else it has world.size() entries). The same
    // tables and search as simffd::InverseMap (see there: outside points get the affine
    // extrapolation of the best candidate tet; non-finite points map to NaN, outside), so
    // results agree with it to float rounding, flags except within ~1e-5 (barycentric) of
    // a tet face. What is rebuilt when: on the first inverse call after each step/reset the
    // relaxed lattice is read back, an InverseMap is built on the CPU and its tables are
    // uploaded (one small read-back, one upload); later calls before the next step reuse
    // them. The tables are bound whole: Error when one exceeds a binding (the largest, the
    // tet geometry, takes 320 bytes a lattice cell: about 400k cells at 128 MiB).
    void map_world_to_rest(std::span<const glm::vec3> world, std::span<glm::vec3> rest,
                           std::span<std::uint8_t> inside = {});

    // How many chunks (dispatches) the apply stage and the averaging stage use.
    std::size_t vertex_chunk_count() const;
    std::size_t bin_chunk_count() const;
    // The shape of each stage's dispatches, computed from their parameters (no GPU work):
    // the invocations dispatched in all (whole workgroups) and the most mesh elements —
    // bin entries (triangles) or vertices — that any one invocation loops over (0 for the
    // lattice-only stages; the averaging's second level counts block sums as elements).
    struct DispatchShape {
        std::uint64_t invocations = 0;
        std::uint64_t serial_max = 0;
        std::uint32_t dispatches = 0;
    };
    struct DispatchShapes {
        DispatchShape average, deform, relax, apply;
    };
    DispatchShapes dispatch_shapes() const;
    // Device-memory allocations this deformer holds (sub-allocated: one per memory type
    // its buffers use, plus the maps' point buffers and inverse tables once used).
    std::size_t memory_allocation_count() const;

    struct SIMFFD_VULKAN_NO_EXPORT Impl;

private:
    std::unique_ptr<Impl> impl_;
};

}  // namespace simffd::vk
