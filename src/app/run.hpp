// One `simffd run`: burn simulation → deformer (Vulkan or CPU) → renderer, frame by frame,
// with the outputs of DIR (frames/, meshes/, summary.json, contact_sheet.png, animation.glb,
// animation.mp4, per_frame.csv, plots.gp, plots.png), built aside and swapped in whole
// (output_dir.hpp).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <simffd/deformer.hpp>

#include "scene.hpp"
#include "stage_errors.hpp"

namespace simffd::app {

struct FrameRecord {
    int frame = 0;
    double time = 0;            // simulated seconds at the end of the frame
    float tip_angle_deg = 0;    // match: angle of the free end's axis to its rest direction,
                                //   > 0 toward +z; sheet: 0
    float tip_lift = 0;         // match: free-end centre, sheet: max corner, rise in z
    float max_lift = 0;         // max over vertices of z − z_rest
    float max_displacement = 0; // max over vertices of |p − p_rest| / rest bbox diagonal
    float mean_displacement = 0;// mean of the same
    float max_stretch = 1;      // worst spring L/L0 after relaxation
    std::size_t inverted_tets = 0;
    float max_temperature = 0, burning_fraction = 0, charred_fraction = 0;
    // Largest move of a lattice vertex since the previous frame (frame 0: since rest),
    // relative to the rest lattice's bbox diagonal (issue 13: how fast the lattice moves).
    float lattice_change = 0;
    float max_risk = 0;         // metal: the largest cell moment / yield moment (else 0)
    float mean_lift = 0;        // mean over vertices of z − z_rest (< 0: the object sagged)
};

struct RunResult {
    int exit_code = 0;          // 0 ok, 3 verification failed
    nlohmann::json summary;
    std::vector<FrameRecord> frames;
    StageErrors verify;
    std::string device;
};

struct RunHooks {
    std::function<void(int done, int total)> progress;  // after every frame
    bool quiet = false;                                  // no summary on stderr
};

// Runs the scene and writes its outputs under scene.run.out as one set: built in a staging
// directory beside it and swapped in when complete. Throws simffd::Error (or
// simffd::vk::VulkanError) on failure, or when another run holds DIR's lock; then DIR
// holds the earlier set, untouched.
RunResult run_scene(const Scene& scene, const RunHooks& hooks = {});

// The mesh of a scene: the built-in one or the file (normalised if asked).
Mesh scene_mesh(const Scene& scene);

}  // namespace simffd::app
