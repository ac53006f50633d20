#include "resources.hpp"

#include <algorithm>
#include <string>
#include <utility>

#include "check.hpp"

namespace simffd::vk::detail {

namespace {

VkBuffer create_buffer(VkDevice device, VkDeviceSize size, VkBufferUsageFlags usage) {
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = size;
    info.usage = usage;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    VkBuffer buffer = VK_NULL_HANDLE;
    check(vkCreateBuffer(device, &info, nullptr, &buffer), "vkCreateBuffer");
    return buffer;
}

// The memory type for a use: preferred properties first, then the ones that are enough.
std::uint32_t memory_type_for(const Context& context, std::uint32_t type_bits, MemoryUse use) {
    std::vector<VkMemoryPropertyFlags> choices;
    const VkMemoryPropertyFlags host =
        VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
    switch (use) {
        case MemoryUse::device: choices = {VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, 0}; break;
        case MemoryUse::upload: choices = {host}; break;
        case MemoryUse::readback:
            choices = {host | VK_MEMORY_PROPERTY_HOST_CACHED_BIT, host};
            break;
    }
    for (std::size_t c = 0;; ++c) {
        try {
            return context.find_memory_type(type_bits, choices[c]);
        } catch (const simffd::Error&) {
            if (c + 1 == choices.size()) throw;
        }
    }
}

}  // namespace

Buffer::Buffer(const Context& context, VkDeviceSize size, VkBufferUsageFlags usage, MemoryUse use)
    : device_(context.device()), size_(std::max<VkDeviceSize>(size, 16)) {
    buffer_ = create_buffer(device_, size_, usage);
    try {
        VkMemoryRequirements req;
        vkGetBufferMemoryRequirements(device_, buffer_, &req);
        VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        alloc.allocationSize = req.size;
        alloc.memoryTypeIndex = memory_type_for(context, req.memoryTypeBits, use);
        check(vkAllocateMemory(device_, &alloc, nullptr, &memory_),
              ("vkAllocateMemory (" + std::to_string(req.size) + " bytes)").c_str());
        check(vkBindBufferMemory(device_, buffer_, memory_, 0), "vkBindBufferMemory");
        if (use != MemoryUse::device)
            check(vkMapMemory(device_, memory_, 0, VK_WHOLE_SIZE, 0, &mapped_), "vkMapMemory");
    } catch (...) {
        release();
        throw;
    }
}

void MemoryArena::create(Buffer& target, VkDeviceSize size, VkBufferUsageFlags usage,
                         MemoryUse use) {
    Buffer b;
    b.device_ = context_->device();
    b.size_ = std::max<VkDeviceSize>(size, 16);
    b.buffer_ = create_buffer(b.device_, b.size_, usage);
    target = std::move(b);
    pending_.push_back({&target, use});
}

MemoryArena::~MemoryArena() {
    release();
}

MemoryArena::MemoryArena(MemoryArena&& o) noexcept
    : context_(o.context_), pending_(std::move(o.pending_)), memory_(std::move(o.memory_)) {
    o.memory_.clear();
}

MemoryArena& MemoryArena::operator=(MemoryArena&& o) noexcept {
    if (this != &o) {
        release();
        context_ = o.context_;
        pending_ = std::move(o.pending_);
        memory_ = std::move(o.memory_);
        o.memory_.clear();
    }
    return *this;
}

void MemoryArena::release() {
    if (!context_) return;
    for (VkDeviceMemory m : memory_) vkFreeMemory(context_->device(), m, nullptr);
    memory_.clear();
}

void MemoryArena::commit() {
    const VkDevice device = context_->device();
    struct Placement {
        Buffer* buffer;
        std::uint32_t type;
        VkDeviceSize offset;
        bool mapped;
    };
    std::vector<Placement> placements;
    std::vector<std::pair<std::uint32_t, VkDeviceSize>> sizes;  // memory type, bytes so far
    for (const Pending& p : pending_) {
        VkMemoryRequirements req;
        vkGetBufferMemoryRequirements(device, p.buffer->buffer_, &req);
        const std::uint32_t type = memory_type_for(*context_, req.memoryTypeBits, p.use);
        auto it = std::find_if(sizes.begin(), sizes.end(), [&](auto& s) { return s.first == type; });
        if (it == sizes.end()) it = sizes.insert(sizes.end(), {type, 0});
        const VkDeviceSize offset = (it->second + req.alignment - 1) / req.alignment * req.alignment;
        it->second = offset + req.size;
        placements.push_back({p.buffer, type, offset, p.use != MemoryUse::device});
    }
    std::vector<std::pair<std::uint32_t, void*>> blocks;  // memory type, mapping
    for (auto [type, bytes] : sizes) {
        VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
        alloc.allocationSize = bytes;
        alloc.memoryTypeIndex = type;
        VkDeviceMemory memory = VK_NULL_HANDLE;
        check(vkAllocateMemory(device, &alloc, nullptr, &memory),
              ("vkAllocateMemory (" + std::to_string(bytes) + " bytes, sub-allocated)").c_str());
        memory_.push_back(memory);
        void* mapped = nullptr;
        const bool host_visible =
            std::any_of(placements.begin(), placements.end(),
                        [&, type = type](const Placement& p) { return p.type == type && p.mapped; });
        if (host_visible) check(vkMapMemory(device, memory, 0, VK_WHOLE_SIZE, 0, &mapped), "vkMapMemory");
        blocks.push_back({type, mapped});
    }
    for (const Placement& p : placements) {
        std::size_t i = 0;
        while (blocks[i].first != p.type) ++i;
        check(vkBindBufferMemory(device, p.buffer->buffer_, memory_[i], p.offset), "vkBindBufferMemory");
        if (p.mapped) p.buffer->mapped_ = static_cast<char*>(blocks[i].second) + p.offset;
    }
    pending_.clear();
}

Buffer::~Buffer() {
    release();
}

Buffer::Buffer(Buffer&& o) noexcept
    : device_(o.device_),
      buffer_(std::exchange(o.buffer_, VK_NULL_HANDLE)),
      memory_(std::exchange(o.memory_, VK_NULL_HANDLE)),
      size_(std::exchange(o.size_, 0)),
      mapped_(std::exchange(o.mapped_, nullptr)) {}

Buffer& Buffer::operator=(Buffer&& o) noexcept {
    if (this != &o) {
        release();
        device_ = o.device_;
        buffer_ = std::exchange(o.buffer_, VK_NULL_HANDLE);
        memory_ = std::exchange(o.memory_, VK_NULL_HANDLE);
        size_ = std::exchange(o.size_, 0);
        mapped_ = std::exchange(o.mapped_, nullptr);
    }
    return *this;
}

void Buffer::release() {
    if (buffer_) vkDestroyBuffer(device_, buffer_, nullptr);
    if (memory_) vkFreeMemory(device_, memory_, nullptr);  // unmaps implicitly
    buffer_ = VK_NULL_HANDLE;
    memory_ = VK_NULL_HANDLE;
    mapped_ = nullptr;
}

Kernel::Kernel(const Context& context, std::span<const std::uint32_t> spirv,
               std::uint32_t storage_buffers, std::uint32_t push_size, std::uint32_t workgroup_size,
               const char* name, VkPipelineCache cache)
    : device_(context.device()),
      storage_buffers_(storage_buffers),
      push_size_(push_size),
      workgroup_size_(workgroup_size),
      max_groups_x_(context.properties().limits.maxComputeWorkGroupCount[0]) {
    const VkDevice device = device_;
    const std::string what = std::string(" (kernel ") + name + ")";
    VkShaderModule module = VK_NULL_HANDLE;
    try {
        std::vector<VkDescriptorSetLayoutBinding> bindings(storage_buffers + 1);
        for (std::uint32_t b = 0; b <= storage_buffers; ++b) {
            bindings[b].binding = b;
            bindings[b].descriptorType =
                b == 0 ? VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
            bindings[b].descriptorCount = 1;
            bindings[b].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
        }
        VkDescriptorSetLayoutCreateInfo set_info{
            VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
        set_info.bindingCount = std::uint32_t(bindings.size());
        set_info.pBindings = bindings.data();
        check(vkCreateDescriptorSetLayout(device, &set_info, nullptr, &set_layout_),
              ("vkCreateDescriptorSetLayout" + what).c_str());

        VkPushConstantRange push{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_size};
        VkPipelineLayoutCreateInfo layout_info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
        layout_info.setLayoutCount = 1;
        layout_info.pSetLayouts = &set_layout_;
        layout_info.pushConstantRangeCount = 1;
        layout_info.pPushConstantRanges = &push;
        check(vkCreatePipelineLayout(device, &layout_info, nullptr, &pipeline_layout_),
              ("vkCreatePipelineLayout" + what).c_str());

        VkShaderModuleCreateInfo module_info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
        module_info.codeSize = spirv.size_bytes();
        module_info.pCode = spirv.data();
        check(vkCreateShaderModule(device, &module_info, nullptr, &module),
              ("vkCreateShaderModule" + what).c_str());

        VkSpecializationMapEntry entry{0, 0, sizeof(std::uint32_t)};  // constant_id 0
        VkSpecializationInfo spec{1, &entry, sizeof(std::uint32_t), &workgroup_size_};
        VkComputePipelineCreateInfo info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
        info.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
        info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
        info.stage.module = module;
        info.stage.pName = "main";
        info.stage.pSpecializationInfo = &spec;
        info.layout = pipeline_layout_;
        check(vkCreateComputePipelines(device, cache, 1, &info, nullptr, &pipeline_),
              ("vkCreateComputePipelines" + what).c_str());
        vkDestroyShaderModule(device, module, nullptr);
    } catch (...) {
        if (module) vkDestroyShaderModule(device, module, nullptr);
        destroy();
        throw;
    }
}

Kernel::~Kernel() {
    destroy();
}

void Kernel::destroy() {
    if (pipeline_) vkDestroyPipeline(device_, pipeline_, nullptr);
    if (pipeline_layout_) vkDestroyPipelineLayout(device_, pipeline_layout_, nullptr);
    if (set_layout_) vkDestroyDescriptorSetLayout(device_, set_layout_, nullptr);
    pipeline_ = VK_NULL_HANDLE;
    pipeline_layout_ = VK_NULL_HANDLE;
    set_layout_ = VK_NULL_HANDLE;
}

void Kernel::dispatch(VkCommandBuffer cmd, VkDescriptorSet set, const void* push,
                      std::uint32_t invocations) const {
    if (invocations == 0) return;
    // Rows of at most max_groups_x workgroups; the kernels rebuild the linear index
    // (simffd_invocation_index) and skip the tail of the last row.
    const std::uint32_t groups = (invocations + workgroup_size_ - 1) / workgroup_size_;
    const std::uint32_t rows = (groups + max_groups_x_ - 1) / max_groups_x_;
    const std::uint32_t per_row = (groups + rows - 1) / rows;
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_layout_, 0, 1, &set, 0,
                            nullptr);
    vkCmdPushConstants(cmd, pipeline_layout_, VK_SHADER_STAGE_COMPUTE_BIT, 0, push_size_, push);
    vkCmdDispatch(cmd, per_row, rows, 1);
}

std::uint64_t Kernel::dispatched_invocations(std::uint32_t invocations) const {
    if (invocations == 0) return 0;
    const std::uint32_t groups = (invocations + workgroup_size_ - 1) / workgroup_size_;
    const std::uint32_t rows = (groups + max_groups_x_ - 1) / max_groups_x_;
    const std::uint32_t per_row = (groups + rows - 1) / rows;
    return std::uint64_t(per_row) * rows * workgroup_size_;
}

void write_set(VkDevice device, VkDescriptorSet set, BufferRange params,
               std::span<const BufferRange> storage) {
    std::vector<VkDescriptorBufferInfo> infos;
    infos.reserve(storage.size() + 1);
    infos.push_back({params.buffer, params.offset, params.range});
    for (const BufferRange& r : storage) infos.push_back({r.buffer, r.offset, r.range});
    std::vector<VkWriteDescriptorSet> writes(infos.size());
    for (std::size_t b = 0; b < infos.size(); ++b) {
        writes[b] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
        writes[b].dstSet = set;
        writes[b].dstBinding = std::uint32_t(b);
        writes[b].descriptorCount = 1;
        writes[b].descriptorType =
            b == 0 ? VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        writes[b].pBufferInfo = &infos[b];
    }
    vkUpdateDescriptorSets(device, std::uint32_t(writes.size()), writes.data(), 0, nullptr);
}

namespace {
void memory_barrier(VkCommandBuffer cmd, VkPipelineStageFlags src_stage, VkAccessFlags src_access,
                    VkPipelineStageFlags dst_stage, VkAccessFlags dst_access) {
    VkMemoryBarrier barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    barrier.srcAccessMask = src_access;
    barrier.dstAccessMask = dst_access;
    vkCmdPipelineBarrier(cmd, src_stage, dst_stage, 0, 1, &barrier, 0, nullptr, 0, nullptr);
}
}  // namespace

void barrier_after_everything(VkCommandBuffer cmd) {
    memory_barrier(
        cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT,
        VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_HOST_WRITE_BIT,
        VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
        VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_UNIFORM_READ_BIT |
            VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT);
}

void barrier_compute_to_compute(VkCommandBuffer cmd) {
    memory_barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                   VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                   VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
}

void barrier_transfer_to_compute(VkCommandBuffer cmd) {
    memory_barrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                   VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                   VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
}

void barrier_compute_to_transfer_and_host(VkCommandBuffer cmd) {
    memory_barrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                   VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_HOST_BIT,
                   VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_HOST_READ_BIT);
}

}  // namespace simffd::vk::detail
