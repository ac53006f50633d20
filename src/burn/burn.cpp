// The built-in burning simulation; see burn.hpp for the model.
#include <burn/burn.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <thread>
#include <tuple>
#include <unordered_map>

#include <simffd/error.hpp>

namespace simffd::burn {

namespace {

// Splits [0, count) into one contiguous chunk per thread; fn(begin, end). Every output
// element depends only on its own index, so results do not depend on the thread count.
template <class Fn>
void parallel_for(std::size_t count, int threads, Fn fn) {
    unsigned hw = std::thread::hardware_concurrency();
    std::size_t n = threads > 0 ? std::size_t(threads) : std::size_t(hw == 0 ? 1 : hw);
    n = std::min(n, std::max<std::size_t>(1, count / 2048));
    if (n <= 1) {
        fn(std::size_t(0), count);
        return;
    }
    std::vector<std::thread> pool;
    std::size_t chunk = (count + n - 1) / n;
    for (std::size_t t = 1; t < n; ++t) {
        std::size_t b = t * chunk, e = std::min(count, b + chunk);
        if (b < e) pool.emplace_back([=] { fn(b, e); });
    }
    fn(0, std::min(count, chunk));
    for (auto& th : pool) th.join();
}

std::uint32_t hash32(std::uint32_t x) {
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return x;
}

// exp(x) in float, inline and branch-free (the per-vertex reaction loop calls it several
// times per substep, and libm's calls dominated a frame).
// 2^(x·log2 e) split into an integer power (exponent bits) and a degree-6 polynomial on
// [−½ ln2, ½ ln2]: relative error < 2e-7. x is clamped to [−87, 88]: below, ~1e-38 rather
// than 0, which every caller treats alike. Inputs are finite (NaN state is caught after the
// step).
inline float fast_exp(float x) {
    x = std::min(std::max(x, -87.0f), 88.0f);
    const float t = x * 1.44269504f;
    const float k = (t + 12582912.0f) - 12582912.0f;  // round to nearest: + 1.5·2^23
    const float f = (t - k) * 0.693147181f;
    float p = 1.0f / 720.0f;
    p = p * f + 1.0f / 120.0f;
    p = p * f + 1.0f / 24.0f;
    p = p * f + 1.0f / 6.0f;
    p = p * f + 0.5f;
    p = p * f + 1.0f;
    p = p * f + 1.0f;
    const std::uint32_t bits = std::uint32_t(int(k) + 127) << 23;  // k in [−126, 127]
    float scale;
    std::memcpy(&scale, &bits, sizeof scale);
    return p * scale;
}

// 1 − exp(−x) for x >= 0 without the cancellation of small x.
inline float one_minus_exp_neg(float x) {
    const float series = x * (1.0f - 0.5f * x * (1.0f - x / 3.0f));
    return x < 1e-3f ? series : 1.0f - fast_exp(-x);
}

void require(bool ok, const std::string& what) {
    if (!ok) throw Error("burn parameter " + what);
}
bool finite(float x) { return std::isfinite(x); }

struct Bounds {
    glm::vec3 lo{std::numeric_limits<float>::max()}, hi{-std::numeric_limits<float>::max()};
};
Bounds bounds_of(const MeshView& mesh) {
    Bounds b;
    for (std::size_t v = 0; v < mesh.vertex_count; ++v) {
        glm::vec3 p = mesh.position(v);
        b.lo = glm::min(b.lo, p);
        b.hi = glm::max(b.hi, p);
    }
    return b;
}

}  // namespace

void validate_burn_params(const BurnParams& p) {
    require(finite(p.ambient_temperature) && p.ambient_temperature > 0.0f,
            "ambient_temperature must be a positive temperature (K)");
    require(finite(p.initial_fuel) && p.initial_fuel >= 0.0f && p.initial_fuel <= 1.0f,
            "initial_fuel must be in [0, 1]");
    require(finite(p.fuel_noise) && p.fuel_noise >= 0.0f && p.fuel_noise <= 1.0f,
            "fuel_noise must be in [0, 1]");
    require(finite(p.diffusivity) && p.diffusivity >= 0.0f, "diffusivity must be >= 0");
    require(finite(p.cooling_rate) && p.cooling_rate >= 0.0f, "cooling_rate must be >= 0");
    require(finite(p.ignition_temperature) && p.ignition_temperature > p.ambient_temperature,
            "ignition_temperature must be above ambient_temperature");
    require(finite(p.pre_exponential) && p.pre_exponential >= 0.0f,
            "pre_exponential must be >= 0");
    require(finite(p.activation_energy) && p.activation_energy >= 0.0f,
            "activation_energy must be >= 0");
    require(finite(p.gas_constant) && p.gas_constant > 0.0f, "gas_constant must be > 0");
    require(finite(p.char_fuel) && p.char_fuel >= 0.0f && p.char_fuel < 1.0f,
            "char_fuel must be in [0, 1)");
    require(finite(p.combustion_heat) && p.combustion_heat >= 0.0f,
            "combustion_heat must be >= 0");
    require(finite(p.flame_temperature) && p.flame_temperature > 0.0f,
            "flame_temperature must be > 0");
    require(finite(p.flame_heat_transfer) && p.flame_heat_transfer >= 0.0f,
            "flame_heat_transfer must be >= 0");
    require(finite(p.plume_radius) && p.plume_radius > 0.0f, "plume_radius must be > 0");
    require(finite(p.plume_spread) && p.plume_spread >= 0.0f, "plume_spread must be >= 0");
    require(finite(p.plume_rise) && p.plume_rise > 0.0f, "plume_rise must be > 0");
    require(finite(p.plume_drop) && p.plume_drop > 0.0f, "plume_drop must be > 0");
    require(finite(p.plume_reference_rate) && p.plume_reference_rate > 0.0f,
            "plume_reference_rate must be > 0");
    require(finite(p.plume_strength) && p.plume_strength >= 0.0f, "plume_strength must be >= 0");
    require(finite(p.reaction_step) && p.reaction_step > 0.0f, "reaction_step must be > 0");
    require(finite(p.emitter_cell) && p.emitter_cell >= 0.0f, "emitter_cell must be >= 0");
    require(finite(p.stability) && p.stability > 0.0f && p.stability <= 1.0f,
            "stability must be in (0, 1]");
    require(p.max_substeps >= 1 && p.max_substeps <= 1 << 20,
            "max_substeps must be in 1..1048576");
    require(p.diffusion_iterations >= 1 && p.diffusion_iterations <= 64,
            "diffusion_iterations must be in 1..64");
    require(finite(p.char_oxidation_speed) && p.char_oxidation_speed >= 0.0f,
            "char_oxidation_speed must be >= 0");
    require(p.threads >= 0, "threads must be >= 0");
}

void validate_ignition(const Ignition& ig) {
    require(finite(ig.point.x) && finite(ig.point.y) && finite(ig.point.z),
            "ignition.point must be finite");
    require(finite(ig.radius) && ig.radius > 0.0f, "ignition.radius must be > 0");
    require(finite(ig.temperature) && ig.temperature > 0.0f,
            "ignition.temperature must be > 0");
    require(finite(ig.duration) && ig.duration >= 0.0f, "ignition.duration must be >= 0");
    require(finite(ig.heat_transfer) && ig.heat_transfer >= 0.0f,
            "ignition.heat_transfer must be >= 0");
}

glm::vec3 nearest_surface_point(const MeshView& mesh, glm::vec3 p) {
    validate_mesh(mesh);
    // Closest point on a triangle by Voronoi regions (Ericson, Real-Time Collision
    // Detection §5.1.5).
    auto closest = [](glm::vec3 p, glm::vec3 a, glm::vec3 b, glm::vec3 c) {
        glm::vec3 ab = b - a, ac = c - a, ap = p - a;
        float d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
        if (d1 <= 0.0f && d2 <= 0.0f) return a;
        glm::vec3 bp = p - b;
        float d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
        if (d3 >= 0.0f && d4 <= d3) return b;
        float vc = d1 * d4 - d3 * d2;
        if (vc <= 0.0f && d1 >= 0.0f && d3 <= 0.0f) return a + ab * (d1 / (d1 - d3));
        glm::vec3 cp = p - c;
        float d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
        if (d6 >= 0.0f && d5 <= d6) return c;
        float vb = d5 * d2 - d1 * d6;
        if (vb <= 0.0f && d2 >= 0.0f && d6 <= 0.0f) return a + ac * (d2 / (d2 - d6));
        float va = d3 * d6 - d5 * d4;
        if (va <= 0.0f && d4 - d3 >= 0.0f && d5 - d6 >= 0.0f)
            return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
        float denom = va + vb + vc;
        if (!(denom > 0.0f)) return a;  // degenerate triangle: a vertex is on it
        return a + ab * (vb / denom) + ac * (vc / denom);
    };
    glm::vec3 best = mesh.position(mesh.indices[0]);
    float best_d2 = std::numeric_limits<float>::infinity();
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
        glm::vec3 q = closest(p, mesh.position(mesh.indices[3 * t]), mesh.position(mesh.indices[3 * t + 1]),
                              mesh.position(mesh.indices[3 * t + 2]));
        glm::vec3 d = q - p;
        float d2 = glm::dot(d, d);
        if (d2 < best_d2) best_d2 = d2, best = q;
    }
    return best;
}

namespace {

int longest_axis(const Bounds& b) {
    glm::vec3 size = b.hi - b.lo;
    return size.x >= size.y && size.x >= size.z ? 0 : (size.y >= size.z ? 1 : 2);
}

std::uint32_t nearest_vertex(const MeshView& mesh, glm::vec3 p) {
    std::uint32_t best = 0;
    float best_d2 = std::numeric_limits<float>::infinity();
    for (std::size_t v = 0; v < mesh.vertex_count; ++v) {
        glm::vec3 d = mesh.position(v) - p;
        float d2 = glm::dot(d, d);
        if (d2 < best_d2) best_d2 = d2, best = std::uint32_t(v);
    }
    return best;
}

glm::vec3 sheet_corner(const Bounds& b) { return {b.lo.x, b.lo.y, 0.5f * (b.lo.z + b.hi.z)}; }

}  // namespace

glm::vec3 match_ignition_point(const MeshView& mesh) {
    validate_mesh(mesh);
    Bounds b = bounds_of(mesh);
    glm::vec3 c = 0.5f * (b.lo + b.hi);
    int axis = longest_axis(b);
    c[axis] = b.hi[axis];
    return nearest_surface_point(mesh, c);
}

glm::vec3 sheet_ignition_point(const MeshView& mesh) {
    validate_mesh(mesh);
    return mesh.position(nearest_vertex(mesh, sheet_corner(bounds_of(mesh))));
}

std::vector<std::uint32_t> match_igniter_vertices(const MeshView& mesh, float end_fraction) {
    validate_mesh(mesh);
    require(finite(end_fraction) && end_fraction >= 0.0f && end_fraction <= 1.0f,
            "end_fraction must be in [0, 1]");
    Bounds b = bounds_of(mesh);
    int axis = longest_axis(b);
    // The vertex at the very end always qualifies, so the set is never empty.
    float from = b.hi[axis] - end_fraction * (b.hi[axis] - b.lo[axis]);
    std::vector<std::uint32_t> out;
    for (std::size_t v = 0; v < mesh.vertex_count; ++v)
        if (mesh.position(v)[axis] >= from) out.push_back(std::uint32_t(v));
    return out;
}

std::vector<std::uint32_t> sheet_igniter_vertices(const MeshView& mesh, float radius) {
    validate_mesh(mesh);
    require(finite(radius) && radius >= 0.0f, "radius must be >= 0");
    const glm::vec3 corner = mesh.position(nearest_vertex(mesh, sheet_corner(bounds_of(mesh))));
    std::vector<std::uint32_t> out;
    for (std::size_t v = 0; v < mesh.vertex_count; ++v)
        if (glm::length(mesh.position(v) - corner) <= radius) out.push_back(std::uint32_t(v));
    return out;
}

Ignition auto_ignition(const MeshView& mesh, bool match, Ignition base) {
    base.vertices = match ? match_igniter_vertices(mesh) : sheet_igniter_vertices(mesh, base.radius);
    return base;
}

BurnSim::BurnSim(const MeshView& mesh, const BurnParams& params, const Ignition& ignition,
                 std::uint32_t seed)
    : params_(params), ignition_(ignition), seed_(seed) {
    validate_mesh(mesh);
    validate_burn_params(params);
    validate_ignition(ignition);
    for (std::size_t i = 0; i < ignition.vertices.size(); ++i)
        require(ignition.vertices[i] < mesh.vertex_count,
                "ignition.vertices[" + std::to_string(i) + "] = " + std::to_string(ignition.vertices[i]) +
                    " is not a vertex (the mesh has " + std::to_string(mesh.vertex_count) + ")");

    // Weld vertices at identical rest positions (bitwise), in first-seen order.
    const std::size_t nv = mesh.vertex_count;
    node_of_vertex_.resize(nv);
    {
        struct Key {
            std::uint32_t x, y, z;
            bool operator==(const Key&) const = default;
        };
        struct KeyHash {
            std::size_t operator()(const Key& k) const {
                return hash32(k.x ^ hash32(k.y ^ hash32(k.z)));
            }
        };
        auto bits = [](float f) {
            if (f == 0.0f) f = 0.0f;  // −0 welds with +0
            std::uint32_t u;
            static_assert(sizeof u == sizeof f);
            std::memcpy(&u, &f, sizeof u);
            return u;
        };
        std::unordered_map<Key, std::uint32_t, KeyHash> seen;
        seen.reserve(nv);
        for (std::size_t v = 0; v < nv; ++v) {
            glm::vec3 p = mesh.position(v);
            Key k{bits(p.x), bits(p.y), bits(p.z)};
            auto [it, inserted] = seen.try_emplace(k, std::uint32_t(vertex_of_node_.size()));
            if (inserted) vertex_of_node_.push_back(std::uint32_t(v));
            node_of_vertex_[v] = it->second;
        }
    }
    node_count_ = vertex_of_node_.size();

    // Unique edges between nodes, weights 1/L² with L clamped below at a quarter of the
    // median edge length (degenerate slivers must not dominate the Laplacian).
    std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
    edges.reserve(mesh.index_count);
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t)
        for (int e = 0; e < 3; ++e) {
            std::uint32_t a = node_of_vertex_[mesh.indices[3 * t + e]];
            std::uint32_t b = node_of_vertex_[mesh.indices[3 * t + (e + 1) % 3]];
            if (a == b) continue;
            edges.emplace_back(std::min(a, b), std::max(a, b));
        }
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
    std::vector<float> lengths(edges.size());
    for (std::size_t e = 0; e < edges.size(); ++e)
        lengths[e] = glm::length(mesh.position(vertex_of_node_[edges[e].second]) -
                                 mesh.position(vertex_of_node_[edges[e].first]));
    float min_len = 0.0f;
    if (!lengths.empty()) {
        std::vector<float> sorted = lengths;
        std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
        min_len = 0.25f * sorted[sorted.size() / 2];
    }
    std::vector<std::uint32_t> degree(node_count_, 0);
    for (auto [a, b] : edges) ++degree[a], ++degree[b];
    adj_offsets_.assign(node_count_ + 1, 0);
    for (std::size_t n = 0; n < node_count_; ++n) adj_offsets_[n + 1] = adj_offsets_[n] + degree[n];
    adj_nodes_.resize(adj_offsets_.back());
    adj_weights_.resize(adj_offsets_.back());
    std::vector<std::uint32_t> fill(adj_offsets_.begin(), adj_offsets_.end() - 1);
    for (std::size_t e = 0; e < edges.size(); ++e) {
        float len = std::max(lengths[e], min_len);
        float w = len > 0.0f ? 1.0f / (len * len) : 0.0f;
        auto [a, b] = edges[e];
        adj_nodes_[fill[a]] = b, adj_weights_[fill[a]++] = w;
        adj_nodes_[fill[b]] = a, adj_weights_[fill[b]++] = w;
    }
    weight_sum_.assign(node_count_, 0.0f);
    for (std::size_t n = 0; n < node_count_; ++n)
        for (std::uint32_t i = adj_offsets_[n]; i < adj_offsets_[n + 1]; ++i) weight_sum_[n] += adj_weights_[i];

    // Rest area per node: a third of every triangle around it.
    area_.assign(node_count_, 0.0f);
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
        glm::vec3 a = mesh.position(mesh.indices[3 * t]), b = mesh.position(mesh.indices[3 * t + 1]),
                  c = mesh.position(mesh.indices[3 * t + 2]);
        float third = glm::length(glm::cross(b - a, c - a)) / 6.0f;
        for (int e = 0; e < 3; ++e) area_[node_of_vertex_[mesh.indices[3 * t + e]]] += third;
    }

    // The object's thickness for char oxidation: its thinnest extent, but not below a
    // thousandth of its largest (a single-sided plane would otherwise burn away at once).
    {
        Bounds b = bounds_of(mesh);
        glm::vec3 size = b.hi - b.lo;
        float largest = std::max({size.x, size.y, size.z});
        float thickness = std::max(std::min({size.x, size.y, size.z}), 1e-3f * largest);
        oxidation_rate_ = thickness > 0.0f ? 2.0f * params_.char_oxidation_speed / thickness : 0.0f;
    }

    igniter_nodes_.assign(node_count_, 0);
    for (std::uint32_t v : ignition_.vertices) igniter_nodes_[node_of_vertex_[v]] = 1;

    fuel0_.resize(node_count_);
    for (std::size_t n = 0; n < node_count_; ++n) {
        float u = float(hash32(vertex_of_node_[n] ^ hash32(seed_ + 0x9e3779b9U)) >> 8) /
                  float(1 << 24);  // [0, 1)
        fuel0_[n] = std::clamp(params_.initial_fuel * (1.0f + params_.fuel_noise * (2.0f * u - 1.0f)),
                               0.0f, 1.0f);
    }
    reset();
}

void BurnSim::reset() {
    T_.assign(node_count_, params_.ambient_temperature);
    fuel_ = fuel0_;
    burnt_.assign(node_count_, 0.0f);
    exposure_.assign(node_count_, 0.0f);
    igniter_.assign(node_count_, 0.0f);
    rate_.assign(node_count_, 0.0f);
    charred_.assign(node_count_, 0);
    node_world_.assign(node_count_, glm::vec3(0.0f));
    time_ = 0.0;
    stats_ = {};
    write_outputs();
}

void BurnSim::set_temperature(std::span<const float> temperature) {
    if (temperature.size() != vertex_count())
        throw Error("burn: " + std::to_string(temperature.size()) + " temperatures for " +
                    std::to_string(vertex_count()) + " vertices");
    for (std::size_t v = 0; v < temperature.size(); ++v)
        if (!(std::isfinite(temperature[v]) && temperature[v] > 0.0f))
            throw Error("burn: temperature " + std::to_string(temperature[v]) + " at vertex " +
                        std::to_string(v) + " is not finite and > 0 K");
    for (std::size_t n = 0; n < node_count_; ++n) T_[n] = temperature[vertex_of_node_[n]];
    write_outputs();
}

FieldsView BurnSim::fields() const {
    FieldsView f;
    f.temperature = temperature_out_.data();
    f.pyrolysis_rate = rate_out_.data();
    f.count = temperature_out_.size();
    f.domain = FieldDomain::per_vertex;
    return f;
}

void BurnSim::compute_exposure(std::span<const glm::vec3> world) {
    const BurnParams& p = params_;
    Bounds box;
    for (std::size_t n = 0; n < node_count_; ++n) {
        glm::vec3 x = world[vertex_of_node_[n]];
        if (!(finite(x.x) && finite(x.y) && finite(x.z)))
            throw Error("burn step: world position of vertex " + std::to_string(vertex_of_node_[n]) +
                        " is not finite");
        node_world_[n] = x;
        box.lo = glm::min(box.lo, x);
        box.hi = glm::max(box.hi, x);
    }

    // The igniter: the given vertices, or a flame at a world point (the nearest node when
    // none is within reach). Zero weight once it is out.
    const bool lit = time_ < double(ignition_.duration);
    if (!lit) {
        std::fill(igniter_.begin(), igniter_.end(), 0.0f);
    } else if (!ignition_.vertices.empty()) {
        for (std::size_t n = 0; n < node_count_; ++n) igniter_[n] = igniter_nodes_[n];
    } else {
        std::size_t nearest = 0;
        float nearest_d = std::numeric_limits<float>::infinity();
        bool any = false;
        for (std::size_t n = 0; n < node_count_; ++n) {
            float d = glm::length(node_world_[n] - ignition_.point) / ignition_.radius;
            igniter_[n] = d < 1.0f ? 1.0f - d * d : 0.0f;
            any |= d < 1.0f;
            if (d < nearest_d) nearest_d = d, nearest = n;
        }
        if (!any && node_count_ > 0) igniter_[nearest] = 1.0f;
    }

    // The plume grid: cells over the world box, spacing emitter_cell (z: at most
    // plume_drop, which the underside needs resolved), coarsened ×1.5 until at most
    // kMaxCells fill the box and at most kMaxOccupied hold nodes: the plume's cost is
    // bounded (points <= 8·kMaxOccupied, sources <= kMaxSources) whatever the mesh.
    constexpr double kMaxCells = 1 << 18;
    constexpr std::size_t kMaxOccupied = 2048, kMaxSources = 1024;
    const float cell = p.emitter_cell > 0.0f ? p.emitter_cell : 0.5f * p.plume_radius;
    glm::vec3 h(cell, cell, std::min(cell, p.plume_drop));
    const glm::vec3 extent = box.hi - box.lo;
    auto cells_along = [&](int a) { return std::floor(double(extent[a]) / double(h[a])) + 1.0; };
    std::uint32_t nx = 1, ny = 1, nz = 1;
    glm::vec3 inv_h(1.0f);
    auto cell_coords = [&](glm::vec3 x) {
        glm::vec3 f = (x - box.lo) * inv_h;
        return glm::uvec3(std::min(std::uint32_t(std::max(f.x, 0.0f)), nx - 1),
                          std::min(std::uint32_t(std::max(f.y, 0.0f)), ny - 1),
                          std::min(std::uint32_t(std::max(f.z, 0.0f)), nz - 1));
    };

    // Sources: burning nodes summed per cell (rate·area-weighted centroid), in node order.
    struct Source {
        glm::vec3 position;
        float weight;
        glm::uvec3 cell;
    };
    std::vector<std::uint32_t> touched, occupied;
    for (;; h *= 1.5f) {
        while (cells_along(0) * cells_along(1) * cells_along(2) > kMaxCells) h *= 1.25f;
        nx = std::uint32_t(cells_along(0)), ny = std::uint32_t(cells_along(1)), nz = std::uint32_t(cells_along(2));
        inv_h = 1.0f / h;
        const std::size_t cells = std::size_t(nx) * ny * nz;
        if (cell_weight_.size() < cells) {
            cell_weight_.resize(cells, 0.0f);
            cell_position_.resize(cells, glm::vec3(0.0f));
            cell_used_.resize(cells, 0);
        }
        // One pass: the cells holding nodes (flag 1: their corners get sums) and the
        // sources (flag 2), in node order.
        touched.clear(), occupied.clear();
        for (std::size_t n = 0; n < node_count_; ++n) {
            glm::uvec3 c = cell_coords(node_world_[n]);
            std::size_t i = (std::size_t(c.z) * ny + c.y) * nx + c.x;
            if (!(cell_used_[i] & 1)) cell_used_[i] |= 1, occupied.push_back(std::uint32_t(i));
            if (!(rate_[n] > 0.0f)) continue;
            if (!(cell_used_[i] & 2)) cell_used_[i] |= 2, touched.push_back(std::uint32_t(i));
            float w = rate_[n] * area_[n];
            cell_weight_[i] += w;
            cell_position_[i] += w * node_world_[n];
        }
        if (occupied.size() <= kMaxOccupied) break;
        for (std::uint32_t i : touched) cell_weight_[i] = 0.0f, cell_position_[i] = glm::vec3(0.0f);
        for (std::uint32_t i : occupied) cell_used_[i] = 0;
    }
    const std::size_t px = nx + 1, py = ny + 1;
    const std::size_t points = px * py * (nz + 1);
    std::sort(touched.begin(), touched.end());
    std::vector<Source> sources;
    for (std::uint32_t i : touched) {
        if (cell_weight_[i] > 0.0f)
            sources.push_back({cell_position_[i] / cell_weight_[i], cell_weight_[i],
                               glm::uvec3(i % nx, (i / nx) % ny, i / (std::size_t(nx) * ny))});
        cell_weight_[i] = 0.0f, cell_position_[i] = glm::vec3(0.0f);
    }
    for (std::uint32_t i : occupied) cell_used_[i] = 0;
    // Too many: merge into blocks of 2³, 4³, ... cells (sorted by block, so deterministic).
    for (std::uint32_t block = 2; sources.size() > kMaxSources; block *= 2) {
        auto key = [&](const Source& s) {
            return std::tuple(s.cell.z / block, s.cell.y / block, s.cell.x / block);
        };
        std::stable_sort(sources.begin(), sources.end(),
                         [&](const Source& a, const Source& b) { return key(a) < key(b); });
        std::vector<Source> merged;
        for (std::size_t i = 0; i < sources.size();) {
            Source m{glm::vec3(0.0f), 0.0f, sources[i].cell};
            std::size_t j = i;
            for (; j < sources.size() && key(sources[j]) == key(sources[i]); ++j) {
                m.position += sources[j].weight * sources[j].position;
                m.weight += sources[j].weight;
            }
            m.position /= m.weight;
            merged.push_back(m);
            i = j;
        }
        sources = std::move(merged);
    }
    stats_.plume_sources = int(sources.size());
    stats_.plume_points = 0;
    if (sources.empty()) {
        std::fill(exposure_.begin(), exposure_.end(), 0.0f);
        return;
    }
    // Strength clamped: exposure saturates long before, and the sums must stay finite.
    std::vector<float> strength(sources.size());
    for (std::size_t s = 0; s < sources.size(); ++s)
        strength[s] = std::min(p.plume_strength * sources[s].weight / p.plume_reference_rate, 1e6f);

    // Grid points: the corners of every cell that holds a node.
    if (point_sum_.size() < points) {
        point_sum_.resize(points, 0.0f);
        point_used_.resize(points, 0);
    }
    std::vector<std::uint32_t> point_list;
    for (std::uint32_t i : occupied) {
        std::size_t x = i % nx, y = (i / nx) % ny, z = i / (std::size_t(nx) * ny);
        for (int corner = 0; corner < 8; ++corner) {
            std::size_t q = ((z + (corner >> 2)) * py + y + ((corner >> 1) & 1)) * px + x + (corner & 1);
            if (!point_used_[q]) point_used_[q] = 1, point_list.push_back(std::uint32_t(q));
        }
    }
    stats_.plume_points = int(point_list.size());

    // ΣK per point, sources in a fixed order: deterministic whatever the thread count.
    const float w0 = p.plume_radius;
    const float max_rise = 6.0f * p.plume_rise, max_drop = 6.0f * p.plume_drop;
    parallel_for(point_list.size(), p.threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t k = begin; k < end; ++k) {
            std::size_t q = point_list[k];
            glm::vec3 x = box.lo + h * glm::vec3(float(q % px), float((q / px) % py), float(q / (px * py)));
            float sum = 0.0f;
            for (std::size_t s = 0; s < sources.size(); ++s) {
                glm::vec3 d = x - sources[s].position;
                float rh2 = d.x * d.x + d.y * d.y;
                if (d.z >= 0.0f) {
                    if (d.z > max_rise) continue;
                    float w = w0 + p.plume_spread * d.z;
                    if (rh2 > 9.0f * w * w) continue;
                    float ratio = w0 / w;
                    sum += strength[s] * std::exp(-d.z / p.plume_rise - rh2 / (2.0f * w * w)) * ratio * ratio;
                } else {
                    if (-d.z > max_drop || rh2 > 9.0f * w0 * w0) continue;
                    sum += strength[s] * std::exp(d.z / p.plume_drop - rh2 / (2.0f * w0 * w0));
                }
            }
            point_sum_[q] = sum;
        }
    });

    // Per node: trilinear in its cell.
    parallel_for(node_count_, p.threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t n = begin; n < end; ++n) {
            glm::uvec3 c = cell_coords(node_world_[n]);
            glm::vec3 t = glm::clamp((node_world_[n] - box.lo) * inv_h - glm::vec3(c), 0.0f, 1.0f);
            std::size_t q = (std::size_t(c.z) * py + c.y) * px + c.x;
            auto at = [&](std::size_t dx, std::size_t dy, std::size_t dz) {
                return point_sum_[q + (dz * py + dy) * px + dx];
            };
            float x00 = at(0, 0, 0) + t.x * (at(1, 0, 0) - at(0, 0, 0));
            float x10 = at(0, 1, 0) + t.x * (at(1, 1, 0) - at(0, 1, 0));
            float x01 = at(0, 0, 1) + t.x * (at(1, 0, 1) - at(0, 0, 1));
            float x11 = at(0, 1, 1) + t.x * (at(1, 1, 1) - at(0, 1, 1));
            float y0 = x00 + t.y * (x10 - x00), y1 = x01 + t.y * (x11 - x01);
            exposure_[n] = one_minus_exp_neg(std::max(y0 + t.z * (y1 - y0), 0.0f));
        }
    });
    for (std::uint32_t q : point_list) point_used_[q] = 0;
}

void BurnSim::react(float dt) {
    const BurnParams& p = params_;
    const int substeps = int(std::min<double>(p.max_substeps, std::max(1.0, std::ceil(double(dt) / p.reaction_step))));
    const double h = double(dt) / substeps;
    const double Ta = p.ambient_temperature, Tign = p.ignition_temperature, F = p.flame_temperature,
                 Ti = ignition_.temperature;
    const double cool = p.cooling_rate, cool_step = std::exp(-cool * double(dt));
    const double ox = oxidation_rate_;
    const double t_start = time_, duration = ignition_.duration;
    stats_.substeps = substeps;
    std::atomic<bool> ignited{false};
    parallel_for(node_count_, p.threads, [&](std::size_t begin, std::size_t end) {
        bool any = false;
        std::vector<std::uint32_t> slow;
        for (std::size_t n = begin; n < end; ++n) {
            const double T = T_[n];
            const double E = exposure_[n], I = igniter_[n];
            if (!(I > 0.0) && T < Tign && T < F) {
                // No igniter, below ignition: flame and cooling relax T monotonically toward
                // Teq <= F, exactly. If T is still below ignition at the end of the step it
                // never ignited: the whole step is that one relaxation.
                const double rf = p.flame_heat_transfer * E, r = rf + cool;
                const double Teq = r > 0.0 ? (rf * F + cool * Ta) / r : T;
                const double T_end = Teq + (T - Teq) * (rf > 0.0 ? double(fast_exp(-float(r * dt))) : cool_step);
                if (T_end < Tign) {
                    T_[n] = float(T_end);
                    rate_[n] = 0.0f;
                    continue;
                }
            }
            slow.push_back(std::uint32_t(n));
        }
        // The rest substep by substep, all of them in the inner loop: independent chains the
        // CPU overlaps (one node's substeps alone are a long dependency chain).
        // Float, branch-free; rates clamped to 1e30/s so sums and products stay finite.
        const std::size_t m = slow.size();
        std::vector<float> T(m), fuel(m), burnt(m), charred(m), E(m), I(m), ignited_at(m, 0.0f);
        for (std::size_t j = 0; j < m; ++j) {
            const std::uint32_t n = slow[j];
            T[j] = T_[n], fuel[j] = fuel_[n], burnt[j] = burnt_[n], charred[j] = charred_[n];
            E[j] = std::min(p.flame_heat_transfer * exposure_[n], 1e30f);
            I[j] = std::min(ignition_.heat_transfer * igniter_[n], 1e30f);
        }
        const float hf = float(h), Tignf = float(Tign), Ff = float(F), Tif = float(Ti), Taf = float(Ta);
        const float coolf = std::min(float(cool), 1e30f), oxf = std::min(float(ox), 1e30f);
        const float Ea = p.activation_energy, R = p.gas_constant, A = p.pre_exponential, Q = p.combustion_heat;
        const float char_fuel = p.char_fuel, inv_glow = F > Tign ? float(1.0 / (F - Tign)) : 0.0f;
        for (int s = 0; s < substeps; ++s) {
            const float lit = float(std::clamp((duration - (t_start + s * h)) / h, 0.0, 1.0));
            for (std::size_t j = 0; j < m; ++j) {
                float t = T[j], f = fuel[j];
                // Pyrolysis, exact for fixed T; its heat never lifts T past the flame.
                const bool burns = (t >= Tignf) & (charred[j] == 0.0f) & (f > 0.0f);
                const float k = std::min(A * fast_exp(-Ea / (R * t)), 1e30f);
                const float df = burns ? f * one_minus_exp_neg(k * hf) : 0.0f;
                f -= df;
                t = burns ? std::min(t + Q * df, std::max(t, Ff)) : t;
                charred[j] = burns & (f <= char_fuel) ? 1.0f : charred[j];
                ignited_at[j] = t >= Tignf ? 1.0f : ignited_at[j];
                // Flame, igniter (while lit in this substep) and cooling:
                // dT/dt = Σ r_k (T_k − T), exact.
                const float rf = t < Ff ? E[j] : 0.0f, ri = t < Tif ? I[j] * lit : 0.0f;
                const float r = rf + ri + coolf;
                const float inv_r = 1.0f / std::max(r, 1e-30f);  // r = 0: exp(0) = 1 keeps t
                const float Teq = (rf * inv_r) * Ff + (ri * inv_r) * Tif + (coolf * inv_r) * Taf;
                t = Teq + (t - Teq) * fast_exp(-r * hf);
                // Hot char oxidises, faster the hotter it glows.
                const float glow = inv_glow > 0.0f ? std::min((t - Tignf) * inv_glow, 1.0f) : 1.0f;
                const bool oxidises = (charred[j] != 0.0f) & (t > Tignf);
                burnt[j] = oxidises ? 1.0f - (1.0f - burnt[j]) * fast_exp(-oxf * glow * hf) : burnt[j];
                T[j] = t;
                fuel[j] = f;
            }
        }
        for (std::size_t j = 0; j < m; ++j) {
            const std::uint32_t n = slow[j];
            any |= ignited_at[j] != 0.0f || T[j] >= Tignf;
            rate_[n] = float((double(fuel_[n]) - double(fuel[j])) / double(dt));
            T_[n] = T[j];
            fuel_[n] = fuel[j];
            burnt_[n] = burnt[j];
            charred_[n] = charred[j] != 0.0f;
        }
        if (any) ignited.store(true, std::memory_order_relaxed);
    });
    stats_.ever_ignited = stats_.ever_ignited || ignited.load();
}

void BurnSim::diffuse(float dt) {
    const BurnParams& p = params_;
    const int sweeps = p.diffusion_iterations;
    stats_.diffusion_iterations = sweeps;
    if (p.diffusivity == 0.0f) return;
    // Backward Euler, (I + a·L)·x = b with b the current T: Jacobi from x = b. Each sweep
    // sets x_i = (1 − α_i)·b_i + α_i·(Σ_j w_ij x_j / d_i), d_i = Σ_j w_ij,
    // α_i = a·d_i/(1 + a·d_i): a convex combination, so x stays within [min b, max b] for any
    // a. The coefficients depend on dt only: rebuilt when it changes (in double: a·d may
    // not fit a float).
    if (dt != diffusion_dt_) {
        const double a = double(p.diffusivity) * double(dt);
        self_coef_.resize(node_count_);
        sweep_weights_.resize(adj_weights_.size());
        for (std::size_t n = 0; n < node_count_; ++n) {
            const double d = weight_sum_[n], ad = a * d, alpha = d > 0.0 ? ad / (1.0 + ad) : 0.0;
            self_coef_[n] = float(1.0 - alpha);
            for (std::uint32_t i = adj_offsets_[n]; i < adj_offsets_[n + 1]; ++i)
                sweep_weights_[i] = float(alpha * double(adj_weights_[i]) / d);
        }
        diffusion_dt_ = dt;
    }
    iter_a_.resize(node_count_);
    iter_b_.resize(node_count_);
    const float* src = T_.data();
    for (int k = 0; k < sweeps; ++k) {
        float* dst = (k % 2 == 0 ? iter_a_ : iter_b_).data();
        parallel_for(node_count_, p.threads, [&](std::size_t begin, std::size_t end) {
            for (std::size_t n = begin; n < end; ++n) {
                float acc = self_coef_[n] * T_[n];
                for (std::uint32_t i = adj_offsets_[n]; i < adj_offsets_[n + 1]; ++i)
                    acc += sweep_weights_[i] * src[adj_nodes_[i]];
                dst[n] = acc;
            }
        });
        src = dst;
    }
    std::copy(src, src + node_count_, T_.begin());
}

void BurnSim::step(std::span<const glm::vec3> world, float dt) {
    if (!(dt > 0.0f) || !std::isfinite(dt)) throw Error("burn step: dt must be > 0 and finite");
    if (world.size() != vertex_count())
        throw Error("burn step: " + std::to_string(world.size()) + " world positions for " +
                    std::to_string(vertex_count()) + " vertices");
    compute_exposure(world);
    react(dt);
    diffuse(dt);
    time_ += double(dt);
    finish_step();
}

void BurnSim::finish_step() {
    // Every state value finite, or an error naming it: a NaN must never reach the output
    // silently (and the max below propagates one rather than dropping it).
    std::size_t burning = 0, charred = 0;
    double fuel_sum = 0.0, burnt_sum = 0.0;
    float max_t = -std::numeric_limits<float>::infinity();
    for (std::size_t n = 0; n < node_count_; ++n) {
        const float t = T_[n], f = fuel_[n], b = burnt_[n];
        if (!std::isfinite(t + f + b)) {
            const char* what = !std::isfinite(t) ? "temperature" : !std::isfinite(f) ? "fuel" : "burnt_away";
            throw Error(std::string("burn: ") + what + " became non-finite at vertex " +
                        std::to_string(vertex_of_node_[n]));
        }
        if (!(t <= max_t)) max_t = t;
        burning += rate_[n] > 0.0f;
        charred += charred_[n];
        fuel_sum += f;
        burnt_sum += b;
    }
    stats_.max_temperature = max_t;
    stats_.burning_fraction = float(double(burning) / double(node_count_));
    stats_.charred_fraction = float(double(charred) / double(node_count_));
    stats_.fuel_left = float(fuel_sum / double(node_count_));
    stats_.burnt_away_fraction = float(burnt_sum / double(node_count_));
    write_outputs();
}

void BurnSim::write_outputs() {
    const std::size_t nv = node_of_vertex_.size();
    temperature_out_.resize(nv);
    rate_out_.resize(nv);
    fuel_out_.resize(nv);
    burnt_out_.resize(nv);
    charred_out_.resize(nv);
    parallel_for(nv, params_.threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t v = begin; v < end; ++v) {
            std::uint32_t n = node_of_vertex_[v];
            temperature_out_[v] = T_[n];
            rate_out_[v] = rate_[n];
            fuel_out_[v] = fuel_[n];
            burnt_out_[v] = burnt_[n];
            charred_out_[v] = charred_[n];
        }
    });
}

}  // namespace simffd::burn
