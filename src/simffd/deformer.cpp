#include <simffd/deformer.hpp>

#include <cmath>
#include <string>

#include <simffd/detail/shared_math.hpp>
#include <simffd/error.hpp>
#include <simffd/models.hpp>
#include <simffd/tets.hpp>

namespace simffd {

void validate_settings(const DeformerSettings& s) {
    model_definition(s.model);  // throws for a value that is no model
    if (s.normals != NormalMode::smooth && s.normals != NormalMode::tet)
        throw Error("unknown normal mode");
    validate_match_params(s.match);
    validate_sheet_params(s.sheet);
    validate_relax_params(s.relax);
    validate_highlight_params(s.highlight);
    validate_metal_params(s.metal);
    for (int a = 0; a < 3; ++a)
        if (s.lattice_cells[a] < 1 || s.lattice_cells[a] > kMaxCellsPerAxis)
            throw Error("lattice_cells must be within 1.." + std::to_string(kMaxCellsPerAxis) +
                        " per axis, got " + std::to_string(s.lattice_cells[a]) + " on axis " +
                        std::to_string(a));
    if (std::size_t(s.lattice_cells.x) * s.lattice_cells.y * s.lattice_cells.z > kMaxCells)
        throw Error("lattice_cells: at most 2^20 cells");
    if (!(s.padding >= 0.0f && s.padding <= 10.0f))
        throw Error("padding must be within 0..10, got " + std::to_string(s.padding));
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r)
            if (!std::isfinite(s.object_to_world[c][r]))
                throw Error("object_to_world must be finite");
    if (!(std::abs(glm::determinant(glm::mat3(s.object_to_world))) > 0.0f))
        throw Error("object_to_world must be invertible");
    if (s.threads < 0) throw Error("threads must be >= 0 (0 = hardware concurrency)");
    if (s.explicit_frame) validate_frame(s.frame);
}

Binding make_binding(const MeshView& mesh, const DeformerSettings& s) {
    validate_mesh(mesh);
    validate_settings(s);
    const ModelDefinition& model = model_definition(s.model);
    Binding b;
    b.model = s.model;
    const float padding = model.padding ? model.padding(s) : s.padding;
    b.lattice = s.explicit_frame ? fit_lattice(mesh, s.frame, model.cells(s), padding)
                                 : model.fit(mesh, s);
    b.rest_lattice = b.lattice.rest_vertices();
    b.faces = bin_triangles(mesh, b.lattice, s.model);
    b.springs = build_springs(b.lattice);
    b.pinned = model.pinned(b.lattice, s);
    if (model.cell_data) b.cell_data = model.cell_data(mesh, b.lattice, s);
    if (s.normals == NormalMode::smooth) b.corners = build_vertex_corners(mesh);
    return b;
}

namespace {

Mesh copy_mesh(const MeshView& view) {
    validate_mesh(view);
    Mesh m;
    m.positions.resize(view.vertex_count);
    for (std::size_t v = 0; v < view.vertex_count; ++v) m.positions[v] = view.position(v);
    if (view.normals) {
        m.normals.resize(view.vertex_count);
        for (std::size_t v = 0; v < view.vertex_count; ++v) m.normals[v] = view.normal(v);
    } else {
        m.indices.assign(view.indices, view.indices + view.index_count);
        compute_vertex_normals(m);
    }
    m.indices.assign(view.indices, view.indices + view.index_count);
    return m;
}

}  // namespace

CpuDeformer::CpuDeformer(const MeshView& mesh, const DeformerSettings& settings)
    : settings_(settings), rest_(copy_mesh(mesh)), binding_(make_binding(rest_.view(), settings)) {
    reset();
}

void CpuDeformer::reset() {
    const std::size_t cells = binding_.lattice.cell_count();
    stages_.face_values.assign(binding_.faces.face_count(), glm::vec4(0.0f));
    stages_.drive.assign(cells, glm::vec2(0.0f));
    stages_.state.assign(cells, glm::vec2(0.0f));
    stages_.lattice_deformed = binding_.rest_lattice;
    stages_.lattice_relaxed = binding_.rest_lattice;
    stats_ = StepStats{};
    apply_stage();
}

void CpuDeformer::apply_stage() {
    stages_.positions.resize(rest_.positions.size());
    stages_.normals.resize(rest_.positions.size());
    VertexOutput out;
    out.positions = &stages_.positions[0].x;
    out.position_stride = sizeof(glm::vec3);
    const bool smooth = settings_.normals == NormalMode::smooth;
    out.normals = smooth ? nullptr : &stages_.normals[0].x;
    out.normal_stride = sizeof(glm::vec3);
    apply_deformation(binding_.lattice, stages_.lattice_relaxed, rest_.view(), out,
                      settings_.object_to_world, settings_.threads);
    if (smooth)
        smooth_normals(binding_.corners, stages_.positions, rest_.view(), settings_.object_to_world,
                       stages_.normals, settings_.threads);
}

void CpuDeformer::set_lattice(std::span<const glm::vec3> deformed) {
    const ModelDefinition& model = model_definition(binding_.model);
    if (model.simulated)
        throw Error(std::string("set_lattice: the ") + model.name +
                    " model makes its own lattice; only Model::lattice takes the caller's");
    validate_lattice_points(binding_.lattice, deformed);
    stages_.lattice_deformed.assign(deformed.begin(), deformed.end());
    stages_.lattice_relaxed = stages_.lattice_deformed;
    apply_stage();
}

void CpuDeformer::step(const FieldsView& fields, float dt) {
    if (!(std::isfinite(dt) && dt > 0.0f))
        throw Error("step: dt must be > 0 and finite, got " + std::to_string(dt));
    const MeshView mesh = rest_.view();
    const Lattice& lattice = binding_.lattice;

    const ModelDefinition& model = model_definition(binding_.model);
    if (model.simulated) {
        // 1. Per-face averaging.
        average_faces(binding_.faces, mesh, fields, stages_.face_values, settings_.threads);

        // 2. Per-cell drive and accumulation.
        model.drive(binding_, stages_.face_values, settings_, stages_.drive);
        const Accumulation acc = model.accumulation(lattice, settings_);
        for (std::size_t c = 0; c < stages_.state.size(); ++c) {
            if (model.accumulate) {  // the model's own state update
                stages_.state[c] = model.accumulate(stages_.state[c], stages_.drive[c], dt);
                continue;
            }
            for (int a = 0; a < 2; ++a)
                stages_.state[c][a] = shared::simffd_accumulate(
                    stages_.state[c][a], stages_.drive[c][a], dt, acc.limit, acc.instantaneous);
            stages_.state[c] = shared::simffd_limit_bend(stages_.state[c], acc.bend_limits);
        }

        // 3. Lattice deformation from the accumulated state (from the rest lattice; the sheet's
        // spring model warm-starts from the previous step's lattice).
        model.deform(binding_, stages_.state, settings_, stages_.lattice_deformed);
    }  // else: the caller's lattice (set_lattice) is in lattice_deformed already

    // 4. Strain-limiting relaxation.
    stats_.max_stretch_before = max_stretch(binding_.springs, stages_.lattice_deformed);
    stages_.lattice_relaxed = stages_.lattice_deformed;
    if (model.simulated)  // the caller's lattice is applied as given
        relax(binding_.springs, binding_.pinned, stages_.lattice_relaxed, settings_.relax,
              settings_.threads);
    stats_.max_stretch_after = max_stretch(binding_.springs, stages_.lattice_relaxed);
    stats_.inverted_tets = count_inverted_tets(lattice, stages_.lattice_relaxed);

    // 5. Per-vertex tetrahedral interpolation (world space).
    apply_stage();
}

}  // namespace simffd
