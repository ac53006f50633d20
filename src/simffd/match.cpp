#include <simffd/match.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include <simffd/binding.hpp>
#include <simffd/detail/shared_math.hpp>
#include <simffd/error.hpp>
#include <simffd/models.hpp>

namespace simffd {

void validate_match_params(const MatchParams& p) {
    if (p.cells < 1 || p.cells > kMaxCellsPerAxis)
        throw Error("match: cells must be within 1.." + std::to_string(kMaxCellsPerAxis) +
                    ", got " + std::to_string(p.cells));
    for (float v : {p.alpha, p.beta, p.temperature_threshold, p.pyrolysis_threshold, p.max_angle})
        if (!std::isfinite(v)) throw Error("match: parameters must be finite");
    for (float v : {p.alpha, p.beta})
        if (std::abs(v) > kMaxGain) throw Error("match: alpha, beta must be within ±1e6");
    if (p.max_angle < 0.0f) throw Error("match: max_angle must be >= 0 (0 = no clamp)");
    if (!std::isfinite(p.max_bend_strain) || p.max_bend_strain < 0.0f || p.max_bend_strain > 10.0f)
        throw Error("match: max_bend_strain must be within 0..10 (0 = no limit)");
    if (int(p.anchor) < 0 || int(p.anchor) > 2) throw Error("match: unknown anchor " + std::to_string(int(p.anchor)));
}

void match_drive(const Lattice& l, std::span<const glm::vec4> face_values,
                 const MatchParams& p, std::vector<glm::vec2>& drive) {
    if (face_values.size() != proxy_face_count(l, Model::match))
        throw Error("match: face value count does not match the lattice");
    drive.assign(std::size_t(l.cells.z), glm::vec2(0.0f));
    for (int k = 0; k < l.cells.z; ++k) {
        const glm::vec4* f = &face_values[4 * std::size_t(k)];
        drive[k].x = shared::simffd_drive(f[kPlusX], f[kMinusX], p.alpha, p.beta,
                                          p.temperature_threshold, p.pyrolysis_threshold);
        drive[k].y = shared::simffd_drive(f[kPlusY], f[kMinusY], p.alpha, p.beta,
                                          p.temperature_threshold, p.pyrolysis_threshold);
    }
}

glm::vec2 match_bend_limits(const Lattice& l, const MatchParams& p) {
    if (!(p.max_bend_strain > 0.0f)) return glm::vec2(0.0f);
    const float h = l.cell_size().z;
    return glm::vec2(l.extent.x, l.extent.y) / (2.0f * h * p.max_bend_strain);
}

glm::vec3 match_rotation_vector(const Lattice& l, glm::vec2 bend) {
    // A positive (+y,−y) drive turns the far part toward +y: a rotation about e_x by −θy
    // takes e_z toward +e_y. A positive (+x,−x) drive: about e_y by +θx takes e_z to +e_x.
    return -bend.y * l.frame.x + bend.x * l.frame.y;
}

int anchor_slice(const Lattice& l, Anchor anchor) {
    switch (anchor) {
        case Anchor::start: return 0;
        case Anchor::end: return l.cells.z;
        case Anchor::middle: return l.cells.z / 2;
    }
    return 0;
}

std::vector<std::uint8_t> match_pinned(const Lattice& l, Anchor anchor) {
    std::vector<std::uint8_t> pinned(l.vertex_count(), 0);
    const int a = anchor_slice(l, anchor);
    for (int j = 0; j <= l.cells.y; ++j)
        for (int i = 0; i <= l.cells.x; ++i) pinned[l.vertex_index(i, j, a)] = 1;
    return pinned;
}

glm::vec3 match_pivot(const Lattice& l, int k) {
    return l.cell_center(0, 0, k) + (0.5f * float(l.cells.x - 1) * l.cell_size().x) * l.frame.x +
           (0.5f * float(l.cells.y - 1) * l.cell_size().y) * l.frame.y;
}

glm::vec3 match_bent_pivot(const Lattice& l, int k, glm::vec2 bend, float max_stretch) {
    const glm::vec2 off = shared::simffd_bend_pivot_offset(
        bend, 0.5f * glm::vec2(l.extent.x, l.extent.y), l.cell_size().z, max_stretch);
    return match_pivot(l, k) + off.x * l.frame.x + off.y * l.frame.y;
}

void match_lattice(const Lattice& l, std::span<const glm::vec2> bend, Anchor anchor,
                   float max_stretch, std::vector<glm::vec3>& deformed) {
    const int n = l.cells.z;
    if (bend.size() != std::size_t(n)) throw Error("match: one bend per cell is needed");
    deformed = l.rest_vertices();
    // Slice s moves by the rigid map x ↦ A·x + b, composed cell by cell outward from the
    // anchor: M_s = M_{s∓1} ∘ T_k with T_k(p) = c_k + R_k·(p − c_k).
    auto move_slice = [&](int s, const glm::mat3& A, glm::vec3 b) {
        for (int j = 0; j <= l.cells.y; ++j)
            for (int i = 0; i <= l.cells.x; ++i) {
                glm::vec3& x = deformed[l.vertex_index(i, j, s)];
                x = A * x + b;
            }
    };
    auto compose = [&](glm::mat3& A, glm::vec3& b, int cell, float sign) {
        const glm::vec3 c = match_bent_pivot(l, cell, bend[cell], max_stretch);
        const glm::mat3 R = shared::simffd_rotation(sign * match_rotation_vector(l, bend[cell]));
        b = A * (c - R * c) + b;
        A = A * R;
    };
    const int a = anchor_slice(l, anchor);
    glm::mat3 A(1.0f);
    glm::vec3 b(0.0f);
    for (int s = a + 1; s <= n; ++s) {
        compose(A, b, s - 1, 1.0f);
        move_slice(s, A, b);
    }
    A = glm::mat3(1.0f);
    b = glm::vec3(0.0f);
    for (int s = a - 1; s >= 0; --s) {
        compose(A, b, s, -1.0f);
        move_slice(s, A, b);
    }
}

// --- The match as a model (models.hpp) ---

namespace {

constexpr float kEndCapCos = 0.906307787f;  // cos 25°: match end caps are not mapped

// Cylindrical map (docs/design.md §3): the side of the cross-section the centroid lies towards.
long match_face_of_triangle(const Lattice& l, glm::vec3 centroid, glm::vec3 unit_normal) {
    glm::vec3 grid = l.to_grid(centroid);
    float nz = glm::dot(unit_normal, l.frame.z);
    if (std::abs(nz) > kEndCapCos) return -1;
    int k = std::clamp(int(std::floor(grid.z)), 0, l.cells.z - 1);
    glm::vec3 d = centroid - l.frame.origin;
    float hx = 0.5f * l.extent.x, hy = 0.5f * l.extent.y;
    float x = glm::dot(d, l.frame.x) - hx, y = glm::dot(d, l.frame.y) - hy;
    int side = std::abs(x) * hy >= std::abs(y) * hx ? (x >= 0.0f ? kPlusX : kMinusX)
                                                    : (y >= 0.0f ? kPlusY : kMinusY);
    return 4L * k + side;
}

}  // namespace

const ModelDefinition& match_model_definition() {
    static const ModelDefinition definition{
        .model = Model::match,
        .name = "match",
        .simulated = true,
        .cells = [](const DeformerSettings& s) { return glm::ivec3(1, 1, s.match.cells); },
        .fit = [](const MeshView& mesh, const DeformerSettings& s) {
            return fit_match_lattice(mesh, s.match.cells, s.padding);
        },
        .face_count = [](const Lattice& l) { return 4 * std::size_t(l.cells.z); },
        .face_of_triangle = match_face_of_triangle,
        .pinned = [](const Lattice& l, const DeformerSettings& s) {
            return match_pinned(l, s.match.anchor);
        },
        .pivots = [](const Lattice& l) {
            std::vector<glm::vec3> pivots;
            for (int k = 0; k < l.cells.z; ++k) pivots.push_back(match_pivot(l, k));
            return pivots;
        },
        .cell_data = nullptr,
        .drive = [](const Binding& b, std::span<const glm::vec4> faces, const DeformerSettings& s,
                    std::vector<glm::vec2>& drive) { match_drive(b.lattice, faces, s.match, drive); },
        .accumulation = [](const Lattice& l, const DeformerSettings& s) {
            return Accumulation{s.match.max_angle, s.match.instantaneous,
                                match_bend_limits(l, s.match)};
        },
        .deform = [](const Binding& b, std::span<const glm::vec2> state, const DeformerSettings& s,
                     std::vector<glm::vec3>& deformed) {
            match_lattice(b.lattice, state, s.match.anchor, s.relax.tau, deformed);
        },
    };
    return definition;
}

}  // namespace simffd
