// Turning VkResults into exceptions (internal to simffd::vulkan).
#pragma once

#include <string>

#include <simffd/vulkan.hpp>

namespace simffd::vk::detail {

// Throws VulkanError("<what>", result) unless the call succeeded.
inline void check(VkResult result, const char* what) {
    if (result != VK_SUCCESS) throw VulkanError(what, result);
}

}  // namespace simffd::vk::detail
