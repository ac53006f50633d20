// One step of simulation-guided FFD (docs/design.md §7) behind one interface, so a caller swaps the
// CPU reference and the Vulkan backend without changing code (OpenSubdiv's evaluators).
#pragma once

#include <cstddef>
#include <memory>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/binding.hpp>
#include <simffd/export.hpp>
#include <simffd/fields.hpp>
#include <simffd/highlight.hpp>
#include <simffd/lattice.hpp>
#include <simffd/match.hpp>
#include <simffd/metal.hpp>
#include <simffd/mesh.hpp>
#include <simffd/normals.hpp>
#include <simffd/relax.hpp>
#include <simffd/sheet.hpp>

namespace simffd {

// Everything that configures a deformer. Units: lengths in mesh units, time in seconds.
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct DeformerSettings {
    Model model = Model::match;
    MatchParams match;
    SheetParams sheet;
    // Model::lattice: the resolution (n_x, n_y, n_z) cells, 1..1024 per axis and at most
    // 2^20 cells; (n_x+1)(n_y+1)(n_z+1) points, as Blender's or Maya's lattice (whose
    // "points" are these cells + 1). Fitted axis-aligned (or in `frame`), with `padding`.
    glm::ivec3 lattice_cells{4, 4, 4};
    RelaxParams relax;
    float padding = 0.01f;           // lattice padding, fraction of the largest extent
    bool explicit_frame = false;     // fit in `frame` (resolution from the model's params)
    Frame frame;
    glm::mat4 object_to_world{1.0f}; // applied on top of the deformation (docs/design.md §1)
    NormalMode normals = NormalMode::smooth;  // how output normals are made (normals.hpp)
    int threads = 0;                 // CPU threads, 0 = hardware concurrency
    HighlightParams highlight;       // Model::highlight (simffd/highlight.hpp)
    MetalParams metal;               // Model::metal (docs/design.md §12)
};

// Throws simffd::Error for any parameter out of its documented range.
SIMFFD_API void validate_settings(const DeformerSettings& settings);

// Throws simffd::Error unless `deformed` holds one finite point (|x| <= 1e15) per vertex of
// `lattice` (Lattice::vertex_index order); the message names the first bad index.
SIMFFD_API void validate_lattice_points(const Lattice& lattice, std::span<const glm::vec3> deformed);

// What is built once per mesh: the fitted lattice and the tables every step gathers over.
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct Binding {
    Model model = Model::match;
    Lattice lattice;
    std::vector<glm::vec3> rest_lattice;
    FaceBins faces;
    Springs springs;
    std::vector<std::uint8_t> pinned;  // per lattice vertex
    std::vector<glm::vec4> cell_data;  // per cell: the model's constants (empty for most)
    VertexCorners corners;             // vertex → triangle corners (smooth normals only)
};
// Validates mesh and settings, fits the lattice, bins triangles, builds springs.
SIMFFD_API Binding make_binding(const MeshView& mesh, const DeformerSettings& settings);

// Every stage's output of the latest step (docs/design.md §7), in the same layout for both backends.
//
// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct StageData {
    std::vector<glm::vec4> face_values;     // per proxy face: (T, dP/dt, area, 0)
    std::vector<glm::vec2> drive;           // per cell: match (D_x pair, D_y pair); sheet (D, 0);
                                            // lattice: 0 (no drive, no state, no faces);
                                            // metal: plastic bend rate (dθx/dt, dθy/dt), the
                                            // match's layout (its risk: metal_risk)
    std::vector<glm::vec2> state;           // per cell: accumulated bend θ / fold A, same layout;
                                            // highlight: drive (g, 1), state (mean g, clock)
    std::vector<glm::vec3> lattice_deformed;  // before relaxation
    std::vector<glm::vec3> lattice_relaxed;   // after relaxation
    std::vector<glm::vec3> positions;       // per mesh vertex, world space
    std::vector<glm::vec3> normals;
};

// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct StepStats {
    float max_stretch_before = 1.0f;  // worst spring L/L0 before relaxation
    float max_stretch_after = 1.0f;   // ... and after (docs/design.md §6: reported every step)
    std::size_t inverted_tets = 0;    // tets of the relaxed lattice with det F <= 0
};

// Thread safety: one deformer is used from one thread at a time: step(), reset() and
// read_stages() must not overlap any other call on the same object (const members may run
// concurrently with each other). Distinct deformers share no mutable state (for the Vulkan
// backend, see its Context's rule in <simffd/vulkan.hpp>).
class SIMFFD_API Deformer {
public:
    virtual ~Deformer() = default;
    // Runs every stage once with these fields; dt > 0 and finite (seconds).
    virtual void step(const FieldsView& fields, float dt) = 0;
    // Clears the accumulated state: the next step starts from the rest shape.
    virtual void reset() = 0;
    // Copies every stage's latest output into `out` (a GPU backend reads back).
    virtual void read_stages(StageData& out) = 0;
    virtual StepStats stats() const = 0;
    virtual const Binding& binding() const = 0;
    // Model::lattice only (Error for a simulated model): the deformed lattice, one point per
    // lattice vertex of binding().lattice in its vertex_index order, in object space (the
    // rest points are binding().rest_lattice; object_to_world is applied on top), validated
    // by validate_lattice_points. Applies it at once: positions and normals are ready on
    // return; step() applies the latest lattice again (and computes stats()), ignoring its
    // fields (they may be empty); reset() returns to the rest lattice.
    //
    // The plain FFD of a DCC tool, e.g. a twist about z on either backend:
    //
    //   simffd::DeformerSettings s;
    //   s.model = simffd::Model::lattice;
    //   s.lattice_cells = {4, 4, 8};                      // 5×5×9 points
    //   simffd::CpuDeformer deformer(mesh.view(), s);     // or vk::VulkanDeformer
    //   const simffd::Lattice& l = deformer.binding().lattice;
    //   std::vector<glm::vec3> points = deformer.binding().rest_lattice;
    //   for (glm::vec3& p : points) {                     // turn each z slice
    //       float a = 0.5f * (p.z - l.frame.origin.z) / l.extent.z;
    //       p = glm::vec3(cos(a) * p.x - sin(a) * p.y, sin(a) * p.x + cos(a) * p.y, p.z);
    //   }
    //   deformer.set_lattice(points);
    //   draw(deformer.stages().positions, deformer.stages().normals);
    //
    // Interpolation is simffd's own: piecewise linear over the 5 tetrahedra of each cell
    // (docs/design.md §2), not Blender's B-spline / trilinear weights; a finer lattice follows a
    // smooth deformation more closely.
    virtual void set_lattice(std::span<const glm::vec3> deformed) = 0;
};

// The reference backend: plain loops, the same formulas as the shaders.
//
// Thread safety: as Deformer. Distinct CpuDeformers may step concurrently on different
// threads; step() runs settings.threads worker threads of its own and joins them before
// it returns.
class SIMFFD_API CpuDeformer final : public Deformer {
public:
    // Copies the mesh (the view need not outlive the deformer).
    CpuDeformer(const MeshView& mesh, const DeformerSettings& settings);

    void step(const FieldsView& fields, float dt) override;
    void reset() override;
    void read_stages(StageData& out) override { out = stages_; }
    void set_lattice(std::span<const glm::vec3> deformed) override;
    StepStats stats() const override { return stats_; }
    const Binding& binding() const override { return binding_; }

    const StageData& stages() const { return stages_; }
    const DeformerSettings& settings() const { return settings_; }
    MeshView rest_mesh() const { return rest_.view(); }

private:
    void apply_stage();

    DeformerSettings settings_;
    Mesh rest_;
    Binding binding_;
    StageData stages_;
    StepStats stats_;
};

}  // namespace simffd
