// A scene: everything one `simffd run` uses, with a JSON form that round-trips
// (schema: src/app/README.md).
#pragma once

#include <cstdint>
#include <string>

#include <glm/glm.hpp>
#include <nlohmann/json_fwd.hpp>

#include <burn/burn.hpp>
#include <simffd/deformer.hpp>

namespace simffd::app {

struct MeshSource {
    std::string file;                   // empty: the built-in mesh of the model
    std::size_t target_vertices = 20000;  // built-in meshes only
    // Files only: scale uniformly so the longest extent is the built-in model's (match 5,
    // sheet 8 units) and move the bounding-box centre to the built-in's, so the burn
    // parameters (in cm) fit any file.
    bool normalize = true;
};

struct IgnitionSettings {
    bool auto_point = true;             // match head / sheet corner (burn.hpp)
    burn::Ignition ignition;            // .point is used when auto_point is false
};

// A fixed camera fitted once to a sphere around the rest bounding box.
struct CameraSettings {
    float azimuth_deg = -90.0f;         // direction from the centre to the eye, about +z;
    float elevation_deg = 12.0f;        //   −90° azimuth looks along +y
    float fov_deg = 35.0f;              // vertical field of view
    float margin = 1.6f;                // sphere radius = margin × half the bbox diagonal
    glm::vec3 target_offset{0.0f};      // look-at point = bbox centre + offset × radius
};

struct RunSettings {
    int frames = 72;
    float dt = 0.25f;                   // simulated seconds per frame
    int substeps = 1;                   // burn + deform steps per frame
    int width = 480, height = 320;
    std::uint32_t seed = 0;             // fuel variation; the sheet's random fold axes
    std::string backend = "vulkan";     // vulkan | cpu
    bool verify = false;                // CPU reference alongside the Vulkan backend
    float verify_tolerance = 1e-3f;     // max relative GPU−CPU error per stage
    bool export_meshes = false;         // DIR/meshes/frame_NNNN.obj
    bool render = true;                 // DIR/frames/*.png and the contact sheet
    std::string out = "out";
    int contact_columns = 4;
    int contact_frames = 12;            // frames shown in contact_sheet.png
};

struct Scene {
    std::string name = "match";
    Model model = Model::match;
    MeshSource mesh;
    DeformerSettings deformer;
    burn::BurnParams burn;
    IgnitionSettings ignition;
    CameraSettings camera;
    RunSettings run;
    // Model::highlight: the field shown (height | curvature | a file, highlight_field.hpp);
    // its low/high are set from the field's range when the run starts.
    std::string field = "height";
};

// The built-in scenes: "match", "sheet", "highlight". Throws simffd::Error for another name.
Scene builtin_scene(const std::string& name);

// JSON both ways. from_json starts from the built-in scene of the given "model" (or
// "match") so a file may give only what it changes; unknown keys and wrong types throw
// simffd::Error naming the key path.
nlohmann::json scene_to_json(const Scene& scene);
Scene scene_from_json(const nlohmann::json& json);
Scene load_scene_file(const std::string& path);

// Throws simffd::Error for a value out of range (also checks deformer and burn settings).
void validate_scene(const Scene& scene);

}  // namespace simffd::app
