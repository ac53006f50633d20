#include "gltf_export.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>

#include <simffd/error.hpp>

namespace simffd::app {

std::uint32_t export_color(std::uint32_t albedo, std::uint32_t emission, float burnt) {
    std::uint32_t out = 0;
    for (int c = 0; c < 3; ++c) {
        unsigned v = ((albedo >> (8 * c)) & 0xffu) + ((emission >> (8 * c)) & 0xffu);
        out |= std::min(v, 255u) << (8 * c);
    }
    const float a = 1.0f - std::clamp(burnt, 0.0f, 1.0f);
    return out | (std::uint32_t(std::lround(a * 255.0f)) << 24);
}

std::vector<std::uint32_t> kept_triangles(std::span<const std::uint32_t> indices, std::span<const float> burnt) {
    std::vector<std::uint32_t> kept;
    kept.reserve(indices.size());
    for (std::size_t t = 0; t + 2 < indices.size(); t += 3) {
        const std::uint32_t a = indices[t], b = indices[t + 1], c = indices[t + 2];
        if (burnt[a] >= 0.5f && burnt[b] >= 0.5f && burnt[c] >= 0.5f) continue;
        kept.insert(kept.end(), {a, b, c});
    }
    return kept;
}

AnimationExport::AnimationExport(std::span<const glm::vec3> rest, std::span<const glm::vec3> normals,
                                 std::span<const std::uint32_t> indices, int frames, double fps,
                                 std::size_t budget)
    : nv_(rest.size()), total_frames_(std::max(frames, 1)), fps_(fps), indices_(indices.begin(), indices.end()) {
    const std::size_t per_frame = std::max<std::size_t>(16 * nv_, 1);
    // At most kMaxTargets targets: the weight animation has targets² floats, and viewers
    // slow down with thousands of shape keys.
    const std::size_t fit = std::clamp<std::size_t>(budget / per_frame, 2, kMaxTargets - 1);
    stride_ = std::max(1, int((std::size_t(total_frames_) + fit - 1) / fit));
    std::size_t stored = std::size_t((total_frames_ - 1) / stride_ + 1);
    if ((total_frames_ - 1) % stride_) ++stored;  // the last frame too
    rest_.resize(3 * nv_);
    rest_normals_.resize(3 * nv_);
    for (std::size_t v = 0; v < nv_; ++v)
        for (int c = 0; c < 3; ++c) {
            rest_[3 * v + c] = rest[v][c];
            rest_normals_[3 * v + c] = v < normals.size() ? normals[v][c] : 0.0f;
        }
    // The whole binary chunk, reserved once: the targets go in as frames arrive, the base
    // and the animation at write(), so the file's bytes exist only once in memory.
    bin_.reserve(stored * nv_ * 16 + nv_ * 28 + indices_.size() * 4 + stored * 4 + stored * stored * 4 + 64);
}

bool AnimationExport::wants(int f) const { return f % stride_ == 0 || f == total_frames_ - 1; }

void AnimationExport::add_frame(int frame, std::span<const glm::vec3> p, std::span<const std::uint32_t> colors,
                                std::span<const float> burnt) {
    if (p.size() != nv_ || colors.size() != nv_ || (!burnt.empty() && burnt.size() != nv_))
        throw Error("animation export: frame " + std::to_string(frame) + " has the wrong vertex count");
    auto rgba = [&](std::size_t v) {
        std::uint32_t c = colors[v];
        if (!burnt.empty()) {
            const float a = 1.0f - std::clamp(burnt[v], 0.0f, 1.0f);
            c = (c & 0x00ffffffu) | (std::uint32_t(std::lround(a * 255.0f)) << 24);
        }
        return c;
    };
    if (frames_.empty()) {
        base_color_.resize(4 * nv_);
        for (std::size_t v = 0; v < nv_; ++v) {
            const std::uint32_t c = rgba(v);
            for (int k = 0; k < 4; ++k) base_color_[4 * v + k] = std::uint8_t(c >> (8 * k));
        }
    }
    frames_.push_back(frame);
    offsets_.push_back(bin_.size());
    for (std::size_t v = 0; v < nv_; ++v)
        for (int c = 0; c < 3; ++c) {
            const float d = p[v][c] - rest_[3 * v + c];
            const auto* b = reinterpret_cast<const unsigned char*>(&d);
            bin_.insert(bin_.end(), b, b + 4);
        }
    for (std::size_t v = 0; v < nv_; ++v) {
        const std::uint32_t col = rgba(v);
        for (int k = 0; k < 4; ++k) {
            const int d = int((col >> (8 * k)) & 0xffu) - int(base_color_[4 * v + k]);
            bin_.push_back(static_cast<unsigned char>(std::int8_t(std::lround(d * 127.0 / 255.0))));
        }
    }
}

std::size_t AnimationExport::buffer_bytes() const {
    const std::size_t t = frames_.size();
    return nv_ * (12 + 12 + 4) + indices_.size() * 4 + t * nv_ * 16 + t * 4 + t * t * 4;
}

nlohmann::json AnimationExport::info() const {
    return {{"file", "animation.glb"}, {"frames_stored", frames_.size()}, {"stride", stride_},
            {"fps", fps_}, {"bytes", buffer_bytes()}, {"targets", {"POSITION", "COLOR_0"}}};
}

namespace {

void pad4(std::vector<unsigned char>& b) {
    while (b.size() % 4) b.push_back(0);
}

// A buffer view of bytes already in the buffer at `offset`; returns its index.
int view_at(tinygltf::Model& m, std::size_t offset, std::size_t bytes, int target = 0) {
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = offset;
    view.byteLength = bytes;
    if (target) view.target = target;
    m.bufferViews.push_back(view);
    return int(m.bufferViews.size() - 1);
}

// Appends bytes as a new buffer view; returns its index.
int add_view(tinygltf::Model& m, const void* data, std::size_t bytes, int target = 0) {
    auto& buf = m.buffers[0].data;
    pad4(buf);
    const std::size_t offset = buf.size();
    const auto* p = static_cast<const unsigned char*>(data);
    buf.insert(buf.end(), p, p + bytes);
    return view_at(m, offset, bytes, target);
}

int add_accessor(tinygltf::Model& m, int view, int component, int type, std::size_t count, bool normalized = false,
                 std::vector<double> min = {}, std::vector<double> max = {}) {
    tinygltf::Accessor a;
    a.bufferView = view;
    a.componentType = component;
    a.type = type;
    a.count = count;
    a.normalized = normalized;
    a.minValues = std::move(min);
    a.maxValues = std::move(max);
    m.accessors.push_back(a);
    return int(m.accessors.size() - 1);
}

void bounds3(const float* p, std::size_t n, std::vector<double>& lo, std::vector<double>& hi) {
    lo.assign(3, std::numeric_limits<double>::max());
    hi.assign(3, -std::numeric_limits<double>::max());
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], double(p[3 * i + c])), hi[c] = std::max(hi[c], double(p[3 * i + c]));
    if (n == 0) lo.assign(3, 0.0), hi.assign(3, 0.0);
}

}  // namespace

void AnimationExport::write(const std::string& path) {
    if (frames_.empty()) throw Error("animation export: no frames");
    tinygltf::Model m;
    m.asset.version = "2.0";
    m.asset.generator = "simffd";
    m.buffers.resize(1);
    m.buffers[0].data = std::move(bin_);  // the targets; the rest is appended

    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    std::vector<double> lo, hi;
    bounds3(rest_.data(), nv_, lo, hi);
    prim.attributes["POSITION"] =
        add_accessor(m, add_view(m, rest_.data(), rest_.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                     TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, nv_, false, lo, hi);
    prim.attributes["NORMAL"] =
        add_accessor(m, add_view(m, rest_normals_.data(), rest_normals_.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                     TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, nv_);
    prim.attributes["COLOR_0"] =
        add_accessor(m, add_view(m, base_color_.data(), base_color_.size(), TINYGLTF_TARGET_ARRAY_BUFFER),
                     TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_TYPE_VEC4, nv_, true);
    prim.indices = add_accessor(m, add_view(m, indices_.data(), indices_.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                                TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, indices_.size());
    prim.material = 0;

    const std::size_t t = frames_.size();
    tinygltf::Value::Array names;
    for (std::size_t k = 0; k < t; ++k) {
        std::vector<float> d(3 * nv_);
        std::memcpy(d.data(), m.buffers[0].data.data() + offsets_[k], d.size() * 4);
        bounds3(d.data(), nv_, lo, hi);
        std::map<std::string, int> target;
        target["POSITION"] = add_accessor(m, view_at(m, offsets_[k], 3 * nv_ * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                                          TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, nv_, false, lo, hi);
        target["COLOR_0"] = add_accessor(m, view_at(m, offsets_[k] + 3 * nv_ * 4, 4 * nv_, TINYGLTF_TARGET_ARRAY_BUFFER),
                                         TINYGLTF_COMPONENT_TYPE_BYTE, TINYGLTF_TYPE_VEC4, nv_, true);
        prim.targets.push_back(std::move(target));
        char name[32];
        std::snprintf(name, sizeof name, "frame_%04d", frames_[k]);
        names.emplace_back(std::string(name));
    }

    tinygltf::Mesh mesh;
    mesh.name = "simffd";
    mesh.primitives.push_back(std::move(prim));
    mesh.weights.assign(t, 0.0);
    mesh.weights[0] = 1.0;
    tinygltf::Value::Object extras;
    extras["targetNames"] = tinygltf::Value(names);
    mesh.extras = tinygltf::Value(extras);
    m.meshes.push_back(std::move(mesh));

    tinygltf::Material mat;
    mat.name = "burn";
    mat.alphaMode = "MASK";
    mat.alphaCutoff = 0.5;
    mat.doubleSided = true;
    mat.pbrMetallicRoughness.metallicFactor = 0.0;
    mat.pbrMetallicRoughness.roughnessFactor = 0.9;
    m.materials.push_back(mat);

    tinygltf::Node node;
    node.name = "simffd";
    node.mesh = 0;
    m.nodes.push_back(node);
    tinygltf::Scene scene;
    scene.nodes.push_back(0);
    m.scenes.push_back(scene);
    m.defaultScene = 0;

    // The weight animation: keyframe k shows target k alone.
    std::vector<float> times(t), weights(t * t, 0.0f);
    for (std::size_t k = 0; k < t; ++k) times[k] = float(frames_[k] / fps_), weights[k * t + k] = 1.0f;
    const int in = add_accessor(m, add_view(m, times.data(), times.size() * 4), TINYGLTF_COMPONENT_TYPE_FLOAT,
                                TINYGLTF_TYPE_SCALAR, t, false, {times.front()}, {times.back()});
    const int out = add_accessor(m, add_view(m, weights.data(), weights.size() * 4), TINYGLTF_COMPONENT_TYPE_FLOAT,
                                 TINYGLTF_TYPE_SCALAR, t * t);
    tinygltf::Animation anim;
    anim.name = "burn";
    tinygltf::AnimationSampler sampler;
    sampler.input = in;
    sampler.output = out;
    sampler.interpolation = "STEP";
    anim.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = 0;
    channel.target_node = 0;
    channel.target_path = "weights";
    anim.channels.push_back(channel);
    m.animations.push_back(anim);
    pad4(m.buffers[0].data);

    // tinygltf serializes the model; the GLB container is written here, straight from the
    // buffer, because tinygltf's binary writer copies the whole buffer first (2× memory).
    std::vector<unsigned char> bin = std::move(m.buffers[0].data);
    m.buffers[0].data.clear();
    std::ostringstream json_text;
    tinygltf::TinyGLTF writer;
    if (!writer.WriteGltfSceneToStream(&m, json_text, false, false))
        throw Error("cannot write '" + path + "': glTF serialization failed");
    nlohmann::json doc = nlohmann::json::parse(json_text.str());
    doc["buffers"][0].erase("uri");
    doc["buffers"][0]["byteLength"] = bin.size();
    std::string content = doc.dump();
    while (content.size() % 4) content.push_back(' ');
    while (bin.size() % 4) bin.push_back(0);
    const std::uint64_t total = 12 + 8 + content.size() + 8 + bin.size();
    if (total > 0xffffffffull) throw Error("cannot write '" + path + "': larger than a .glb can be (4 GiB)");
    auto u32 = [](std::ostream& o, std::uint32_t v) {
        const unsigned char b[4] = {std::uint8_t(v), std::uint8_t(v >> 8), std::uint8_t(v >> 16), std::uint8_t(v >> 24)};
        o.write(reinterpret_cast<const char*>(b), 4);
    };

    errno = 0;
    std::ofstream file(path, std::ios::binary | std::ios::trunc);
    if (!file) throw Error("cannot write '" + path + "': " + std::strerror(errno ? errno : EIO));
    u32(file, 0x46546C67u);  // "glTF"
    u32(file, 2);
    u32(file, std::uint32_t(total));
    u32(file, std::uint32_t(content.size()));
    u32(file, 0x4E4F534Au);  // "JSON"
    file.write(content.data(), std::streamsize(content.size()));
    u32(file, std::uint32_t(bin.size()));
    u32(file, 0x004E4942u);  // "BIN"
    file.write(reinterpret_cast<const char*>(bin.data()), std::streamsize(bin.size()));
    file.flush();
    if (!file) throw Error("cannot write '" + path + "': " + std::strerror(errno ? errno : EIO));
}

}  // namespace simffd::app
