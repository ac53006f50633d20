// RAII wrappers for the few Vulkan objects simffd::vulkan creates over and over: buffers
// with their memory, and compute kernels (set layout + pipeline layout + pipeline).
// Internal to simffd::vulkan.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <simffd/vulkan.hpp>

namespace simffd::vk::detail {

enum class MemoryUse {
    device,    // device-local where the device has it: uploaded once or written by kernels
    upload,    // host-visible, coherent, persistently mapped: host writes, device reads
    readback,  // host-visible (cached where possible), persistently mapped: device writes
};

class MemoryArena;

class Buffer {
public:
    Buffer() = default;
    // A buffer of at least `size` bytes (never zero-sized, so empty tables still bind) with
    // a memory allocation of its own: for transient and growing buffers.
    Buffer(const Context& context, VkDeviceSize size, VkBufferUsageFlags usage, MemoryUse use);
    ~Buffer();
    Buffer(Buffer&& other) noexcept;
    Buffer& operator=(Buffer&& other) noexcept;
    Buffer(const Buffer&) = delete;
    Buffer& operator=(const Buffer&) = delete;

    VkBuffer handle() const { return buffer_; }
    VkDeviceSize size() const { return size_; }
    void* mapped() const { return mapped_; }  // null for MemoryUse::device

private:
    friend class MemoryArena;
    void release();
    VkDevice device_ = VK_NULL_HANDLE;
    VkBuffer buffer_ = VK_NULL_HANDLE;
    VkDeviceMemory memory_ = VK_NULL_HANDLE;  // owned; null when sub-allocated
    VkDeviceSize size_ = 0;
    void* mapped_ = nullptr;
};

// Sub-allocation: buffers are created unbound, then commit() makes one vkAllocateMemory
// per memory type they need (device-local, and the host-visible upload / readback types
// where the device has separate ones; one in all on lavapipe and unified-memory GPUs),
// binds every buffer at its aligned offset and maps the host-visible ones. Destroy the
// buffers before the arena (declare the arena first).
class MemoryArena {
public:
    explicit MemoryArena(const Context& context) : context_(&context) {}
    MemoryArena() = default;
    ~MemoryArena();
    MemoryArena(MemoryArena&& other) noexcept;
    MemoryArena& operator=(MemoryArena&& other) noexcept;
    MemoryArena(const MemoryArena&) = delete;
    MemoryArena& operator=(const MemoryArena&) = delete;

    // Makes `target` a buffer sub-allocated from this arena, usable once commit() has run.
    // `target` must stay where it is until then and be destroyed before the arena.
    void create(Buffer& target, VkDeviceSize size, VkBufferUsageFlags usage, MemoryUse use);
    void commit();
    std::size_t allocation_count() const { return memory_.size(); }

private:
    friend class Buffer;
    struct Pending {
        Buffer* buffer;
        MemoryUse use;
    };
    void release();
    const Context* context_ = nullptr;
    std::vector<Pending> pending_;
    std::vector<VkDeviceMemory> memory_;
};

// One compute pipeline from embedded SPIR-V. Its descriptor set 0 has the parameter block at
// binding 0 (uniform buffer) and `storage_buffers` storage buffers at bindings 1..n; the
// push constants are `push_size` bytes; the workgroup size is specialization constant 0.
// `cache`, when given (the caller's VkPipelineCache), is used for the pipeline's creation.
class Kernel {
public:
    Kernel(const Context& context, std::span<const std::uint32_t> spirv,
           std::uint32_t storage_buffers, std::uint32_t push_size, std::uint32_t workgroup_size,
           const char* name, VkPipelineCache cache = VK_NULL_HANDLE);
    ~Kernel();
    Kernel(const Kernel&) = delete;
    Kernel& operator=(const Kernel&) = delete;

    VkDescriptorSetLayout set_layout() const { return set_layout_; }
    std::uint32_t storage_buffers() const { return storage_buffers_; }
    // Binds the pipeline and set, pushes `push` and dispatches at least `invocations`
    // invocations (nothing for zero), in rows of workgroups when one row would exceed
    // maxComputeWorkGroupCount[0].
    void dispatch(VkCommandBuffer cmd, VkDescriptorSet set, const void* push,
                  std::uint32_t invocations) const;
    // The invocations such a dispatch runs (whole workgroups, all rows).
    std::uint64_t dispatched_invocations(std::uint32_t invocations) const;

private:
    void destroy();
    VkDevice device_;
    std::uint32_t storage_buffers_, push_size_, workgroup_size_, max_groups_x_;
    VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
    VkPipelineLayout pipeline_layout_ = VK_NULL_HANDLE;
    VkPipeline pipeline_ = VK_NULL_HANDLE;
};

// A device-level handle destroyed with its owner (descriptor pools, query pools).
template <class Handle, void (*Destroy)(VkDevice, Handle, const VkAllocationCallbacks*)>
class Owned {
public:
    Owned() = default;
    Owned(VkDevice device, Handle handle) : device_(device), handle_(handle) {}
    ~Owned() { reset(); }
    Owned(Owned&& o) noexcept : device_(o.device_), handle_(o.handle_) {
        o.handle_ = VK_NULL_HANDLE;
    }
    Owned& operator=(Owned&& o) noexcept {
        if (this != &o) {
            reset();
            device_ = o.device_;
            handle_ = o.handle_;
            o.handle_ = VK_NULL_HANDLE;
        }
        return *this;
    }
    Owned(const Owned&) = delete;
    Owned& operator=(const Owned&) = delete;
    Handle get() const { return handle_; }
    void reset() {
        if (handle_) Destroy(device_, handle_, nullptr);
        handle_ = VK_NULL_HANDLE;
    }

private:
    VkDevice device_ = VK_NULL_HANDLE;
    Handle handle_ = VK_NULL_HANDLE;
};
using DescriptorPool = Owned<VkDescriptorPool, vkDestroyDescriptorPool>;
using QueryPool = Owned<VkQueryPool, vkDestroyQueryPool>;
using Event = Owned<VkEvent, vkDestroyEvent>;

// A range of a buffer as a descriptor sees it.
struct BufferRange {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceSize offset = 0;
    VkDeviceSize range = VK_WHOLE_SIZE;
};

// Writes a kernel's set: `params` at binding 0, `storage[i]` at binding i + 1.
void write_set(VkDevice device, VkDescriptorSet set, BufferRange params,
               std::span<const BufferRange> storage);

// The barrier every simffd command buffer starts with: all earlier work on the queue
// (compute, transfers, the caller's rendering) before any compute or transfer of ours, with
// earlier shader/transfer/host writes made visible.
void barrier_after_everything(VkCommandBuffer cmd);
// Compute-to-compute dependency between two kernels (writes visible to reads and writes).
void barrier_compute_to_compute(VkCommandBuffer cmd);
// Transfer writes (copies, fills) visible to the kernels that follow.
void barrier_transfer_to_compute(VkCommandBuffer cmd);
// Compute writes visible to transfers (read-backs) and to the host.
void barrier_compute_to_transfer_and_host(VkCommandBuffer cmd);

}  // namespace simffd::vk::detail
