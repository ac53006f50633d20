// The Vulkan context: headless creation with validation, device choice, error reporting.
#include "gpu_test_support.hpp"

namespace simffd::gpu_test {
namespace {

class ContextTest : public GpuTest {};

TEST_F(ContextTest, CreatesHeadlessDeviceWithComputeQueue) {
    ASSERT_NE(ctx_->device(), VK_NULL_HANDLE);
    ASSERT_NE(ctx_->queue(), VK_NULL_HANDLE);
    EXPECT_FALSE(ctx_->device_name().empty());
    std::printf("device: %s\n", ctx_->device_name().c_str());
    EXPECT_GE(ctx_->properties().apiVersion, std::uint32_t(VK_API_VERSION_1_1));
    // Host-visible memory exists on every device; an impossible request throws.
    EXPECT_NO_THROW(ctx_->find_memory_type(~0u, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT));
    EXPECT_THROW(ctx_->find_memory_type(0u, 0), Error);
    int recorded = 0;
    ctx_->submit_and_wait([&](VkCommandBuffer cmd) {
        EXPECT_NE(cmd, VK_NULL_HANDLE);
        ++recorded;
    });
    EXPECT_EQ(recorded, 1);
    EXPECT_EQ(ctx_->validation_message_count(), 0u);
}

TEST_F(ContextTest, FilterMatchingNoDeviceThrowsNoDeviceError) {
    if (std::getenv("SIMFFD_DEVICE")) GTEST_SKIP() << "SIMFFD_DEVICE overrides the filter";
    vk::ContextOptions options;
    options.validation = true;
    options.device_filter = "no such device, surely";
    try {
        vk::Context::create_headless(options);
        FAIL() << "expected NoDeviceError";
    } catch (const vk::NoDeviceError& e) {
        EXPECT_NE(std::string(e.what()).find("no such device, surely"), std::string::npos)
            << e.what();
        EXPECT_NE(std::string(e.what()).find(ctx_->device_name()), std::string::npos)
            << "the message lists the devices found: " << e.what();
    }
}

TEST_F(ContextTest, FilterByIndexAndNamePicksThatDevice) {
    if (std::getenv("SIMFFD_DEVICE")) GTEST_SKIP() << "SIMFFD_DEVICE overrides the filter";
    vk::ContextOptions options;
    options.validation = true;
    auto log = log_;
    options.on_validation_message = [log](const std::string& m) { log->add(m); };
    options.device_filter = ctx_->device_name().substr(0, 4);
    EXPECT_EQ(vk::Context::create_headless(options)->device_name(), ctx_->device_name());
    // An index picks that entry of vkEnumeratePhysicalDevices' list.
    std::uint32_t count = 1;
    VkPhysicalDevice first = VK_NULL_HANDLE;
    vkEnumeratePhysicalDevices(ctx_->instance(), &count, &first);
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(first, &props);
    options.device_filter = "0";
    EXPECT_EQ(vk::Context::create_headless(options)->device_name(), std::string(props.deviceName));
}

// The checks the other tests rely on are live: a core-validation error and a
// synchronization hazard (two unsynchronized fills of one buffer) are both reported.
TEST_F(ContextTest, ValidationAndSyncValidationReportMessages) {
    vk::ContextOptions options;
    options.synchronization_validation = true;
    auto seen = std::make_shared<std::vector<std::string>>();
    options.on_validation_message = [seen](const std::string& m) { seen->push_back(m); };
    auto ctx = vk::Context::create_headless(options);

    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = 0;  // invalid: VUID-VkBufferCreateInfo-size-00912
    info.usage = VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    VkBuffer invalid = VK_NULL_HANDLE;
    if (vkCreateBuffer(ctx->device(), &info, nullptr, &invalid) == VK_SUCCESS)
        vkDestroyBuffer(ctx->device(), invalid, nullptr);
    EXPECT_EQ(seen->size(), 1u);
    EXPECT_EQ(ctx->validation_message_count(), seen->size());

    info.size = 64;
    VkBuffer buffer;
    ASSERT_EQ(vkCreateBuffer(ctx->device(), &info, nullptr, &buffer), VK_SUCCESS);
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(ctx->device(), buffer, &req);
    VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    alloc.allocationSize = req.size;
    alloc.memoryTypeIndex = ctx->find_memory_type(req.memoryTypeBits, 0);
    VkDeviceMemory memory;
    ASSERT_EQ(vkAllocateMemory(ctx->device(), &alloc, nullptr, &memory), VK_SUCCESS);
    ASSERT_EQ(vkBindBufferMemory(ctx->device(), buffer, memory, 0), VK_SUCCESS);
    ctx->submit_and_wait([&](VkCommandBuffer cmd) {
        vkCmdFillBuffer(cmd, buffer, 0, 64, 1);
        vkCmdFillBuffer(cmd, buffer, 0, 64, 2);  // write-after-write hazard
    });
    EXPECT_GE(seen->size(), 2u) << "synchronization validation did not report the hazard";
    bool hazard = false;
    for (const std::string& m : *seen)
        hazard = hazard || m.find("SYNC-HAZARD") != std::string::npos;
    EXPECT_TRUE(hazard);
    vkDestroyBuffer(ctx->device(), buffer, nullptr);
    vkFreeMemory(ctx->device(), memory, nullptr);
}

TEST_F(ContextTest, MissingDeviceExtensionIsNamed) {
    vk::ContextOptions options;
    options.validation = true;
    options.device_extensions = {"VK_SIMFFD_not_an_extension"};
    try {
        vk::Context::create_headless(options);
        FAIL() << "expected an Error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("VK_SIMFFD_not_an_extension"), std::string::npos)
            << e.what();
    }
}

TEST_F(ContextTest, WrapRejectsNullHandles) {
    vk::ExternalDevice external;
    external.instance = ctx_->instance();
    EXPECT_THROW(vk::Context::wrap(external), Error);
}

TEST(VulkanError, NamesTheCallAndTheResult) {
    const vk::VulkanError e("vkQueueSubmit (step)", VK_ERROR_DEVICE_LOST);
    EXPECT_EQ(e.result(), VK_ERROR_DEVICE_LOST);
    EXPECT_NE(std::string(e.what()).find("vkQueueSubmit (step)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("VK_ERROR_DEVICE_LOST"), std::string::npos) << e.what();
    EXPECT_STREQ(vk::result_name(VK_ERROR_OUT_OF_DEVICE_MEMORY), "VK_ERROR_OUT_OF_DEVICE_MEMORY");
}

}  // namespace
}  // namespace simffd::gpu_test
