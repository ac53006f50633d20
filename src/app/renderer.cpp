#include "renderer.hpp"

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include <simffd/error.hpp>

#include "render_frag_spv.h"  // generated at build time: simffd_render_frag_spv[]
#include "render_vert_spv.h"  // simffd_render_vert_spv[]

namespace simffd::app {

namespace {

using simffd::vk::VulkanError;

void check(VkResult r, const char* what) {
    if (r != VK_SUCCESS) throw VulkanError(std::string("renderer: ") + what, r);
}

struct PushConstants {
    glm::mat4 view_proj;
    glm::vec4 light_dir;
    glm::vec4 eye;
};
static_assert(sizeof(PushConstants) == 96);

constexpr VkFormat kColorFormat = VK_FORMAT_R8G8B8A8_UNORM;
constexpr VkFormat kDepthFormat = VK_FORMAT_D32_SFLOAT;

}  // namespace

Camera look_at_sphere(glm::vec3 target, float radius, float azimuth_deg, float elevation_deg,
                      float fov_deg, float aspect) {
    const float az = glm::radians(azimuth_deg), el = glm::radians(elevation_deg);
    const glm::vec3 dir(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    const float fov_y = glm::radians(fov_deg);
    const float fov_x = 2.0f * std::atan(std::tan(0.5f * fov_y) * aspect);
    const float half = 0.5f * std::min(fov_x, fov_y);
    const float dist = radius / std::sin(half);
    Camera c;
    c.eye = target + dist * dir;
    glm::mat4 view = glm::lookAtRH(c.eye, target, glm::vec3(0.0f, 0.0f, 1.0f));
    glm::mat4 proj = glm::perspectiveRH_ZO(fov_y, aspect, std::max(1e-3f, dist - 1.5f * radius),
                                           dist + 1.5f * radius);
    proj[1][1] *= -1.0f;  // Vulkan's y points down
    c.view_proj = proj * view;
    // Key light from above, in front, a little to the side of the eye.
    c.light_dir = glm::normalize(glm::vec3(0.0f, 0.0f, 1.0f) + 0.6f * dir +
                                 0.3f * glm::vec3(-dir.y, dir.x, 0.0f));
    return c;
}

struct Renderer::Impl {
    VkDevice device = VK_NULL_HANDLE;
    const simffd::vk::Context* ctx = nullptr;
    std::size_t vertex_count = 0;
    std::uint32_t index_count = 0;

    struct Buffer {
        VkBuffer buffer = VK_NULL_HANDLE;
        VkDeviceMemory memory = VK_NULL_HANDLE;
        VkDeviceSize size = 0;
        void* mapped = nullptr;
    };
    struct ImageRes {
        VkImage image = VK_NULL_HANDLE;
        VkDeviceMemory memory = VK_NULL_HANDLE;
        VkImageView view = VK_NULL_HANDLE;
    };
    Buffer vertices, colors, burnt, indices, readback;
    ImageRes color, depth;
    VkRenderPass render_pass = VK_NULL_HANDLE;
    VkFramebuffer framebuffer = VK_NULL_HANDLE;
    VkPipelineLayout layout = VK_NULL_HANDLE;
    VkPipeline pipeline = VK_NULL_HANDLE;

    ~Impl() {
        if (device == VK_NULL_HANDLE) return;
        vkDeviceWaitIdle(device);
        if (pipeline) vkDestroyPipeline(device, pipeline, nullptr);
        if (layout) vkDestroyPipelineLayout(device, layout, nullptr);
        if (framebuffer) vkDestroyFramebuffer(device, framebuffer, nullptr);
        if (render_pass) vkDestroyRenderPass(device, render_pass, nullptr);
        for (ImageRes* im : {&color, &depth}) {
            if (im->view) vkDestroyImageView(device, im->view, nullptr);
            if (im->image) vkDestroyImage(device, im->image, nullptr);
            if (im->memory) vkFreeMemory(device, im->memory, nullptr);
        }
        for (Buffer* b : {&vertices, &colors, &burnt, &indices, &readback}) {
            if (b->buffer) vkDestroyBuffer(device, b->buffer, nullptr);
            if (b->memory) vkFreeMemory(device, b->memory, nullptr);  // unmaps
        }
    }

    std::uint32_t memory_type(std::uint32_t bits, VkMemoryPropertyFlags preferred,
                              VkMemoryPropertyFlags required) const {
        try {
            return ctx->find_memory_type(bits, preferred);
        } catch (const simffd::Error&) {
            return ctx->find_memory_type(bits, required);
        }
    }

    // A host-visible, coherent, persistently mapped buffer.
    Buffer make_buffer(VkDeviceSize size, VkBufferUsageFlags usage, bool cached = false) {
        Buffer b;
        b.size = size;
        VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
        info.size = size;
        info.usage = usage;
        info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
        check(vkCreateBuffer(device, &info, nullptr, &b.buffer), "creating a buffer");
        VkMemoryRequirements req;
        vkGetBufferMemoryRequirements(device, b.buffer, &req);
        const VkMemoryPropertyFlags required =
            VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
        const VkMemoryPropertyFlags preferred =
            required | (cached ? VK_MEMORY_PROPERTY_HOST_CACHED_BIT : VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
        VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        alloc.allocationSize = req.size;
        alloc.memoryTypeIndex = memory_type(req.memoryTypeBits, preferred, required);
        check(vkAllocateMemory(device, &alloc, nullptr, &b.memory), "allocating buffer memory");
        check(vkBindBufferMemory(device, b.buffer, b.memory, 0), "binding buffer memory");
        check(vkMapMemory(device, b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped), "mapping a buffer");
        return b;
    }

    ImageRes make_image(VkFormat format, VkImageUsageFlags usage, VkImageAspectFlags aspect,
                        int width, int height) {
        ImageRes im;
        VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
        info.imageType = VK_IMAGE_TYPE_2D;
        info.format = format;
        info.extent = {std::uint32_t(width), std::uint32_t(height), 1};
        info.mipLevels = 1;
        info.arrayLayers = 1;
        info.samples = VK_SAMPLE_COUNT_1_BIT;
        info.tiling = VK_IMAGE_TILING_OPTIMAL;
        info.usage = usage;
        info.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
        check(vkCreateImage(device, &info, nullptr, &im.image), "creating an image");
        VkMemoryRequirements req;
        vkGetImageMemoryRequirements(device, im.image, &req);
        VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        alloc.allocationSize = req.size;
        alloc.memoryTypeIndex = memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, 0);
        check(vkAllocateMemory(device, &alloc, nullptr, &im.memory), "allocating image memory");
        check(vkBindImageMemory(device, im.image, im.memory, 0), "binding image memory");
        VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
        view.image = im.image;
        view.viewType = VK_IMAGE_VIEW_TYPE_2D;
        view.format = format;
        view.subresourceRange = {aspect, 0, 1, 0, 1};
        check(vkCreateImageView(device, &view, nullptr, &im.view), "creating an image view");
        return im;
    }

    VkShaderModule make_shader(const std::uint32_t* code, std::size_t bytes) {
        VkShaderModuleCreateInfo info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
        info.codeSize = bytes;
        info.pCode = code;
        VkShaderModule m;
        check(vkCreateShaderModule(device, &info, nullptr, &m), "creating a shader module");
        return m;
    }

    void make_pass_and_pipeline(int width, int height) {
        VkAttachmentDescription att[2]{};
        att[0].format = kColorFormat;
        att[0].samples = VK_SAMPLE_COUNT_1_BIT;
        att[0].loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
        att[0].storeOp = VK_ATTACHMENT_STORE_OP_STORE;
        att[0].stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
        att[0].stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
        att[0].initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
        att[0].finalLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
        att[1] = att[0];
        att[1].format = kDepthFormat;
        att[1].storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
        att[1].finalLayout = VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL;
        VkAttachmentReference color_ref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
        VkAttachmentReference depth_ref{1, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
        VkSubpassDescription subpass{};
        subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
        subpass.colorAttachmentCount = 1;
        subpass.pColorAttachments = &color_ref;
        subpass.pDepthStencilAttachment = &depth_ref;
        // The previous frame's copy out of the colour image and its depth tests come first.
        VkSubpassDependency deps[2]{};
        deps[0].srcSubpass = VK_SUBPASS_EXTERNAL;
        deps[0].dstSubpass = 0;
        deps[0].srcStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT;
        deps[0].srcAccessMask = VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
        deps[0].dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT |
                               VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT;
        deps[0].dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT |
                                VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT |
                                VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_READ_BIT;
        // The colour writes come before the copy recorded after the pass.
        deps[1].srcSubpass = 0;
        deps[1].dstSubpass = VK_SUBPASS_EXTERNAL;
        deps[1].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
        deps[1].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
        deps[1].dstStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT;
        deps[1].dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
        VkRenderPassCreateInfo rp{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
        rp.attachmentCount = 2;
        rp.pAttachments = att;
        rp.subpassCount = 1;
        rp.pSubpasses = &subpass;
        rp.dependencyCount = 2;
        rp.pDependencies = deps;
        check(vkCreateRenderPass(device, &rp, nullptr, &render_pass), "creating the render pass");

        VkImageView views[2] = {color.view, depth.view};
        VkFramebufferCreateInfo fb{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
        fb.renderPass = render_pass;
        fb.attachmentCount = 2;
        fb.pAttachments = views;
        fb.width = std::uint32_t(width);
        fb.height = std::uint32_t(height);
        fb.layers = 1;
        check(vkCreateFramebuffer(device, &fb, nullptr, &framebuffer), "creating the framebuffer");

        VkPushConstantRange push{VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0,
                                 sizeof(PushConstants)};
        VkPipelineLayoutCreateInfo pl{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
        pl.pushConstantRangeCount = 1;
        pl.pPushConstantRanges = &push;
        check(vkCreatePipelineLayout(device, &pl, nullptr, &layout), "creating the pipeline layout");

        VkShaderModule vs = make_shader(simffd_render_vert_spv, sizeof(simffd_render_vert_spv));
        VkShaderModule fs = make_shader(simffd_render_frag_spv, sizeof(simffd_render_frag_spv));
        VkPipelineShaderStageCreateInfo stages[2]{};
        stages[0].sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
        stages[0].stage = VK_SHADER_STAGE_VERTEX_BIT;
        stages[0].module = vs;
        stages[0].pName = "main";
        stages[1] = stages[0];
        stages[1].stage = VK_SHADER_STAGE_FRAGMENT_BIT;
        stages[1].module = fs;

        // Binding 0: the deformer's output {position, normal}; binding 1: colours;
        // binding 2: burnt (0 intact … 1 gone).
        VkVertexInputBindingDescription bindings[3] = {{0, 24, VK_VERTEX_INPUT_RATE_VERTEX},
                                                       {1, sizeof(VertexColor), VK_VERTEX_INPUT_RATE_VERTEX},
                                                       {2, 4, VK_VERTEX_INPUT_RATE_VERTEX}};
        VkVertexInputAttributeDescription attrs[5] = {
            {0, 0, VK_FORMAT_R32G32B32_SFLOAT, 0},
            {1, 0, VK_FORMAT_R32G32B32_SFLOAT, 12},
            {2, 1, VK_FORMAT_R8G8B8A8_UNORM, 0},
            {3, 1, VK_FORMAT_R8G8B8A8_UNORM, 4},
            {4, 2, VK_FORMAT_R32_SFLOAT, 0}};
        VkPipelineVertexInputStateCreateInfo vi{VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
        vi.vertexBindingDescriptionCount = 3;
        vi.pVertexBindingDescriptions = bindings;
        vi.vertexAttributeDescriptionCount = 5;
        vi.pVertexAttributeDescriptions = attrs;
        VkPipelineInputAssemblyStateCreateInfo ia{VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
        ia.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
        VkViewport viewport{0, 0, float(width), float(height), 0.0f, 1.0f};
        VkRect2D scissor{{0, 0}, {std::uint32_t(width), std::uint32_t(height)}};
        VkPipelineViewportStateCreateInfo vp{VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
        vp.viewportCount = 1;
        vp.pViewports = &viewport;
        vp.scissorCount = 1;
        vp.pScissors = &scissor;
        VkPipelineRasterizationStateCreateInfo rs{VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
        rs.polygonMode = VK_POLYGON_MODE_FILL;
        rs.cullMode = VK_CULL_MODE_NONE;  // thin sheets are seen from both sides
        rs.frontFace = VK_FRONT_FACE_COUNTER_CLOCKWISE;
        rs.lineWidth = 1.0f;
        VkPipelineMultisampleStateCreateInfo ms{VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
        ms.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
        VkPipelineDepthStencilStateCreateInfo ds{VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
        ds.depthTestEnable = VK_TRUE;
        ds.depthWriteEnable = VK_TRUE;
        ds.depthCompareOp = VK_COMPARE_OP_LESS;
        VkPipelineColorBlendAttachmentState blend{};
        blend.colorWriteMask = VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT |
                               VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT;
        VkPipelineColorBlendStateCreateInfo cb{VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
        cb.attachmentCount = 1;
        cb.pAttachments = &blend;
        VkGraphicsPipelineCreateInfo gp{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
        gp.stageCount = 2;
        gp.pStages = stages;
        gp.pVertexInputState = &vi;
        gp.pInputAssemblyState = &ia;
        gp.pViewportState = &vp;
        gp.pRasterizationState = &rs;
        gp.pMultisampleState = &ms;
        gp.pDepthStencilState = &ds;
        gp.pColorBlendState = &cb;
        gp.layout = layout;
        gp.renderPass = render_pass;
        VkResult r = vkCreateGraphicsPipelines(device, VK_NULL_HANDLE, 1, &gp, nullptr, &pipeline);
        vkDestroyShaderModule(device, vs, nullptr);
        vkDestroyShaderModule(device, fs, nullptr);
        check(r, "creating the graphics pipeline");
    }
};

Renderer::Renderer(std::shared_ptr<simffd::vk::Context> context, int width, int height,
                   std::span<const std::uint32_t> indices, std::size_t vertex_count)
    : context_(std::move(context)), width_(width), height_(height), impl_(std::make_unique<Impl>()) {
    if (!context_) throw Error("renderer: no Vulkan context");
    if (width < 1 || height < 1) throw Error("renderer: image size must be positive");
    if (vertex_count == 0 || indices.empty() || indices.size() % 3 != 0)
        throw Error("renderer: the mesh needs vertices and whole triangles");
    {
        // The renderer draws on the context's queue: it must do graphics too.
        std::uint32_t n = 0;
        vkGetPhysicalDeviceQueueFamilyProperties(context_->physical_device(), &n, nullptr);
        std::vector<VkQueueFamilyProperties> families(n);
        vkGetPhysicalDeviceQueueFamilyProperties(context_->physical_device(), &n, families.data());
        const std::uint32_t f = context_->queue_family_index();
        if (f >= n || !(families[f].queueFlags & VK_QUEUE_GRAPHICS_BIT))
            throw Error("renderer: the simffd context's queue family " + std::to_string(f) +
                        " does not support graphics");
    }
    Impl& m = *impl_;
    m.device = context_->device();
    m.ctx = context_.get();
    m.vertex_count = vertex_count;
    m.index_count = std::uint32_t(indices.size());

    // STORAGE for the deformer's apply stage, TRANSFER_SRC for VulkanDeformer::read_stages.
    m.vertices = m.make_buffer(VkDeviceSize(vertex_count) * 24,
                               VK_BUFFER_USAGE_VERTEX_BUFFER_BIT | VK_BUFFER_USAGE_STORAGE_BUFFER_BIT |
                                   VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
    m.colors = m.make_buffer(VkDeviceSize(vertex_count) * sizeof(VertexColor),
                             VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
    m.burnt = m.make_buffer(VkDeviceSize(vertex_count) * 4, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
    m.indices = m.make_buffer(VkDeviceSize(indices.size()) * 4, VK_BUFFER_USAGE_INDEX_BUFFER_BIT);
    m.readback = m.make_buffer(VkDeviceSize(width) * height * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                               /*cached=*/true);
    std::memcpy(m.indices.mapped, indices.data(), indices.size() * 4);
    std::memset(m.vertices.mapped, 0, std::size_t(m.vertices.size));
    for (VertexColor& c : colors()) c = VertexColor{};
    std::memset(m.burnt.mapped, 0, std::size_t(m.burnt.size));

    m.color = m.make_image(kColorFormat,
                           VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                           VK_IMAGE_ASPECT_COLOR_BIT, width, height);
    m.depth = m.make_image(kDepthFormat, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT,
                           VK_IMAGE_ASPECT_DEPTH_BIT, width, height);
    m.make_pass_and_pipeline(width, height);
}

Renderer::~Renderer() = default;

simffd::vk::VertexBufferTarget Renderer::vertex_target() const {
    simffd::vk::VertexBufferTarget t;
    t.buffer = impl_->vertices.buffer;
    t.offset = 0;
    t.size = impl_->vertices.size;
    t.stride = 24;
    t.position_offset = 0;
    t.normal_offset = 12;
    t.write_normals = true;
    return t;
}

std::span<float> Renderer::vertices() {
    return {static_cast<float*>(impl_->vertices.mapped), impl_->vertex_count * 6};
}

std::span<VertexColor> Renderer::colors() {
    return {static_cast<VertexColor*>(impl_->colors.mapped), impl_->vertex_count};
}

std::span<float> Renderer::burnt() {
    return {static_cast<float*>(impl_->burnt.mapped), impl_->vertex_count};
}

void Renderer::render(const std::function<void(VkCommandBuffer)>& before, Image& out) {
    Impl& m = *impl_;
    context_->submit_and_wait([&](VkCommandBuffer cmd) {
        if (before) before(cmd);
        // What vulkan.hpp asks for before a vertex stage reads the deformer's output.
        VkMemoryBarrier to_vertex{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        to_vertex.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
        to_vertex.dstAccessMask = VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                             VK_PIPELINE_STAGE_VERTEX_INPUT_BIT, 0, 1, &to_vertex, 0, nullptr, 0,
                             nullptr);

        VkClearValue clears[2];
        clears[0].color = {{0.075f, 0.08f, 0.095f, 1.0f}};
        clears[1].depthStencil = {1.0f, 0};
        VkRenderPassBeginInfo begin{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
        begin.renderPass = m.render_pass;
        begin.framebuffer = m.framebuffer;
        begin.renderArea = {{0, 0}, {std::uint32_t(width_), std::uint32_t(height_)}};
        begin.clearValueCount = 2;
        begin.pClearValues = clears;
        vkCmdBeginRenderPass(cmd, &begin, VK_SUBPASS_CONTENTS_INLINE);
        vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, m.pipeline);
        PushConstants pc{camera_.view_proj, glm::vec4(camera_.light_dir, 0.0f),
                         glm::vec4(camera_.eye, 1.0f)};
        vkCmdPushConstants(cmd, m.layout, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT,
                           0, sizeof pc, &pc);
        VkBuffer vbs[3] = {m.vertices.buffer, m.colors.buffer, m.burnt.buffer};
        VkDeviceSize offsets[3] = {0, 0, 0};
        vkCmdBindVertexBuffers(cmd, 0, 3, vbs, offsets);
        vkCmdBindIndexBuffer(cmd, m.indices.buffer, 0, VK_INDEX_TYPE_UINT32);
        vkCmdDrawIndexed(cmd, m.index_count, 1, 0, 0, 0);
        vkCmdEndRenderPass(cmd);

        VkBufferImageCopy copy{};
        copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        copy.imageExtent = {std::uint32_t(width_), std::uint32_t(height_), 1};
        vkCmdCopyImageToBuffer(cmd, m.color.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                               m.readback.buffer, 1, &copy);
        // The host reads the image copy and the deformed vertices after the wait.
        VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_SHADER_WRITE_BIT;
        to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                             VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0, nullptr, 0, nullptr);
    });
    out.width = width_;
    out.height = height_;
    out.rgba.resize(std::size_t(width_) * height_ * 4);
    std::memcpy(out.rgba.data(), m.readback.mapped, out.rgba.size());
}

}  // namespace simffd::app
