// The Vulkan context: a headless instance/device/queue that simffd creates, or the caller's
// objects wrapped (Kompute/vk-bootstrap "bring your own Vulkan"), plus a command pool and a
// fence for simffd's own one-time submissions.
#include <simffd/vulkan.hpp>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "check.hpp"
#include "context_impl.hpp"

namespace simffd::vk {

const char* result_name(VkResult r) {
    switch (r) {
#define SIMFFD_RESULT(name) \
    case name: return #name;
        SIMFFD_RESULT(VK_SUCCESS)
        SIMFFD_RESULT(VK_NOT_READY)
        SIMFFD_RESULT(VK_TIMEOUT)
        SIMFFD_RESULT(VK_EVENT_SET)
        SIMFFD_RESULT(VK_EVENT_RESET)
        SIMFFD_RESULT(VK_INCOMPLETE)
        SIMFFD_RESULT(VK_ERROR_OUT_OF_HOST_MEMORY)
        SIMFFD_RESULT(VK_ERROR_OUT_OF_DEVICE_MEMORY)
        SIMFFD_RESULT(VK_ERROR_INITIALIZATION_FAILED)
        SIMFFD_RESULT(VK_ERROR_DEVICE_LOST)
        SIMFFD_RESULT(VK_ERROR_MEMORY_MAP_FAILED)
        SIMFFD_RESULT(VK_ERROR_LAYER_NOT_PRESENT)
        SIMFFD_RESULT(VK_ERROR_EXTENSION_NOT_PRESENT)
        SIMFFD_RESULT(VK_ERROR_FEATURE_NOT_PRESENT)
        SIMFFD_RESULT(VK_ERROR_INCOMPATIBLE_DRIVER)
        SIMFFD_RESULT(VK_ERROR_TOO_MANY_OBJECTS)
        SIMFFD_RESULT(VK_ERROR_FORMAT_NOT_SUPPORTED)
        SIMFFD_RESULT(VK_ERROR_FRAGMENTED_POOL)
        SIMFFD_RESULT(VK_ERROR_UNKNOWN)
        SIMFFD_RESULT(VK_ERROR_OUT_OF_POOL_MEMORY)
        SIMFFD_RESULT(VK_ERROR_INVALID_EXTERNAL_HANDLE)
        SIMFFD_RESULT(VK_ERROR_FRAGMENTATION)
        SIMFFD_RESULT(VK_ERROR_INVALID_OPAQUE_CAPTURE_ADDRESS)
        SIMFFD_RESULT(VK_PIPELINE_COMPILE_REQUIRED)
        SIMFFD_RESULT(VK_ERROR_SURFACE_LOST_KHR)
        SIMFFD_RESULT(VK_ERROR_NATIVE_WINDOW_IN_USE_KHR)
        SIMFFD_RESULT(VK_SUBOPTIMAL_KHR)
        SIMFFD_RESULT(VK_ERROR_OUT_OF_DATE_KHR)
        SIMFFD_RESULT(VK_ERROR_VALIDATION_FAILED_EXT)
        SIMFFD_RESULT(VK_ERROR_INVALID_SHADER_NV)
        SIMFFD_RESULT(VK_ERROR_NOT_PERMITTED_KHR)
#undef SIMFFD_RESULT
        default: return "VkResult (unnamed)";
    }
}

VulkanError::VulkanError(const std::string& what_was_done, VkResult result)
    : simffd::Error("Vulkan: " + what_was_done + " failed with " + result_name(result) + " (" +
                    std::to_string(int(result)) + ")"),
      result_(result) {}

namespace {

const char* const kValidationLayer = "VK_LAYER_KHRONOS_validation";

bool has_layer(const char* name) {
    std::uint32_t count = 0;
    vkEnumerateInstanceLayerProperties(&count, nullptr);
    std::vector<VkLayerProperties> layers(count);
    vkEnumerateInstanceLayerProperties(&count, layers.data());
    return std::any_of(layers.begin(), layers.end(), [&](const VkLayerProperties& l) {
        return std::strcmp(l.layerName, name) == 0;
    });
}

bool has_instance_extension(const char* layer, const char* name) {
    std::uint32_t count = 0;
    vkEnumerateInstanceExtensionProperties(layer, &count, nullptr);
    std::vector<VkExtensionProperties> exts(count);
    vkEnumerateInstanceExtensionProperties(layer, &count, exts.data());
    return std::any_of(exts.begin(), exts.end(), [&](const VkExtensionProperties& e) {
        return std::strcmp(e.extensionName, name) == 0;
    });
}

bool has_device_extension(VkPhysicalDevice pd, const char* name) {
    std::uint32_t count = 0;
    vkEnumerateDeviceExtensionProperties(pd, nullptr, &count, nullptr);
    std::vector<VkExtensionProperties> exts(count);
    vkEnumerateDeviceExtensionProperties(pd, nullptr, &count, exts.data());
    return std::any_of(exts.begin(), exts.end(), [&](const VkExtensionProperties& e) {
        return std::strcmp(e.extensionName, name) == 0;
    });
}

VKAPI_ATTR VkBool32 VKAPI_CALL on_debug_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                VkDebugUtilsMessageTypeFlagsEXT,
                                                const VkDebugUtilsMessengerCallbackDataEXT* data,
                                                void* user) {
    // Only warnings and errors count; the loader's own chatter is not a validation message.
    if (severity < VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) return VK_FALSE;
    if (data->pMessageIdName && std::strcmp(data->pMessageIdName, "Loader Message") == 0)
        return VK_FALSE;
    auto* impl = static_cast<Context::Impl*>(user);
    impl->validation_messages.fetch_add(1);
    std::string message = data->pMessage ? data->pMessage : "(no message)";
    if (impl->on_validation_message) impl->on_validation_message(message);
    return VK_FALSE;
}

VkDebugUtilsMessengerCreateInfoEXT messenger_info(Context::Impl* impl) {
    VkDebugUtilsMessengerCreateInfoEXT info{
        VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    info.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                           VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    info.pfnUserCallback = on_debug_message;
    info.pUserData = impl;
    return info;
}

int device_type_rank(VkPhysicalDeviceType type) {
    switch (type) {
        case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 4;
        case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 3;
        case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
        case VK_PHYSICAL_DEVICE_TYPE_CPU: return 1;
        default: return 0;
    }
}

// The family to use: graphics+compute (a renderer can share the queue), else compute.
int pick_queue_family(VkPhysicalDevice pd) {
    std::uint32_t count = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(pd, &count, nullptr);
    std::vector<VkQueueFamilyProperties> families(count);
    vkGetPhysicalDeviceQueueFamilyProperties(pd, &count, families.data());
    int compute_only = -1;
    for (std::uint32_t f = 0; f < count; ++f) {
        const VkQueueFlags flags = families[f].queueFlags;
        if ((flags & VK_QUEUE_GRAPHICS_BIT) && (flags & VK_QUEUE_COMPUTE_BIT)) return int(f);
        if ((flags & VK_QUEUE_COMPUTE_BIT) && compute_only < 0) compute_only = int(f);
    }
    return compute_only;
}

std::string hex(std::uint32_t value) {
    char text[16];
    std::snprintf(text, sizeof text, "0x%x", unsigned(value));
    return text;
}

bool is_index(const std::string& s) {
    return !s.empty() &&
           std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

struct Candidate {
    VkPhysicalDevice device;
    VkPhysicalDeviceProperties properties;
    int queue_family;
};

Candidate pick_physical_device(VkInstance instance, std::string filter) {
    if (const char* env = std::getenv("SIMFFD_DEVICE"); env && *env) filter = env;
    std::uint32_t count = 0;
    detail::check(vkEnumeratePhysicalDevices(instance, &count, nullptr),
                  "vkEnumeratePhysicalDevices");
    std::vector<VkPhysicalDevice> devices(count);
    detail::check(vkEnumeratePhysicalDevices(instance, &count, devices.data()),
                  "vkEnumeratePhysicalDevices");
    if (devices.empty()) throw NoDeviceError("simffd::vk: no Vulkan device found");

    std::string listing;
    const Candidate* best = nullptr;
    std::vector<Candidate> usable;
    usable.reserve(devices.size());
    for (std::size_t i = 0; i < devices.size(); ++i) {
        Candidate c{devices[i], {}, pick_queue_family(devices[i])};
        vkGetPhysicalDeviceProperties(devices[i], &c.properties);
        listing += "\n  " + std::to_string(i) + ": " + c.properties.deviceName;
        if (c.properties.apiVersion < VK_API_VERSION_1_1 || c.queue_family < 0) {
            listing += " (unusable: needs Vulkan 1.1 and a compute queue)";
            continue;
        }
        if (!filter.empty()) {
            const bool match =
                is_index(filter) ? std::to_string(i) == filter
                                 : std::strstr(c.properties.deviceName, filter.c_str()) != nullptr;
            if (!match) continue;
        }
        usable.push_back(c);
    }
    for (const Candidate& c : usable)
        if (!best || device_type_rank(c.properties.deviceType) >
                         device_type_rank(best->properties.deviceType))
            best = &c;
    if (!best)
        throw NoDeviceError(
            filter.empty()
                ? "simffd::vk: no usable Vulkan device; found:" + listing
                : "simffd::vk: no usable Vulkan device matches '" + filter +
                      "' (SIMFFD_DEVICE or ContextOptions::device_filter); found:" + listing);
    return *best;
}

}  // namespace

Context::Impl::~Impl() {
    if (device) {
        if (fence) vkDestroyFence(device, fence, nullptr);
        if (command_pool) vkDestroyCommandPool(device, command_pool, nullptr);
        if (owns_device) vkDestroyDevice(device, nullptr);
    }
    if (instance && owns_instance) {
        if (messenger) {
            auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
                vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"));
            if (destroy) destroy(instance, messenger, nullptr);
        }
        vkDestroyInstance(instance, nullptr);
    }
}

void Context::Impl::finish_setup() {
    vkGetPhysicalDeviceProperties(physical_device, &properties);
    vkGetPhysicalDeviceMemoryProperties(physical_device, &memory_properties);
    if (properties.apiVersion < VK_API_VERSION_1_1)  // the kernels are SPIR-V 1.3
        throw Error(std::string("simffd::vk: ") + properties.deviceName +
                    " supports only Vulkan 1.0; simffd needs 1.1");
    std::uint32_t count = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(physical_device, &count, nullptr);
    std::vector<VkQueueFamilyProperties> families(count);
    vkGetPhysicalDeviceQueueFamilyProperties(physical_device, &count, families.data());
    if (queue_family_index >= count)
        throw Error("simffd::vk: queue family index " + std::to_string(queue_family_index) +
                    " is out of range (the device has " + std::to_string(count) + ")");
    if (!(families[queue_family_index].queueFlags & VK_QUEUE_COMPUTE_BIT))
        throw Error("simffd::vk: queue family " + std::to_string(queue_family_index) +
                    " does not support compute");
    timestamp_valid_bits = families[queue_family_index].timestampValidBits;

    VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pool_info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pool_info.queueFamilyIndex = queue_family_index;
    detail::check(vkCreateCommandPool(device, &pool_info, nullptr, &command_pool),
                  "vkCreateCommandPool");
    VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    alloc.commandPool = command_pool;
    alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    alloc.commandBufferCount = 1;
    detail::check(vkAllocateCommandBuffers(device, &alloc, &command_buffer),
                  "vkAllocateCommandBuffers");
    VkFenceCreateInfo fence_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    detail::check(vkCreateFence(device, &fence_info, nullptr, &fence), "vkCreateFence");
}

Context::Context(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Context::~Context() = default;

std::shared_ptr<Context> Context::create_headless(const ContextOptions& options) {
    auto impl = std::make_unique<Impl>();
    impl->owns_instance = impl->owns_device = true;
    impl->on_validation_message = options.on_validation_message;
    const bool validation = options.validation || options.synchronization_validation;

    std::vector<const char*> layers, extensions;
    if (validation) {
        if (!has_layer(kValidationLayer))
            throw Error(
                "simffd::vk: validation was requested but VK_LAYER_KHRONOS_validation is "
                "not installed");
        layers.push_back(kValidationLayer);
        if (!has_instance_extension(nullptr, VK_EXT_DEBUG_UTILS_EXTENSION_NAME))
            throw Error("simffd::vk: validation needs VK_EXT_debug_utils, which is not available");
        extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    }
    if (options.synchronization_validation) {
        if (!has_instance_extension(kValidationLayer, VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME))
            throw Error(
                "simffd::vk: synchronization validation needs VK_EXT_validation_features "
                "from the validation layer");
        extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
    }
    // Portability drivers (MoltenVK) are only listed when the application says it copes.
    const bool portability = has_instance_extension(nullptr, "VK_KHR_portability_enumeration");
    if (portability) extensions.push_back("VK_KHR_portability_enumeration");

    // simffd needs 1.1; a renderer on the same device may use more.
    std::uint32_t loader_version = VK_API_VERSION_1_0;
    vkEnumerateInstanceVersion(&loader_version);
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.pApplicationName = "simffd";
    app.pEngineName = "simffd";
    app.apiVersion = std::min<std::uint32_t>(loader_version, VK_API_VERSION_1_3);
    if (app.apiVersion < VK_API_VERSION_1_1)
        throw NoDeviceError("simffd::vk: the Vulkan loader offers only Vulkan 1.0; 1.1 is needed");

    // Chain: instance info → messenger (catches create/destroy-instance messages) →
    // validation features.
    VkDebugUtilsMessengerCreateInfoEXT messenger = messenger_info(impl.get());
    const VkValidationFeatureEnableEXT sync_feature =
        VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
    VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
    features.enabledValidationFeatureCount = 1;
    features.pEnabledValidationFeatures = &sync_feature;
    if (options.synchronization_validation) messenger.pNext = &features;

    VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    info.pNext = validation ? &messenger : nullptr;
    if (portability) info.flags |= 0x00000001;  // VK_INSTANCE_CREATE_ENUMERATE_PORTABILITY_BIT_KHR
    info.pApplicationInfo = &app;
    info.enabledLayerCount = std::uint32_t(layers.size());
    info.ppEnabledLayerNames = layers.data();
    info.enabledExtensionCount = std::uint32_t(extensions.size());
    info.ppEnabledExtensionNames = extensions.data();
    const VkResult created = vkCreateInstance(&info, nullptr, &impl->instance);
    if (created == VK_ERROR_INCOMPATIBLE_DRIVER)
        throw NoDeviceError(
            "simffd::vk: no Vulkan driver (vkCreateInstance: VK_ERROR_INCOMPATIBLE_DRIVER)");
    detail::check(created, "vkCreateInstance");

    if (validation) {
        auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(impl->instance, "vkCreateDebugUtilsMessengerEXT"));
        VkDebugUtilsMessengerCreateInfoEXT standalone = messenger_info(impl.get());
        detail::check(create ? create(impl->instance, &standalone, nullptr, &impl->messenger)
                             : VK_ERROR_EXTENSION_NOT_PRESENT,
                      "vkCreateDebugUtilsMessengerEXT");
    }

    const Candidate chosen = pick_physical_device(impl->instance, options.device_filter);
    impl->physical_device = chosen.device;
    impl->queue_family_index = std::uint32_t(chosen.queue_family);

    const float priority = 1.0f;
    VkDeviceQueueCreateInfo queue_info{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    queue_info.queueFamilyIndex = impl->queue_family_index;
    queue_info.queueCount = 1;
    queue_info.pQueuePriorities = &priority;
    std::vector<const char*> device_extensions;
    for (const std::string& name : options.device_extensions) {
        if (!has_device_extension(chosen.device, name.c_str()))
            throw Error("simffd::vk: device extension " + name + " is not supported by " +
                        chosen.properties.deviceName);
        device_extensions.push_back(name.c_str());
    }
    const char* const portability_subset = "VK_KHR_portability_subset";  // required where offered
    if (has_device_extension(chosen.device, portability_subset) &&
        std::none_of(device_extensions.begin(), device_extensions.end(),
                     [&](const char* e) { return std::strcmp(e, portability_subset) == 0; }))
        device_extensions.push_back(portability_subset);
    VkDeviceCreateInfo device_info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    device_info.pNext = options.device_features_chain;
    device_info.queueCreateInfoCount = 1;
    device_info.pQueueCreateInfos = &queue_info;
    device_info.enabledExtensionCount = std::uint32_t(device_extensions.size());
    device_info.ppEnabledExtensionNames = device_extensions.data();
    detail::check(vkCreateDevice(chosen.device, &device_info, nullptr, &impl->device),
                  "vkCreateDevice");
    vkGetDeviceQueue(impl->device, impl->queue_family_index, 0, &impl->queue);
    impl->finish_setup();
    return std::shared_ptr<Context>(new Context(std::move(impl)));
}

std::shared_ptr<Context> Context::wrap(const ExternalDevice& external) {
    if (!external.instance || !external.physical_device || !external.device || !external.queue)
        throw Error(
            "simffd::vk: Context::wrap needs the instance, physical device, device and "
            "queue (one of them is VK_NULL_HANDLE)");
    auto impl = std::make_unique<Impl>();
    impl->instance = external.instance;
    impl->physical_device = external.physical_device;
    impl->device = external.device;
    impl->queue = external.queue;
    impl->queue_family_index = external.queue_family_index;
    impl->finish_setup();
    return std::shared_ptr<Context>(new Context(std::move(impl)));
}

VkInstance Context::instance() const {
    return impl_->instance;
}
VkPhysicalDevice Context::physical_device() const {
    return impl_->physical_device;
}
VkDevice Context::device() const {
    return impl_->device;
}
VkQueue Context::queue() const {
    return impl_->queue;
}
std::uint32_t Context::queue_family_index() const {
    return impl_->queue_family_index;
}
const VkPhysicalDeviceProperties& Context::properties() const {
    return impl_->properties;
}
std::string Context::device_name() const {
    return impl_->properties.deviceName;
}
std::uint32_t Context::timestamp_valid_bits() const {
    return impl_->timestamp_valid_bits;
}
std::size_t Context::validation_message_count() const {
    return impl_->validation_messages.load();
}

std::uint32_t Context::find_memory_type(std::uint32_t type_bits,
                                        VkMemoryPropertyFlags flags) const {
    const VkPhysicalDeviceMemoryProperties& m = impl_->memory_properties;
    for (std::uint32_t i = 0; i < m.memoryTypeCount; ++i)
        if ((type_bits & (1u << i)) && (m.memoryTypes[i].propertyFlags & flags) == flags) return i;
    throw Error("simffd::vk: no memory type with properties " + hex(flags) + " among type bits " +
                hex(type_bits));
}

void Context::submit_and_wait(const std::function<void(VkCommandBuffer)>& record) {
    VkCommandBuffer cmd = impl_->command_buffer;
    detail::check(vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer");
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    detail::check(vkBeginCommandBuffer(cmd, &begin), "vkBeginCommandBuffer");
    record(cmd);
    detail::check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
    VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmd;
    detail::check(vkQueueSubmit(impl_->queue, 1, &submit, impl_->fence), "vkQueueSubmit");
    detail::check(vkWaitForFences(impl_->device, 1, &impl_->fence, VK_TRUE, UINT64_MAX),
                  "vkWaitForFences");
    detail::check(vkResetFences(impl_->device, 1, &impl_->fence), "vkResetFences");
}

}  // namespace simffd::vk
