#include <simffd/metal.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include <simffd/binding.hpp>
#include <simffd/deformer.hpp>
#include <simffd/detail/shared_math.hpp>
#include <simffd/error.hpp>
#include <simffd/models.hpp>

namespace simffd {
namespace shared {
using glm::atan;  // GLSL's atan(y, x)
#include "metal_shared.glsl"
}  // namespace shared

void validate_metal_params(const MetalParams& p) {
    if (p.cells < 1 || p.cells > kMaxCellsPerAxis)
        throw Error("metal: cells must be within 1.." + std::to_string(kMaxCellsPerAxis) +
                    ", got " + std::to_string(p.cells));
    auto positive = [](float v, const char* name) {
        if (!(std::isfinite(v) && v > 0.0f && v <= 1e30f))
            throw Error(std::string("metal: ") + name + " must be finite and > 0");
    };
    positive(p.density, "density");
    positive(p.yield_strength, "yield_strength");
    positive(p.reference_temperature, "reference_temperature");
    positive(p.meters_per_unit, "meters_per_unit");
    for (int a = 0; a < 3; ++a)
        if (!(std::abs(p.gravity[a]) <= 1e6f)) throw Error("metal: gravity must be finite (|g| <= 1e6)");
    if (!(std::isfinite(p.tip_load) && p.tip_load >= 0.0f && p.tip_load <= 1e12f))
        throw Error("metal: tip_load must be within 0..1e12 kg");
    if (!(std::isfinite(p.softening_temperature) && p.softening_temperature > p.reference_temperature &&
          p.softening_temperature <= 1e6f))
        throw Error("metal: softening_temperature must be above reference_temperature (K)");
    if (!(p.min_yield_fraction > 0.0f && p.min_yield_fraction <= 1.0f))
        throw Error("metal: min_yield_fraction must be within (0, 1]");
    if (!(std::isfinite(p.plastic_rate) && p.plastic_rate >= 0.0f && p.plastic_rate <= kMaxGain))
        throw Error("metal: plastic_rate must be within 0..1e6 rad/s");
    if (!(std::isfinite(p.max_angle) && p.max_angle >= 0.0f))
        throw Error("metal: max_angle must be >= 0 (0 = no cap)");
    if (p.anchor != Anchor::start && p.anchor != Anchor::end)
        throw Error("metal: anchor must be start or end (the held end; with both_ends, the pin)");
}

namespace {

std::string number(double v) {
    char text[32];
    std::snprintf(text, sizeof text, "%.6g", v);
    return text;
}

// Checks that the mesh is a closed solid and returns its volume in mesh units³. The
// divergence theorem per axis, V_a = Σ_t mean(a_t)·N_t,a (N_t the triangle's area vector),
// about two origins o (the box's centre and its low corner): a closed mesh has Σ N_t = 0, so
// all six agree with V; an open one (a missing cap) has Σ N_t ≠ 0 and V_a moves with o_a by
// −o_a·Σ N_t,a, and one open along an axis (a tube) has that axis's V_a short of the others.
// A closed mesh without a body (a double-sided sheet) agrees at V ≈ 0: V must first exceed
// 1e-6 of its box's volume, then the six agree with it to 1e-4 of V.
double closed_mesh_volume(const MeshView& mesh) {
    glm::dvec3 lo(1e300), hi(-1e300);
    for (std::size_t v = 0; v < mesh.vertex_count; ++v) {
        lo = glm::min(lo, glm::dvec3(mesh.position(v)));
        hi = glm::max(hi, glm::dvec3(mesh.position(v)));
    }
    const glm::dvec3 origins[2] = {0.5 * (lo + hi), lo};
    glm::dvec3 axis_volume[2] = {glm::dvec3(0.0), glm::dvec3(0.0)};
    for (int i = 0; i < 2; ++i)
        for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
            const glm::dvec3 a = glm::dvec3(mesh.position(mesh.indices[3 * t])) - origins[i],
                             b = glm::dvec3(mesh.position(mesh.indices[3 * t + 1])) - origins[i],
                             c = glm::dvec3(mesh.position(mesh.indices[3 * t + 2])) - origins[i];
            axis_volume[i] += (a + b + c) / 3.0 * (0.5 * glm::cross(b - a, c - a));
        }
    const double volume = (axis_volume[0].x + axis_volume[0].y + axis_volume[0].z) / 3.0;
    const glm::dvec3 extent = hi - lo;
    const double box = extent.x * extent.y * extent.z;
    if (!std::isfinite(volume) || !std::isfinite(box))
        throw Error("metal: the mesh's volume is not finite (coordinates too large)");
    if (!(std::abs(volume) > 1e-6 * box))
        throw Error("metal: the mesh encloses no volume (" + number(volume) + " units³ in a box of " + number(box) +
                    "): a flat or double-sided surface, not a closed solid");
    double spread = 0.0;
    for (int i = 0; i < 2; ++i)
        for (int a = 0; a < 3; ++a) spread = std::max(spread, std::abs(axis_volume[i][a] - volume));
    if (!(spread <= 1e-4 * std::abs(volume)))
        throw Error("metal: the mesh is not closed: its enclosed volume depends on the origin or the axis (" +
                    number(volume) + " ± " + number(spread) + " units³); the bar needs a closed solid (capped ends, no holes)");
    return std::abs(volume);
}

// The per-step formulas run in float on both backends: a moment or section modulus that
// overflows or underflows float (meters_per_unit up to 1e30, any mesh scale) would make the
// risk 0/0 or inf/inf = NaN, which max() treats differently in GLM and GLSL. Each cell's M must
// be finite, its W finite and > 0, and its yield moment σ_y·W finite and > 0 from full
// strength down to the softest (the risk at T_ref and T_soft, by metal_shared.glsl itself).
void check_cell_data(const std::vector<glm::vec4>& data, const MetalParams& p) {
    const glm::vec4 material(p.yield_strength, p.reference_temperature, p.softening_temperature, p.min_yield_fraction);
    for (std::size_t k = 0; k < data.size(); ++k) {
        const glm::vec4 c = data[k];
        const std::string cell = "metal: cell " + std::to_string(k) + ": ";
        if (!std::isfinite(c.x))
            throw Error(cell + "the bending moment M is not finite in float (N·m); meters_per_unit, density, "
                               "gravity, tip_load or the mesh's scale is too large");
        if (!(std::isfinite(c.y) && c.y > 0.0f))
            throw Error(cell + "the section modulus W = " + number(c.y) +
                        " m³ is not finite and > 0 in float; meters_per_unit or the mesh's scale is out of range");
        for (float t : {p.reference_temperature, p.softening_temperature})
            if (!std::isfinite(shared::simffd_metal_risk(t, c, material)))
                throw Error(cell + "the yield moment yield_strength·min_yield_fraction·W is not finite and > 0 in "
                                   "float; yield_strength, min_yield_fraction, meters_per_unit or the mesh's scale "
                                   "is out of range");
    }
}

}  // namespace

std::vector<glm::vec4> metal_cell_data(const MeshView& mesh, const Lattice& l, const MetalParams& p) {
    const Frame& f = l.frame;
    const double unit = p.meters_per_unit;
    // Extents in the lattice frame.
    glm::dvec3 lo(1e300), hi(-1e300);
    for (std::size_t v = 0; v < mesh.vertex_count; ++v) {
        const glm::vec3 d = mesh.position(v) - f.origin;
        const glm::dvec3 q(glm::dot(d, f.x), glm::dot(d, f.y), glm::dot(d, f.z));
        lo = glm::min(lo, q);
        hi = glm::max(hi, q);
    }
    const double volume = closed_mesh_volume(mesh) * unit * unit * unit;
    const double bx = (hi.x - lo.x) * unit, by = (hi.y - lo.y) * unit;
    const double z0 = lo.z * unit, z1 = hi.z * unit;
    if (!(volume > 0.0) || !std::isfinite(volume))
        throw Error("metal: the mesh's volume in m³ is not finite and > 0 (meters_per_unit or the mesh's scale)");
    if (!(bx > 0.0 && by > 0.0 && z1 > z0))
        throw Error("metal: the mesh has no cross-section across the lattice axis");

    const double gx = glm::dot(p.gravity, f.x), gy = glm::dot(p.gravity, f.y);
    const double g_perp = std::sqrt(gx * gx + gy * gy);
    const glm::dvec2 dir = g_perp > 0.0 ? glm::dvec2(gx, gy) / g_perp : glm::dvec2(0.0);
    const double section = g_perp > 0.0
                               ? bx * by * (std::abs(dir.x) * bx + std::abs(dir.y) * by) / 6.0
                               : bx * by * std::min(bx, by) / 6.0;  // no load: any axis
    const double lambda = double(p.density) * volume / (z1 - z0);  // kg/m along the bar
    const double h = double(l.cell_size().z) * unit;
    const bool toward_end = p.anchor == Anchor::start;  // the free end is at z1
    const int n = l.cells.z;
    // Both ends held: supports at z0 and z1, the load at mid-span; the reaction at z0 from
    // the moments about z1.
    const double mid = 0.5 * (z0 + z1);
    double reaction = 0.0;
    if (p.both_ends) {
        for (int j = 0; j < n; ++j) {
            const double a = std::max(j * h, z0), b = std::min((j + 1) * h, z1);
            if (b > a) reaction += lambda * (b - a) * (z1 - 0.5 * (a + b));
        }
        reaction = (reaction + double(p.tip_load) * (z1 - mid)) / (z1 - z0);
    }

    std::vector<glm::vec4> data(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) {
        const double c = (k + 0.5) * h;
        if (p.both_ends) {  // M(c) = R0·(c − z0) − Σ over the load left of c of m·(c − z_m)
            double moment = c > z0 ? reaction * (std::min(c, z1) - z0) : 0.0;
            for (int j = 0; j < n; ++j) {
                const double a = std::max(j * h, z0), b = std::min({(j + 1) * h, z1, c});
                if (b > a) moment -= lambda * (b - a) * (c - 0.5 * (a + b));
            }
            if (c > mid) moment -= double(p.tip_load) * (std::min(c, z1) - mid);
            if (c > z1) moment = 0.0;  // beyond the roller (padding): nothing to carry
            // A sagging moment: the part beyond the cell turns up, against the load.
            data[std::size_t(k)] = glm::vec4(float(g_perp * std::abs(moment)), float(section), float(-dir.x), float(-dir.y));
            continue;
        }
        // Σ m·lever over the mesh's extent between the pivot and the free end, cell by cell.
        double moment = 0.0;
        for (int j = 0; j < n; ++j) {
            double a = std::max(j * h, z0), b = std::min((j + 1) * h, z1);
            if (toward_end) a = std::max(a, c);
            else b = std::min(b, c);
            if (!(b > a)) continue;
            moment += lambda * (b - a) * std::abs(0.5 * (a + b) - c);
        }
        const double tip_lever = toward_end ? z1 - c : c - z0;
        if (tip_lever > 0.0) moment += double(p.tip_load) * tip_lever;
        data[std::size_t(k)] = glm::vec4(float(g_perp * moment), float(section), float(dir.x), float(dir.y));
    }
    check_cell_data(data, p);
    return data;
}

void metal_lattice(const Lattice& l, std::span<const glm::vec2> bend, Anchor anchor, bool both_ends,
                   glm::vec2 down, std::vector<glm::vec3>& deformed) {
    // Plastic bending turns about the neutral axis (the cell centre): no pivot offset.
    match_lattice(l, bend, anchor, std::numeric_limits<float>::infinity(), deformed);
    if (!both_ends) return;
    const int a = anchor_slice(l, anchor), r = a == 0 ? l.cells.z : 0;
    // Slice centres, summed in vertex order (metal_lattice.comp sums the same way).
    auto centre = [&](int s) {
        glm::vec3 c(0.0f);
        for (int j = 0; j <= l.cells.y; ++j)
            for (int i = 0; i <= l.cells.x; ++i) c += deformed[l.vertex_index(i, j, s)];
        return c * (1.0f / float((l.cells.x + 1) * (l.cells.y + 1)));
    };
    const glm::vec3 o = centre(a), d = centre(r) - o;  // the chain leaves the anchor slice at rest
    const glm::vec3 w = (r > a ? 1.0f : -1.0f) * l.frame.z, dn = down.x * l.frame.x + down.y * l.frame.y;
    const glm::mat3 R = shared::simffd_rotation(shared::simffd_metal_roller_turn(d, w, dn));
    for (glm::vec3& x : deformed) x = o + R * (x - o);
}

void metal_cell_temperatures(const Lattice& l, std::span<const glm::vec4> faces, const MetalParams& p,
                             std::vector<float>& temperature) {
    if (faces.size() != 4 * std::size_t(l.cells.z))
        throw Error("metal: face value count does not match the lattice");
    temperature.resize(std::size_t(l.cells.z));
    for (std::size_t k = 0; k < temperature.size(); ++k)
        temperature[k] = shared::simffd_metal_cell_temperature(faces[4 * k], faces[4 * k + 1], faces[4 * k + 2],
                                                               faces[4 * k + 3], p.reference_temperature);
}

namespace {

glm::vec4 material(const MetalParams& p) {
    return {p.yield_strength, p.reference_temperature, p.softening_temperature, p.min_yield_fraction};
}

}  // namespace

void metal_risk(const Binding& b, std::span<const glm::vec4> faces, const MetalParams& p,
                std::vector<float>& risk) {
    std::vector<float> t;
    metal_cell_temperatures(b.lattice, faces, p, t);
    if (b.cell_data.size() != t.size()) throw Error("metal: the binding has no metal cell data");
    risk.resize(t.size());
    for (std::size_t k = 0; k < t.size(); ++k)
        risk[k] = shared::simffd_metal_risk(t[k], b.cell_data[k], material(p));
}

void metal_drive(const Binding& b, std::span<const glm::vec4> faces, const MetalParams& p,
                 std::vector<glm::vec2>& drive) {
    std::vector<float> risk;
    metal_risk(b, faces, p, risk);
    drive.resize(risk.size());
    for (std::size_t k = 0; k < risk.size(); ++k)
        drive[k] = shared::simffd_metal_bend_rate(risk[k], b.cell_data[k], p.plastic_rate);
}

// --- The metal as a model (models.hpp): the match's lattice, faces, pins and chain (and a
// roller's turn when both ends are held) ---

const ModelDefinition& match_model_definition();  // models.cpp's registry entry

const ModelDefinition& metal_model_definition() {
    static const ModelDefinition definition{
        .model = Model::metal,
        .name = "metal",
        .simulated = true,
        .cells = [](const DeformerSettings& s) { return glm::ivec3(1, 1, s.metal.cells); },
        .fit = [](const MeshView& mesh, const DeformerSettings& s) {
            return fit_match_lattice(mesh, s.metal.cells, s.padding);
        },
        .face_count = [](const Lattice& l) { return 4 * std::size_t(l.cells.z); },
        .face_of_triangle = match_model_definition().face_of_triangle,  // the 4 side faces
        .pinned = [](const Lattice& l, const DeformerSettings& s) {
            return match_pinned(l, s.metal.anchor);
        },
        .pivots = match_model_definition().pivots,
        .cell_data = [](const MeshView& mesh, const Lattice& l, const DeformerSettings& s) {
            return metal_cell_data(mesh, l, s.metal);
        },
        .drive = [](const Binding& b, std::span<const glm::vec4> faces, const DeformerSettings& s,
                    std::vector<glm::vec2>& drive) { metal_drive(b, faces, s.metal, drive); },
        // Plastic: θ += dθ/dt·dt with dθ/dt >= 0 along a fixed ĝ, clamped at max_angle.
        .accumulation = [](const Lattice&, const DeformerSettings& s) {
            return Accumulation{s.metal.max_angle, false, glm::vec2(0.0f)};
        },
        .deform = [](const Binding& b, std::span<const glm::vec2> state, const DeformerSettings& s,
                     std::vector<glm::vec3>& deformed) {
            const glm::vec2 down = b.cell_data.empty() ? glm::vec2(0.0f) : glm::vec2(b.cell_data[0].z, b.cell_data[0].w);
            metal_lattice(b.lattice, state, s.metal.anchor, s.metal.both_ends, down, deformed);
        },
    };
    return definition;
}

}  // namespace simffd
