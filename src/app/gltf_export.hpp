// DIR/animation.glb: the whole run as one glTF 2.0 binary (issue 15.2), built as a
// tinygltf model. One mesh, one primitive:
//   base       POSITION = rest pose, NORMAL = rest normals, COLOR_0 = the first stored
//              frame's colour (RGBA8 normalized; alpha = 1 − burnt, material alphaMode MASK
//              with cutoff 0.5, so burnt-away regions are holes whose edge follows the
//              interpolated 0.5 iso-line, like the renderer's);
//   target k   POSITION delta (float VEC3) and COLOR_0 delta (signed byte normalized VEC4)
//              of stored frame k; no NORMAL in the targets (viewers recompute lighting
//              from the base normals — an accepted shading error for a large memory saving);
//   animation  one channel on the node's "weights", STEP interpolation, keyframe k at
//              time frame_k / fps with weight 1 on target k and 0 elsewhere.
// Blender's importer makes one shape key per target ("frame_NNNN", extras.targetNames) and
// plays the weights; it ignores colour targets and shows the first stored frame's colours.
// three.js's GLTFLoader also reads the colour targets (morphColors; not tested here).
//
// Memory bound: 16 bytes per vertex per stored frame (12 position + 4 colour), held once
// (the file's buffer is filled as frames arrive and written as it is: tinygltf serializes
// the JSON, the GLB container is written here because tinygltf's binary writer copies the
// buffer), plus ~80 bytes per vertex and 8 per index for the base while writing.
// Frames are stored every `stride` frames (always the last), stride chosen so that the
// targets fit `budget_bytes` (default 512 MiB: all frames of a 20k-vertex run up to ~1600
// frames; ~33 frames of a 1M-vertex run) and number at most kMaxTargets (1000; the weight
// animation holds targets² floats). summary.json's outputs["animation.glb"] says what was
// stored (frames_stored, stride, bytes).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

namespace simffd::app {

class AnimationExport {
public:
    static constexpr std::size_t kDefaultBudget = std::size_t(512) << 20;
    static constexpr std::size_t kMaxTargets = 1000;

    AnimationExport(std::span<const glm::vec3> rest_positions, std::span<const glm::vec3> rest_normals,
                    std::span<const std::uint32_t> indices, int frames, double fps = 24.0,
                    std::size_t budget_bytes = kDefaultBudget);

    // Whether frame f is stored (call add_frame only for those).
    bool wants(int frame) const;
    // colors: RGBA8 per vertex (R in the low byte); burnt in 0..1 (empty: none).
    void add_frame(int frame, std::span<const glm::vec3> positions, std::span<const std::uint32_t> colors,
                   std::span<const float> burnt);
    // Writes the .glb (throws simffd::Error naming the path, with the system's reason).
    // Once: the stored frames move into the file's buffer.
    void write(const std::string& path);

    int stride() const { return stride_; }
    std::size_t stored_frames() const { return frames_.size(); }
    std::size_t bytes() const { return buffer_bytes(); }
    nlohmann::json info() const;  // {file, frames_stored, stride, fps, bytes, targets}

private:
    std::size_t buffer_bytes() const;
    std::size_t nv_;
    int total_frames_, stride_;
    double fps_;
    std::vector<float> rest_;            // 3 per vertex
    std::vector<float> rest_normals_;    // 3 per vertex
    std::vector<std::uint32_t> indices_;
    std::vector<std::uint8_t> base_color_;  // 4 per vertex
    std::vector<int> frames_;               // the stored frames, in order
    std::vector<std::size_t> offsets_;      // of each stored frame's target in bin_
    std::vector<unsigned char> bin_;        // per stored frame: 3·nv float deltas, 4·nv int8
};

// Triangles with all three vertices burnt away (≥ 0.5) are left out of exported meshes
// (OBJ per frame); the vertex list stays whole so frames correspond vertex by vertex.
std::vector<std::uint32_t> kept_triangles(std::span<const std::uint32_t> indices, std::span<const float> burnt);

// RGBA8 of a colour pair as a viewer should show it: albedo + emission (clamped), alpha
// 1 − burnt.
std::uint32_t export_color(std::uint32_t albedo, std::uint32_t emission, float burnt);

}  // namespace simffd::app
