// simffd::vulkan — the Vulkan compute backend (DESIGN §7). "Bring your own Vulkan": the
// library can create a headless context or wrap the caller's instance/device/queue, and can
// write deformed positions/normals straight into the caller's vertex buffer.
// Public API uses plain C handles from <vulkan/vulkan.h>.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include <simffd/deformer.hpp>
#include <simffd/error.hpp>

namespace simffd::vk {

// A failed Vulkan call: the message says what was being done and names the VkResult.
class VulkanError : public simffd::Error {
public:
    VulkanError(const std::string& what_was_done, VkResult result);
    VkResult result() const { return result_; }

private:
    VkResult result_;
};

struct ContextOptions {
    bool validation = false;               // VK_LAYER_KHRONOS_validation + debug messenger
    bool synchronization_validation = false;
    // Device choice: discrete > integrated > virtual > CPU. The environment variable
    // SIMFFD_DEVICE (a substring of the device name, or an index) overrides it.
    std::string device_filter;
    // Called for every validation warning/error (loader info chatter is filtered out).
    std::function<void(const std::string&)> on_validation_message;
};

// The caller's objects, for Context::wrap. The queue must support compute; simffd records
// nothing on it but its own submissions (step()) or into the caller's command buffers.
struct ExternalDevice {
    VkInstance instance = VK_NULL_HANDLE;
    VkPhysicalDevice physical_device = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;
    std::uint32_t queue_family_index = 0;
};

class Context {
public:
    // Creates instance, device and a compute queue; throws VulkanError/Error on failure
    // (e.g. no Vulkan device).
    static std::shared_ptr<Context> create_headless(const ContextOptions& options = {});
    // Wraps the caller's objects; the Context then destroys nothing it did not create.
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
    // Number of validation messages seen so far (headless contexts with validation only).
    std::size_t validation_message_count() const;

    // A memory type index with these properties among `type_bits`; throws if none.
    std::uint32_t find_memory_type(std::uint32_t type_bits, VkMemoryPropertyFlags flags) const;
    // Records with `record` into a one-time command buffer, submits and waits.
    void submit_and_wait(const std::function<void(VkCommandBuffer)>& record);

    struct Impl;

private:
    explicit Context(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

// Where the apply stage writes in the caller's buffer (needs VK_BUFFER_USAGE_STORAGE_BUFFER
// _BIT): vertex v's position goes to offset + v·stride + position_offset (3 floats), its
// normal to offset + v·stride + normal_offset. All multiples of 4 bytes. Other bytes are
// left untouched.
struct VertexBufferTarget {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceSize offset = 0;
    VkDeviceSize size = 0;                  // bytes usable from `offset`
    std::uint32_t stride = 24;
    std::uint32_t position_offset = 0;
    std::uint32_t normal_offset = 12;
    bool write_normals = true;
};

// Fields that a GPU simulation wrote: float arrays (one per vertex or per triangle).
struct DeviceFields {
    VkBuffer temperature = VK_NULL_HANDLE;
    VkDeviceSize temperature_offset = 0;
    VkBuffer pyrolysis_rate = VK_NULL_HANDLE;
    VkDeviceSize pyrolysis_rate_offset = 0;
    FieldDomain domain = FieldDomain::per_vertex;
};

// GPU time per stage of the latest step, from timestamp queries (0 where unsupported).
struct StageTimings {
    double average_ms = 0, deform_ms = 0, relax_ms = 0, apply_ms = 0, total_ms = 0;
};

class VulkanDeformer final : public simffd::Deformer {
public:
    VulkanDeformer(std::shared_ptr<Context> context, const MeshView& mesh,
                   const DeformerSettings& settings);
    ~VulkanDeformer() override;

    // Output into the caller's buffer instead of simffd's own.
    void set_output(const VertexBufferTarget& target);
    // Read fields from the caller's buffers at record() time instead of uploaded ones.
    void set_device_fields(const DeviceFields& fields);
    // Copies host fields into simffd's field buffers (used by the next record()).
    void upload_fields(const FieldsView& fields);

    // Records every dispatch of one step and the barriers between them. Before a vertex
    // stage reads the output the caller adds: src COMPUTE_SHADER / SHADER_WRITE →
    // dst VERTEX_INPUT / VERTEX_ATTRIBUTE_READ.
    void record(VkCommandBuffer cmd, float dt);

    // upload_fields + record + submit + wait.
    void step(const FieldsView& fields, float dt) override;
    void reset() override;
    void read_stages(StageData& out) override;
    StepStats stats() const override;
    const Binding& binding() const override;
    StageTimings timings() const;

    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};

}  // namespace simffd::vk
