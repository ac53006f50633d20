// "Bring your own Vulkan": the test creates its own instance (validation + sync validation,
// its own messenger), device, queue and an interleaved vertex buffer with extra bytes;
// simffd writes positions/normals at the given offset/stride and touches nothing else, and
// destroys nothing of the caller's.
#include <cstring>

#include "gpu_test_support.hpp"

namespace simffd::gpu_test {
namespace {

VKAPI_ATTR VkBool32 VKAPI_CALL count_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                             VkDebugUtilsMessageTypeFlagsEXT,
                                             const VkDebugUtilsMessengerCallbackDataEXT* data,
                                             void* user) {
    if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT &&
        !(data->pMessageIdName && std::strcmp(data->pMessageIdName, "Loader Message") == 0))
        static_cast<ValidationLog*>(user)->add(data->pMessage);
    return VK_FALSE;
}

// The caller's side of the test: plain Vulkan, owned and destroyed here.
struct CallerVulkan {
    explicit CallerVulkan(ValidationLog& validation_log) : log(validation_log) {}
    ValidationLog& log;
    VkInstance instance = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;
    std::uint32_t family = 0;

    // Returns false when there is no device with a compute queue.
    bool create() {
        const char* layer = "VK_LAYER_KHRONOS_validation";
        const char* extensions[] = {VK_EXT_DEBUG_UTILS_EXTENSION_NAME,
                                    VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME};
        VkDebugUtilsMessengerCreateInfoEXT m{
            VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
        m.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                            VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
        m.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                        VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                        VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
        m.pfnUserCallback = count_message;
        m.pUserData = &log;
        const VkValidationFeatureEnableEXT sync =
            VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
        VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
        features.enabledValidationFeatureCount = 1;
        features.pEnabledValidationFeatures = &sync;
        m.pNext = &features;
        VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
        app.apiVersion = VK_API_VERSION_1_1;
        VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
        info.pNext = &m;
        info.pApplicationInfo = &app;
        info.enabledLayerCount = 1;
        info.ppEnabledLayerNames = &layer;
        info.enabledExtensionCount = 2;
        info.ppEnabledExtensionNames = extensions;
        const VkResult r = vkCreateInstance(&info, nullptr, &instance);
        if (r == VK_ERROR_INCOMPATIBLE_DRIVER) return false;
        if (r != VK_SUCCESS) throw vk::VulkanError("vkCreateInstance (test)", r);
        m.pNext = nullptr;
        auto create_messenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT"));
        create_messenger(instance, &m, nullptr, &messenger);

        std::uint32_t count = 0;
        vkEnumeratePhysicalDevices(instance, &count, nullptr);
        std::vector<VkPhysicalDevice> devices(count);
        vkEnumeratePhysicalDevices(instance, &count, devices.data());
        for (VkPhysicalDevice pd : devices) {
            std::uint32_t n = 0;
            vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
            std::vector<VkQueueFamilyProperties> families(n);
            vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, families.data());
            for (std::uint32_t f = 0; f < n && !physical; ++f)
                if (families[f].queueFlags & VK_QUEUE_COMPUTE_BIT) {
                    physical = pd;
                    family = f;
                }
        }
        if (!physical) return false;
        const float priority = 1.0f;
        VkDeviceQueueCreateInfo q{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
        q.queueFamilyIndex = family;
        q.queueCount = 1;
        q.pQueuePriorities = &priority;
        VkDeviceCreateInfo d{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
        d.queueCreateInfoCount = 1;
        d.pQueueCreateInfos = &q;
        if (vkCreateDevice(physical, &d, nullptr, &device) != VK_SUCCESS) return false;
        vkGetDeviceQueue(device, family, 0, &queue);
        return true;
    }

    ~CallerVulkan() {
        if (device) vkDestroyDevice(device, nullptr);
        if (messenger) {
            auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
                vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"));
            destroy(instance, messenger, nullptr);
        }
        if (instance) vkDestroyInstance(instance, nullptr);
    }
};

TEST(ExternalDevice, WritesInterleavedBufferAtOffsetAndStrideOnly) {
    ValidationLog log;
    auto caller = std::make_unique<CallerVulkan>(log);
    if (!caller->create()) {
        const vk::NoDeviceError e("no Vulkan device with a compute queue");
        SIMFFD_NO_DEVICE(e);
    }
    const Mesh mesh = make_matchstick(1200);
    DeformerSettings settings;
    settings.model = Model::match;
    settings.match.cells = 10;

    // Interleaved layout: 44-byte stride, position at 8, normal at 24; the data starts at a
    // byte offset that is not a multiple of the storage-buffer alignment.
    const std::uint32_t stride = 44, position_offset = 8, normal_offset = 24;
    const VkDeviceSize offset = 52;
    const VkDeviceSize bytes = offset + VkDeviceSize(mesh.positions.size()) * stride + 64;
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = bytes;
    info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                 VK_BUFFER_USAGE_VERTEX_BUFFER_BIT;
    VkBuffer buffer;
    ASSERT_EQ(vkCreateBuffer(caller->device, &info, nullptr, &buffer), VK_SUCCESS);
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(caller->device, buffer, &req);
    VkPhysicalDeviceMemoryProperties mp;
    vkGetPhysicalDeviceMemoryProperties(caller->physical, &mp);
    const VkMemoryPropertyFlags host =
        VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
    std::uint32_t type = 0;
    while (type < mp.memoryTypeCount && !((req.memoryTypeBits >> type) & 1u &&
                                          (mp.memoryTypes[type].propertyFlags & host) == host))
        ++type;
    ASSERT_LT(type, mp.memoryTypeCount);
    VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    alloc.allocationSize = req.size;
    alloc.memoryTypeIndex = type;
    VkDeviceMemory memory;
    ASSERT_EQ(vkAllocateMemory(caller->device, &alloc, nullptr, &memory), VK_SUCCESS);
    ASSERT_EQ(vkBindBufferMemory(caller->device, buffer, memory, 0), VK_SUCCESS);
    unsigned char* mapped = nullptr;
    ASSERT_EQ(
        vkMapMemory(caller->device, memory, 0, VK_WHOLE_SIZE, 0, reinterpret_cast<void**>(&mapped)),
        VK_SUCCESS);
    std::memset(mapped, 0xA5, bytes);

    StageData from_stages;
    CpuDeformer cpu(mesh.view(), settings);
    {
        vk::ExternalDevice external{caller->instance, caller->physical, caller->device,
                                    caller->queue, caller->family};
        auto ctx = vk::Context::wrap(external);
        EXPECT_EQ(ctx->device(), caller->device);
        vk::VulkanDeformer gpu(ctx, mesh.view(), settings);
        vk::VertexBufferTarget target;
        target.buffer = buffer;
        target.offset = offset;
        target.size = bytes - offset;
        target.stride = stride;
        target.position_offset = position_offset;
        target.normal_offset = normal_offset;
        gpu.set_output(target);
        for (int step = 0; step < 3; ++step) {
            const Fields f = burn_fields(
                mesh.positions, [](glm::vec3 p) { return p.z / 0.11f; }, step, 21u);
            gpu.step(f.view(), 0.1f);
            cpu.step(f.view(), 0.1f);
        }
        gpu.read_stages(from_stages);
    }  // simffd's Context and deformer are gone; the caller's objects must still work.
    ASSERT_EQ(vkDeviceWaitIdle(caller->device), VK_SUCCESS);

    // Every byte outside the written floats still holds the fill pattern.
    std::vector<bool> written(bytes, false);
    for (std::size_t v = 0; v < mesh.positions.size(); ++v)
        for (std::uint32_t at : {position_offset, normal_offset})
            for (int b = 0; b < 12; ++b) written[offset + v * stride + at + b] = true;
    std::size_t touched = 0;
    for (VkDeviceSize b = 0; b < bytes; ++b)
        if (!written[b] && mapped[b] != 0xA5) ++touched;
    EXPECT_EQ(touched, 0u) << "bytes outside the positions/normals were modified";

    std::vector<glm::vec3> positions(mesh.positions.size()), normals(mesh.positions.size());
    for (std::size_t v = 0; v < positions.size(); ++v) {
        std::memcpy(&positions[v], mapped + offset + v * stride + position_offset, 12);
        std::memcpy(&normals[v], mapped + offset + v * stride + normal_offset, 12);
    }
    EXPECT_TRUE(same_bits(positions, from_stages.positions))
        << "read_stages reads the caller's buffer";
    EXPECT_TRUE(same_bits(normals, from_stages.normals));
    expect_close("positions", positions, cpu.stages().positions,
                 2e-5f * object_size(cpu.binding()));
    expect_close("normals", normals, cpu.stages().normals, 1e-4f);

    vkDestroyBuffer(caller->device, buffer, nullptr);
    vkFreeMemory(caller->device, memory, nullptr);
    caller.reset();  // destroying the device reports anything simffd leaked
    EXPECT_EQ(log.count(), 0u) << "validation messages were reported (printed above)";
}

}  // namespace
}  // namespace simffd::gpu_test
