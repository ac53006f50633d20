// The deformer's inputs and outputs: fields (uploaded or the caller's buffers), the output
// target, read_stages, stats (non-blocking), timings and the counters.
#include <algorithm>
#include <cstring>
#include <string>

#include <simffd/models.hpp>

#include "check.hpp"
#include "deformer_impl.hpp"

namespace simffd::vk {

MeshView VulkanDeformer::Impl::counts_view() const {
    MeshView m;
    m.vertex_count = vertex_count;
    m.index_count = 3 * triangle_count;
    return m;
}

void VulkanDeformer::Impl::read_timings(bool wait) {
    if (!timestamps.get() || !timings_pending) return;
    std::array<std::uint64_t, kTimestampCount> ticks{};
    // Without waiting, a step still in flight answers VK_NOT_READY: keep the last timings.
    const VkResult result = vkGetQueryPoolResults(
        device, timestamps.get(), 0, kTimestampCount, sizeof ticks, ticks.data(),
        sizeof(std::uint64_t), VK_QUERY_RESULT_64_BIT | (wait ? VK_QUERY_RESULT_WAIT_BIT : 0));
    if (result == VK_NOT_READY) return;
    detail::check(result, "vkGetQueryPoolResults");
    timings_pending = false;
    const std::uint32_t bits = ctx->timestamp_valid_bits();
    const std::uint64_t mask = bits >= 64 ? ~std::uint64_t(0) : (std::uint64_t(1) << bits) - 1;
    const double ms_per_tick = double(ctx->properties().limits.timestampPeriod) * 1e-6;
    auto ms = [&](int a, int b) { return double((ticks[b] - ticks[a]) & mask) * ms_per_tick; };
    last_timings = {ms(0, 1), ms(1, 2), ms(2, 3), ms(3, 4), ms(0, 4)};
}

void VulkanDeformer::set_output(const VertexBufferTarget& t) {
    const std::string where = "VulkanDeformer::set_output: ";
    if (!t.buffer) throw Error(where + "buffer is VK_NULL_HANDLE");
    if (t.stride < 12 || t.stride % 4)
        throw Error(where + "stride " + std::to_string(t.stride) +
                    " must be >= 12 and a multiple of 4");
    if (t.offset % 4 || t.position_offset % 4 || t.normal_offset % 4)
        throw Error(where + "offset, position_offset and normal_offset must be multiples of 4");
    if (t.position_offset + 12 > t.stride)
        throw Error(where + "position_offset " + std::to_string(t.position_offset) +
                    " + 12 bytes exceeds the stride " + std::to_string(t.stride));
    if (t.write_normals) {
        if (t.normal_offset + 12 > t.stride)
            throw Error(where + "normal_offset " + std::to_string(t.normal_offset) +
                        " + 12 bytes exceeds the stride " + std::to_string(t.stride));
        if (t.normal_offset < t.position_offset + 12 && t.position_offset < t.normal_offset + 12)
            throw Error(where + "position (at " + std::to_string(t.position_offset) +
                        ") and normal (at " + std::to_string(t.normal_offset) + ") overlap");
    }
    const VkDeviceSize extent =
        std::max<VkDeviceSize>(t.position_offset + 12, t.write_normals ? t.normal_offset + 12 : 0);
    const VkDeviceSize needed = VkDeviceSize(impl_->vertex_count - 1) * t.stride + extent;
    if (t.size < needed)
        throw Error(where + "the buffer is too small: " + std::to_string(impl_->vertex_count) +
                    " vertices at stride " + std::to_string(t.stride) + " need " +
                    std::to_string(needed) + " bytes from the offset, size is " +
                    std::to_string(t.size));
    impl_->build_apply_sets(t);
}

void VulkanDeformer::set_device_fields(const DeviceFields& f) {
    const std::string where = "VulkanDeformer::set_device_fields: ";
    if (!f.temperature || !f.pyrolysis_rate)
        throw Error(where + "temperature and pyrolysis_rate buffers must both be given");
    if (f.temperature_offset % 4 || f.pyrolysis_rate_offset % 4)
        throw Error(where + "offsets must be multiples of 4");
    const bool per_vertex = f.domain == FieldDomain::per_vertex;
    const VkDeviceSize needed =
        (per_vertex ? impl_->vertex_count : impl_->triangle_count) * sizeof(float);
    auto check_size = [&](VkDeviceSize size, const char* name) {
        if (size != VK_WHOLE_SIZE && size < needed)
            throw Error(where + name + " holds " + std::to_string(size) + " bytes; " +
                        std::to_string(needed) + " are needed (one float per " +
                        (per_vertex ? "vertex)" : "triangle)"));
    };
    check_size(f.temperature_size, "temperature");
    check_size(f.pyrolysis_rate_size, "pyrolysis_rate");
    Impl& m = *impl_;
    const DeviceFields previous = m.device_fields;
    const bool previous_on_host = m.fields_on_host;
    const FieldDomain previous_domain = m.domain;
    m.device_fields = f;
    m.fields_on_host = false;
    m.domain = f.domain;
    try {
        m.build_average_sets();
    } catch (...) {  // keep the previous, working source
        m.device_fields = previous;
        m.fields_on_host = previous_on_host;
        m.domain = previous_domain;
        throw;
    }
    impl_->fields_ready = true;
}

void VulkanDeformer::upload_fields(const FieldsView& f) {
    validate_fields(f, impl_->counts_view());
    if (f.domain != FieldDomain::per_vertex && f.domain != FieldDomain::per_triangle)
        throw Error("VulkanDeformer::upload_fields: unknown field domain");
    char* staging = static_cast<char*>(impl_->field_staging.mapped());
    std::memcpy(staging, f.temperature, f.count * sizeof(float));
    std::memcpy(staging + impl_->pyrolysis_offset, f.pyrolysis_rate, f.count * sizeof(float));
    if (!impl_->fields_on_host || impl_->domain != f.domain) {
        impl_->fields_on_host = true;
        impl_->domain = f.domain;
        impl_->build_average_sets();
    }
    impl_->fields_ready = true;
}

void VulkanDeformer::set_lattice(std::span<const glm::vec3> deformed) {
    Impl& m = *impl_;
    const ModelDefinition& model = model_definition(m.binding.model);
    if (model.simulated)
        throw Error(std::string("VulkanDeformer::set_lattice: the ") + model.name +
                    " model makes its own lattice; only Model::lattice takes the caller's");
    validate_lattice_points(m.binding.lattice, deformed);
    const VkDeviceSize bytes = deformed.size() * sizeof(glm::vec4);
    Buffer staging(*m.ctx, bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryUse::upload);
    auto* points = static_cast<glm::vec4*>(staging.mapped());
    for (std::size_t v = 0; v < deformed.size(); ++v) points[v] = v4(deformed[v]);
    ++m.lattice_epoch;  // the inverse map's tables are stale
    m.ctx->submit_and_wait([&](VkCommandBuffer cmd) {
        detail::barrier_after_everything(cmd);
        // Stats and apply read these: the "before" and the "after relaxation" lattice alike.
        const VkBufferCopy region{0, 0, bytes};
        for (const Buffer* b : {&m.lattice_deformed, &m.relaxed[0], &m.relaxed[1]})
            vkCmdCopyBuffer(cmd, staging.handle(), b->handle(), 1, &region);
        detail::barrier_transfer_to_compute(cmd);
        m.record_apply(cmd);
        detail::barrier_compute_to_transfer_and_host(cmd);
    });
}

void VulkanDeformer::read_stages(StageData& out) {
    Impl& m = *impl_;
    const std::size_t faces = m.binding.faces.face_count();
    const std::size_t cells = m.binding.lattice.cell_count();
    const std::size_t lattice_vertices = m.binding.lattice.vertex_count();
    const VertexBufferTarget t = m.effective_target(m.target);
    const VkDeviceSize output_bytes =
        VkDeviceSize(m.vertex_count - 1) * t.stride +
        std::max<VkDeviceSize>(t.position_offset + 12, t.write_normals ? t.normal_offset + 12 : 0);
    struct Read {
        VkBuffer buffer;
        VkDeviceSize offset, bytes, at;
    };
    std::vector<Read> reads = {
        {m.face_values.handle(), 0, faces * sizeof(glm::vec4), 0},
        {m.drive.handle(), 0, cells * sizeof(glm::vec2), 0},
        {m.state.handle(), 0, cells * sizeof(glm::vec2), 0},
        {m.lattice_deformed.handle(), 0, lattice_vertices * sizeof(glm::vec4), 0},
        {m.relaxed_result().handle(), 0, lattice_vertices * sizeof(glm::vec4), 0},
        {t.buffer, t.offset, output_bytes, 0},
    };
    VkDeviceSize total = 0;
    for (Read& r : reads) {
        r.at = total;
        total += align_up(r.bytes, 16);
    }
    Buffer staging(*m.ctx, total, VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryUse::readback);
    m.ctx->submit_and_wait([&](VkCommandBuffer cmd) {
        detail::barrier_after_everything(cmd);
        for (const Read& r : reads) {
            if (!r.bytes) continue;  // no proxy faces (the lattice model)
            const VkBufferCopy region{r.offset, r.at, r.bytes};
            vkCmdCopyBuffer(cmd, r.buffer, staging.handle(), 1, &region);
        }
        VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1,
                             &to_host, 0, nullptr, 0, nullptr);
    });
    const char* base = static_cast<const char*>(staging.mapped());
    auto vec4s_to_vec3s = [&](const Read& r, std::vector<glm::vec3>& dst) {
        dst.resize(r.bytes / sizeof(glm::vec4));
        for (std::size_t i = 0; i < dst.size(); ++i)
            std::memcpy(&dst[i], base + r.at + i * sizeof(glm::vec4), 12);
    };
    // A lattice model has no faces: memcpy may not be given the empty vector's null pointer.
    auto copy_into = [&](auto& dst, std::size_t count, const Read& r) {
        dst.resize(count);
        if (r.bytes > 0) std::memcpy(dst.data(), base + r.at, r.bytes);
    };
    copy_into(out.face_values, faces, reads[0]);
    copy_into(out.drive, cells, reads[1]);
    copy_into(out.state, cells, reads[2]);
    vec4s_to_vec3s(reads[3], out.lattice_deformed);
    vec4s_to_vec3s(reads[4], out.lattice_relaxed);
    out.positions.resize(m.vertex_count);
    out.normals.resize(t.write_normals ? m.vertex_count : 0);
    const char* vertices = base + reads[5].at;
    for (std::size_t v = 0; v < m.vertex_count; ++v) {
        std::memcpy(&out.positions[v], vertices + v * t.stride + t.position_offset, 12);
        if (t.write_normals)
            std::memcpy(&out.normals[v], vertices + v * t.stride + t.normal_offset, 12);
    }
}

StepStats VulkanDeformer::stats() const {
    const Impl& m = *impl_;
    // A slot counts once its event is set, and its values only if the event is still set
    // after they were copied (a later record() did not start reusing it); of the two, the
    // one whose GPU-written record number is the newest, if newer than the last returned.
    for (std::size_t slot = 0; slot < m.stats_events.size(); ++slot) {
        if (vkGetEventStatus(m.device, m.stats_events[slot].get()) != VK_EVENT_SET) continue;
        const char* base = static_cast<const char*>(m.stats_readback.mapped()) + slot * kStatsSlotBytes;
        std::uint64_t record = 0;
        std::uint32_t words[gpu::SIMFFD_STAT_COUNT];
        std::memcpy(&record, base + kStatsRecordOffset, sizeof record);
        std::memcpy(words, base, sizeof words);
        if (vkGetEventStatus(m.device, m.stats_events[slot].get()) != VK_EVENT_SET) continue;
        if (record <= m.last_stats_record) continue;
        StepStats s;
        std::memcpy(&s.max_stretch_before, &words[gpu::SIMFFD_STAT_MAX_STRETCH_BEFORE], sizeof(float));
        std::memcpy(&s.max_stretch_after, &words[gpu::SIMFFD_STAT_MAX_STRETCH_AFTER], sizeof(float));
        s.inverted_tets = words[gpu::SIMFFD_STAT_INVERTED_TETS];
        m.last_stats = s;
        m.last_stats_record = record;
    }
    return m.last_stats;
}

const Binding& VulkanDeformer::binding() const {
    return impl_->binding;
}
StageTimings VulkanDeformer::timings() const {
    impl_->read_timings(false);
    return impl_->last_timings;
}
std::size_t VulkanDeformer::vertex_chunk_count() const {
    return impl_->vertex_chunks.size();
}
std::size_t VulkanDeformer::bin_chunk_count() const {
    return impl_->bin_chunks.size();
}

}  // namespace simffd::vk
