// A small headless renderer linking simffd — the example of drawing what the Vulkan
// deformer writes, on the same device, with no CPU copy:
//
//   Renderer r(context, w, h, indices, vertex_count);
//   deformer.set_output(r.vertex_target());     // apply stage writes r's vertex buffer
//   r.render([&](VkCommandBuffer cmd) { deformer.record(cmd, dt); }, image);
//
// render() records the caller's commands, then the barrier vulkan.hpp asks for (compute
// shader write → vertex attribute read), an offscreen pass (colour + depth, no swapchain)
// and a copy of the colour image to a host buffer; one submission.
// The vertex buffer is interleaved {position, normal} (24 bytes), VERTEX|STORAGE usage, in
// host-visible memory, so a CPU backend can write it and the app can read the deformed
// positions back for the burn coupling. Two more per-vertex buffers hold the colours and
// how burnt away each vertex is (holes).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>

#include <glm/glm.hpp>
#include <vulkan/vulkan.h>

#include <simffd/vulkan.hpp>

#include "image.hpp"

namespace simffd::app {

struct Camera {
    glm::mat4 view_proj{1.0f};
    glm::vec3 eye{0.0f};
    glm::vec3 light_dir{0.0f, 0.0f, 1.0f};  // towards the light, unit
};

// A camera at distance d = r / sin(fov/2) from `target` in direction (azimuth, elevation),
// so a sphere of radius r fits the smaller field of view.
Camera look_at_sphere(glm::vec3 target, float radius, float azimuth_deg, float elevation_deg,
                      float fov_deg, float aspect);

// Per-vertex colour: albedo and emission, RGBA8 each (R in the low byte).
struct VertexColor {
    std::uint32_t albedo = 0xffffffffu;
    std::uint32_t emission = 0xff000000u;
};
static_assert(sizeof(VertexColor) == 8);

class Renderer {
public:
    Renderer(std::shared_ptr<simffd::vk::Context> context, int width, int height,
             std::span<const std::uint32_t> indices, std::size_t vertex_count);
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;

    // Where VulkanDeformer::set_output should write: stride 24, position at 0, normal at 12.
    simffd::vk::VertexBufferTarget vertex_target() const;
    // The mapped vertex buffer: vertex_count × {px,py,pz,nx,ny,nz}. Valid between renders.
    std::span<float> vertices();
    std::span<VertexColor> colors();
    // Per vertex, 0 intact … 1 burnt away (all 0 initially). Fragments where the
    // interpolated value is ≥ 0.5 are discarded, so a hole's edge follows the 0.5 iso-line
    // across triangles; just inside it (0.3 … 0.5) the surface glows like a burning rim.
    std::span<float> burnt();

    void set_camera(const Camera& camera) { camera_ = camera; }
    // Records `before` (may be empty), the compute→vertex barrier, the draw and the
    // readback copy; submits, waits, and fills `out`.
    void render(const std::function<void(VkCommandBuffer)>& before, Image& out);

    int width() const { return width_; }
    int height() const { return height_; }

    struct Impl;

private:
    std::shared_ptr<simffd::vk::Context> context_;
    int width_, height_;
    Camera camera_;
    std::unique_ptr<Impl> impl_;
};

}  // namespace simffd::app
