// Context::Impl (internal to simffd::vulkan).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

#include <simffd/vulkan.hpp>

namespace simffd::vk {

struct Context::Impl {
    VkInstance instance = VK_NULL_HANDLE;
    VkPhysicalDevice physical_device = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;
    std::uint32_t queue_family_index = 0;
    bool owns_instance = false;  // false for wrap(): the caller's objects are never destroyed
    bool owns_device = false;
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;

    VkPhysicalDeviceProperties properties{};
    VkPhysicalDeviceMemoryProperties memory_properties{};
    std::uint32_t timestamp_valid_bits = 0;

    VkCommandPool command_pool = VK_NULL_HANDLE;  // for submit_and_wait
    VkCommandBuffer command_buffer = VK_NULL_HANDLE;
    VkFence fence = VK_NULL_HANDLE;

    std::atomic<std::size_t> validation_messages{0};
    std::function<void(const std::string&)> on_validation_message;

    ~Impl();
    // Queries properties and creates the command pool and fence, once the handles are set.
    void finish_setup();
};

}  // namespace simffd::vk
