// A deformation model as data (issue 14): everything the binding, the CPU step and the
// Vulkan backend need to know about one model, in one definition per model, registered
// once in models.cpp. The definitions themselves sit beside their formulas (match.cpp,
// sheet.cpp, lattice_model.cpp); the GPU half of each (its lattice kernel and how its
// parameters are packed) is src/simffd/vulkan/gpu_models.cpp. Nothing outside these files
// asks which model it is running.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/deformer.hpp>
#include <simffd/export.hpp>

namespace simffd {

// How a model's drive accumulates into its per-cell state (simffd_accumulate and
// simffd_limit_bend, shaders/simffd_shared.glsl).
struct Accumulation {
    float limit = 0.0f;               // |state| clamp per component, 0 = none
    bool instantaneous = false;       // state = D instead of state += D·dt
    glm::vec2 bend_limits{0.0f};      // simffd_limit_bend argument, zero = no limit
};

// Thread safety: immutable after registration; concurrent reads are safe.
struct ModelDefinition {
    Model model;
    const char* name;
    // false: the caller sets the deformed lattice (Deformer::set_lattice) and the step only
    // applies it: no fields, faces, drive, accumulation or relaxation.
    bool simulated;

    // --- Binding (once per mesh, docs/design.md §1 §3) ---
    // The lattice resolution the settings ask for (also used with an explicit frame).
    glm::ivec3 (*cells)(const DeformerSettings& settings);
    // The lattice fitted in the model's own frame (settings.explicit_frame is handled by
    // make_binding).
    Lattice (*fit)(const MeshView& mesh, const DeformerSettings& settings);
    // Optional: the padding fit_lattice uses, for make_binding's explicit-frame fit as for
    // `fit` (the highlight keeping its bounds fits with none); null = settings.padding.
    float (*padding)(const DeformerSettings& settings) = nullptr;
    // Proxy faces of this lattice, and the face of one triangle (-1: not mapped).
    std::size_t (*face_count)(const Lattice& lattice);
    long (*face_of_triangle)(const Lattice& lattice, glm::vec3 centroid, glm::vec3 unit_normal);
    // Per lattice vertex: 1 where relaxation must not move it.
    std::vector<std::uint8_t> (*pinned)(const Lattice& lattice, const DeformerSettings& settings);
    // Per cell: the rest point its deformation turns about (uploaded for the GPU kernels).
    std::vector<glm::vec3> (*pivots)(const Lattice& lattice);
    // Per cell: constants the drive reads (Binding::cell_data, bound to the drive kernel as
    // SIMFFD_DRIVE_CELL_DATA); null for a model without any.
    std::vector<glm::vec4> (*cell_data)(const MeshView& mesh, const Lattice& lattice,
                                        const DeformerSettings& settings);

    // --- Step (docs/design.md §4 §5); null when !simulated ---
    // Per cell drive from the proxy-face values (StageData::drive layout).
    void (*drive)(const Binding& binding, std::span<const glm::vec4> face_values,
                  const DeformerSettings& settings, std::vector<glm::vec2>& drive);
    Accumulation (*accumulation)(const Lattice& lattice, const DeformerSettings& settings);
    // Optional: one cell's next state from its state, drive and dt, for a model whose state
    // is not two independently clamped integrals (the highlight's running mean and clock);
    // null = the generic simffd_accumulate/simffd_limit_bend with `accumulation`.
    glm::vec2 (*accumulate)(glm::vec2 state, glm::vec2 drive, float dt) = nullptr;
    // The deformed lattice from the accumulated state; `deformed` holds the previous step's
    // lattice on entry (the rest lattice after reset), for models that warm-start.
    void (*deform)(const Binding& binding, std::span<const glm::vec2> state,
                   const DeformerSettings& settings, std::vector<glm::vec3>& deformed);
};

// The definition of `model`; throws simffd::Error for a value that is no registered model.
SIMFFD_API const ModelDefinition& model_definition(Model model);

}  // namespace simffd
