// Vulkan benchmarks: the VulkanDeformer's apply stage, a whole step of both models, each
// stage separately, and the device roofline (a trivial vec4 copy compute shader of the bytes
// the apply stage moves). Times are GPU times from timestamp queries (UseManualTime); the
// label names the device. On lavapipe (llvmpipe) the "device" is a CPU driver: its numbers
// are CPU-driver numbers, never GPU speed.
//   build/bench/simffd_bench --benchmark_filter=vulkan\|vk_copy
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>

#include <simffd/vulkan.hpp>

#include "bench_common.hpp"
#include "vk_copy_spv.h"

namespace {

using namespace simffd;
using namespace simffd::bench;

// One headless context for the whole run (nullptr and a reason when there is none).
std::shared_ptr<vk::Context> context(std::string* why = nullptr) {
    static std::string reason;
    static const std::shared_ptr<vk::Context> ctx = []() -> std::shared_ptr<vk::Context> {
        try {
            return vk::Context::create_headless();
        } catch (const std::exception& e) {
            reason = e.what();
            return nullptr;
        }
    }();
    if (why) *why = reason;
    return ctx;
}

bool is_cpu_driver(const vk::Context& ctx) {
    return ctx.properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU ||
           ctx.device_name().find("llvmpipe") != std::string::npos;
}

std::string device_label(const vk::Context& ctx, std::size_t vertices) {
    std::string label = "device=\"" + ctx.device_name() + "\"";
    if (is_cpu_driver(ctx)) {
        const char* lp = std::getenv("LP_NUM_THREADS");
        label += " lavapipe (CPU driver) lp_threads=" +
                 (lp ? std::string(lp) : std::to_string(std::thread::hardware_concurrency()));
    }
    return label + " vertices=" + std::to_string(vertices);
}

bool require_device(benchmark::State& state) {
    std::string why;
    if (context(&why)) return true;
    state.SkipWithError(("no Vulkan device: " + why).c_str());
    return false;
}

// What one benchmark times out of VulkanDeformer::timings().
enum class Timed { apply, step, average, deform, relax };

double pick(const vk::StageTimings& t, Timed what) {
    switch (what) {
    case Timed::apply: return t.apply_ms;
    case Timed::average: return t.average_ms;
    case Timed::deform: return t.deform_ms;
    case Timed::relax: return t.relax_ms;
    case Timed::step: break;
    }
    return t.total_ms;
}

// Every Vulkan deformer benchmark: one step per iteration from rest (reset() waits for the
// device, outside the timed GPU span), timed by the step's own timestamp queries.
template <Model M, Timed What>
void deformer_vulkan(benchmark::State& state) {
    if (!require_device(state)) return;
    auto ctx = context();
    const Mesh& mesh = M == Model::match ? matchstick(state.range(0)) : sheet(state.range(0));
    const DeformerSettings settings = settings_for(M, 0);
    vk::VulkanDeformer deformer(ctx, mesh.view(), settings);
    const auto fields = burn_front_fields(mesh);
    deformer.step(fields.view(), kStepDt);  // warm-up: pipelines, first-touch of buffers
    if (ctx->timestamp_valid_bits() == 0) {
        state.SkipWithError("the queue has no timestamps");
        return;
    }
    for (auto _ : state) {
        deformer.reset();
        deformer.step(fields.view(), kStepDt);
        state.SetIterationTime(pick(deformer.timings(), What) / 1e3);
    }
    const Binding& b = deformer.binding();
    const std::size_t n = mesh.positions.size();
    double bytes = 0;
    switch (What) {
    case Timed::apply: bytes = apply_bytes(n); break;
    case Timed::step: bytes = step_bytes(b, n, settings.relax.iterations); break;
    case Timed::average: bytes = average_bytes(b, n); break;
    case Timed::deform: bytes = deform_bytes(b); break;
    case Timed::relax: bytes = relax_bytes(b, settings.relax.iterations); break;
    }
    state.SetLabel(device_label(*ctx, n));
    set_counters(state, double(n), bytes);
    // The dispatch shape, from the dispatch parameters: invocations dispatched in all and
    // the most mesh elements one invocation loops over (issue 12: <= 1024, and >= V/16
    // invocations for the averaging).
    const vk::VulkanDeformer::DispatchShapes d = deformer.dispatch_shapes();
    vk::VulkanDeformer::DispatchShape shape;
    switch (What) {
    case Timed::apply: shape = d.apply; break;
    case Timed::average: shape = d.average; break;
    case Timed::deform: shape = d.deform; break;
    case Timed::relax: shape = d.relax; break;
    case Timed::step:
        for (const auto& s : {d.average, d.deform, d.relax, d.apply}) {
            shape.invocations += s.invocations;
            shape.serial_max = std::max(shape.serial_max, s.serial_max);
            shape.dispatches += s.dispatches;
        }
        break;
    }
    state.counters["invocations"] = double(shape.invocations);
    state.counters["serial_max"] = double(shape.serial_max);
    state.counters["dispatches"] = double(shape.dispatches);
}

// ---- roofline/vk_copy/<bytes>: dst[i] = src[i] over vec4s, bytes/2 read and bytes/2 written.
struct CopyKernel {
    VkDevice device = VK_NULL_HANDLE;
    VkBuffer buffers[2] = {};
    VkDeviceMemory memory[2] = {};
    VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
    VkPipelineLayout pipeline_layout = VK_NULL_HANDLE;
    VkShaderModule module = VK_NULL_HANDLE;
    VkPipeline pipeline = VK_NULL_HANDLE;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    VkDescriptorSet set = VK_NULL_HANDLE;
    VkQueryPool queries = VK_NULL_HANDLE;

    static void check(VkResult r, const char* what) {
        if (r != VK_SUCCESS) throw vk::VulkanError(what, r);
    }

    CopyKernel(vk::Context& ctx, VkDeviceSize bytes) : device(ctx.device()) {
        for (int i = 0; i < 2; ++i) {
            VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
            info.size = bytes;
            info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
            check(vkCreateBuffer(device, &info, nullptr, &buffers[i]), "vkCreateBuffer");
            VkMemoryRequirements req;
            vkGetBufferMemoryRequirements(device, buffers[i], &req);
            VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
            alloc.allocationSize = req.size;
            alloc.memoryTypeIndex = ctx.find_memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
            check(vkAllocateMemory(device, &alloc, nullptr, &memory[i]), "vkAllocateMemory");
            check(vkBindBufferMemory(device, buffers[i], memory[i], 0), "vkBindBufferMemory");
        }
        VkDescriptorSetLayoutBinding bindings[2] = {};
        for (std::uint32_t i = 0; i < 2; ++i) {
            bindings[i].binding = i;
            bindings[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
            bindings[i].descriptorCount = 1;
            bindings[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
        }
        VkDescriptorSetLayoutCreateInfo set_info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
        set_info.bindingCount = 2;
        set_info.pBindings = bindings;
        check(vkCreateDescriptorSetLayout(device, &set_info, nullptr, &set_layout), "vkCreateDescriptorSetLayout");
        VkPushConstantRange push{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(std::uint32_t)};
        VkPipelineLayoutCreateInfo layout_info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
        layout_info.setLayoutCount = 1;
        layout_info.pSetLayouts = &set_layout;
        layout_info.pushConstantRangeCount = 1;
        layout_info.pPushConstantRanges = &push;
        check(vkCreatePipelineLayout(device, &layout_info, nullptr, &pipeline_layout), "vkCreatePipelineLayout");
        VkShaderModuleCreateInfo module_info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
        module_info.codeSize = sizeof(simffd_spv_vk_copy);
        module_info.pCode = simffd_spv_vk_copy;
        check(vkCreateShaderModule(device, &module_info, nullptr, &module), "vkCreateShaderModule");
        VkComputePipelineCreateInfo pipe{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
        pipe.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
        pipe.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
        pipe.stage.module = module;
        pipe.stage.pName = "main";
        pipe.layout = pipeline_layout;
        check(vkCreateComputePipelines(device, VK_NULL_HANDLE, 1, &pipe, nullptr, &pipeline), "vkCreateComputePipelines");
        VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 2};
        VkDescriptorPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
        pool_info.maxSets = 1;
        pool_info.poolSizeCount = 1;
        pool_info.pPoolSizes = &size;
        check(vkCreateDescriptorPool(device, &pool_info, nullptr, &pool), "vkCreateDescriptorPool");
        VkDescriptorSetAllocateInfo set_alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
        set_alloc.descriptorPool = pool;
        set_alloc.descriptorSetCount = 1;
        set_alloc.pSetLayouts = &set_layout;
        check(vkAllocateDescriptorSets(device, &set_alloc, &set), "vkAllocateDescriptorSets");
        VkDescriptorBufferInfo infos[2] = {{buffers[0], 0, bytes}, {buffers[1], 0, bytes}};
        VkWriteDescriptorSet writes[2] = {};
        for (std::uint32_t i = 0; i < 2; ++i) {
            writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
            writes[i].dstSet = set;
            writes[i].dstBinding = i;
            writes[i].descriptorCount = 1;
            writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
            writes[i].pBufferInfo = &infos[i];
        }
        vkUpdateDescriptorSets(device, 2, writes, 0, nullptr);
        VkQueryPoolCreateInfo query_info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
        query_info.queryType = VK_QUERY_TYPE_TIMESTAMP;
        query_info.queryCount = 2;
        check(vkCreateQueryPool(device, &query_info, nullptr, &queries), "vkCreateQueryPool");
    }
    ~CopyKernel() {
        vkDestroyQueryPool(device, queries, nullptr);
        vkDestroyDescriptorPool(device, pool, nullptr);
        vkDestroyPipeline(device, pipeline, nullptr);
        vkDestroyShaderModule(device, module, nullptr);
        vkDestroyPipelineLayout(device, pipeline_layout, nullptr);
        vkDestroyDescriptorSetLayout(device, set_layout, nullptr);
        for (int i = 0; i < 2; ++i) {
            vkDestroyBuffer(device, buffers[i], nullptr);
            vkFreeMemory(device, memory[i], nullptr);
        }
    }
    CopyKernel(const CopyKernel&) = delete;
    CopyKernel& operator=(const CopyKernel&) = delete;
};

void roofline_vk_copy(benchmark::State& state) {
    if (!require_device(state)) return;
    auto ctx = context();
    if (ctx->timestamp_valid_bits() == 0) {
        state.SkipWithError("the queue has no timestamps");
        return;
    }
    const VkDeviceSize bytes = VkDeviceSize(state.range(0));
    const VkDeviceSize half = (bytes / 2 + 15) & ~VkDeviceSize(15);
    const std::uint32_t count = std::uint32_t(half / 16);
    const std::uint32_t groups = (count + 63) / 64;
    const std::uint32_t max_x = ctx->properties().limits.maxComputeWorkGroupCount[0];
    const std::uint32_t gx = std::min(groups, max_x), gy = (groups + gx - 1) / gx;
    CopyKernel k(*ctx, half);
    ctx->submit_and_wait([&](VkCommandBuffer cmd) {  // first touch of both buffers
        vkCmdFillBuffer(cmd, k.buffers[0], 0, VK_WHOLE_SIZE, 0x3f800000u);
        vkCmdFillBuffer(cmd, k.buffers[1], 0, VK_WHOLE_SIZE, 0);
    });
    const std::uint32_t bits = ctx->timestamp_valid_bits();
    const std::uint64_t mask = bits >= 64 ? ~std::uint64_t(0) : (std::uint64_t(1) << bits) - 1;
    const double ms_per_tick = double(ctx->properties().limits.timestampPeriod) * 1e-6;
    for (auto _ : state) {
        ctx->submit_and_wait([&](VkCommandBuffer cmd) {
            VkMemoryBarrier barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
            barrier.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_SHADER_WRITE_BIT;
            barrier.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
            vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                                 VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &barrier, 0, nullptr, 0, nullptr);
            vkCmdResetQueryPool(cmd, k.queries, 0, 2);
            vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, k.queries, 0);
            vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, k.pipeline);
            vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, k.pipeline_layout, 0, 1, &k.set, 0, nullptr);
            vkCmdPushConstants(cmd, k.pipeline_layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof count, &count);
            vkCmdDispatch(cmd, gx, gy, 1);
            vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, k.queries, 1);
        });
        std::uint64_t ticks[2] = {};
        CopyKernel::check(vkGetQueryPoolResults(k.device, k.queries, 0, 2, sizeof ticks, ticks, sizeof(std::uint64_t),
                                                VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
                          "vkGetQueryPoolResults");
        state.SetIterationTime(double((ticks[1] - ticks[0]) & mask) * ms_per_tick / 1e3);
    }
    state.SetLabel(device_label(*ctx, std::size_t(double(bytes) / kApplyBytesPerVertex)));
    set_counters(state, double(bytes) / kApplyBytesPerVertex, double(2 * half));
}

void vulkan_args(benchmark::internal::Benchmark* b) {
    for (long v : kVertexCounts) b->Arg(v);
    b->Unit(benchmark::kMillisecond)->UseManualTime();
}

// A stage is a small part of the step each iteration runs: a fixed iteration count keeps
// the wall time bounded (min_time counts manual, i.e. stage, time).
void vulkan_stage_args(benchmark::internal::Benchmark* b) {
    for (long v : {100000L, 1000000L}) b->Arg(v);
    b->Unit(benchmark::kMillisecond)->UseManualTime()->Iterations(5);
}

BENCHMARK(deformer_vulkan<Model::match, Timed::apply>)->Name("apply/vulkan")->Apply(vulkan_args);
BENCHMARK(deformer_vulkan<Model::match, Timed::step>)->Name("step_match/vulkan")->Apply(vulkan_args);
BENCHMARK(deformer_vulkan<Model::sheet, Timed::step>)->Name("step_sheet/vulkan")->Apply(vulkan_args);
BENCHMARK(deformer_vulkan<Model::match, Timed::average>)->Name("stage/vulkan/match.average")->Apply(vulkan_stage_args);
BENCHMARK(deformer_vulkan<Model::match, Timed::deform>)->Name("stage/vulkan/match.deform")->Apply(vulkan_stage_args);
BENCHMARK(deformer_vulkan<Model::match, Timed::relax>)->Name("stage/vulkan/match.relax")->Apply(vulkan_stage_args);
BENCHMARK(deformer_vulkan<Model::match, Timed::apply>)->Name("stage/vulkan/match.apply")->Apply(vulkan_stage_args);
BENCHMARK(deformer_vulkan<Model::sheet, Timed::average>)->Name("stage/vulkan/sheet.average")->Apply(vulkan_stage_args);
BENCHMARK(deformer_vulkan<Model::sheet, Timed::deform>)->Name("stage/vulkan/sheet.deform")->Apply(vulkan_stage_args);
BENCHMARK(deformer_vulkan<Model::sheet, Timed::relax>)->Name("stage/vulkan/sheet.relax")->Apply(vulkan_stage_args);
BENCHMARK(deformer_vulkan<Model::sheet, Timed::apply>)->Name("stage/vulkan/sheet.apply")->Apply(vulkan_stage_args);

const bool kVkRooflinesRegistered = [] {
    for (long v : kVertexCounts)
        benchmark::RegisterBenchmark("roofline/vk_copy", roofline_vk_copy)
            ->Arg(long(apply_bytes(matchstick(v).positions.size())))
            ->Unit(benchmark::kMillisecond)
            ->UseManualTime();
    return true;
}();

}  // namespace
