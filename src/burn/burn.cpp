// The built-in burning simulation; see burn.hpp for the model.
#include <burn/burn.hpp>

#include <algorithm>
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

glm::vec3 match_ignition_point(const MeshView& mesh) {
    Bounds b = bounds_of(mesh);
    glm::vec3 size = b.hi - b.lo, c = 0.5f * (b.lo + b.hi);
    int axis = size.x >= size.y && size.x >= size.z ? 0 : (size.y >= size.z ? 1 : 2);
    c[axis] = b.hi[axis];
    return c;
}

glm::vec3 sheet_ignition_point(const MeshView& mesh) {
    Bounds b = bounds_of(mesh);
    return {b.lo.x, b.lo.y, 0.5f * (b.lo.z + b.hi.z)};
}

BurnSim::BurnSim(const MeshView& mesh, const BurnParams& params, const Ignition& ignition,
                 std::uint32_t seed)
    : params_(params), ignition_(ignition), seed_(seed) {
    validate_mesh(mesh);
    validate_burn_params(params);
    validate_ignition(ignition);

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
    // median edge length (degenerate slivers must not force millions of substeps).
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
    max_weight_sum_ = 0.0f;
    for (std::size_t n = 0; n < node_count_; ++n) {
        float s = 0.0f;
        for (std::uint32_t i = adj_offsets_[n]; i < adj_offsets_[n + 1]; ++i) s += adj_weights_[i];
        max_weight_sum_ = std::max(max_weight_sum_, s);
    }

    // Rest area per node: a third of every triangle around it.
    area_.assign(node_count_, 0.0f);
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
        glm::vec3 a = mesh.position(mesh.indices[3 * t]), b = mesh.position(mesh.indices[3 * t + 1]),
                  c = mesh.position(mesh.indices[3 * t + 2]);
        float third = glm::length(glm::cross(b - a, c - a)) / 6.0f;
        for (int e = 0; e < 3; ++e) area_[node_of_vertex_[mesh.indices[3 * t + e]]] += third;
    }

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
    T_scratch_.assign(node_count_, 0.0f);
    fuel_ = fuel0_;
    exposure_.assign(node_count_, 0.0f);
    igniter_.assign(node_count_, 0.0f);
    rate_.assign(node_count_, 0.0f);
    charred_.assign(node_count_, 0);
    node_world_.assign(node_count_, glm::vec3(0.0f));
    time_ = 0.0;
    stats_ = {};
    write_outputs(rate_);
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
    for (std::size_t n = 0; n < node_count_; ++n) node_world_[n] = world[vertex_of_node_[n]];

    // Sources: burning nodes clustered in world cells (rate-weighted centroid, summed
    // strength), accumulated in node order, sorted by cell: deterministic.
    const float cell = p.emitter_cell > 0.0f ? p.emitter_cell : 0.5f * p.plume_radius;
    struct Source {
        glm::vec3 position;
        float strength;
    };
    std::vector<std::pair<std::tuple<int, int, int>, std::uint32_t>> keyed;
    for (std::size_t n = 0; n < node_count_; ++n) {
        if (rate_[n] <= 0.0f) continue;
        glm::vec3 q = glm::floor(node_world_[n] / cell);
        keyed.push_back({{int(q.x), int(q.y), int(q.z)}, std::uint32_t(n)});
    }
    std::sort(keyed.begin(), keyed.end());
    std::vector<Source> sources;
    for (std::size_t i = 0; i < keyed.size();) {
        std::size_t j = i;
        glm::vec3 weighted(0.0f);
        float total = 0.0f;
        for (; j < keyed.size() && keyed[j].first == keyed[i].first; ++j) {
            float r = rate_[keyed[j].second] * area_[keyed[j].second];
            weighted += r * node_world_[keyed[j].second];
            total += r;
        }
        if (total > 0.0f)
            sources.push_back({weighted / total, p.plume_strength * total / p.plume_reference_rate});
        i = j;
    }

    const float w0 = p.plume_radius;
    const float max_rise = 6.0f * p.plume_rise, max_drop = 6.0f * p.plume_drop;
    parallel_for(node_count_, p.threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t n = begin; n < end; ++n) {
            glm::vec3 x = node_world_[n];
            float sum = 0.0f;
            for (const Source& s : sources) {
                glm::vec3 d = x - s.position;
                float rh2 = d.x * d.x + d.y * d.y;
                if (d.z >= 0.0f) {
                    if (d.z > max_rise) continue;
                    float w = w0 + p.plume_spread * d.z;
                    if (rh2 > 9.0f * w * w) continue;
                    float ratio = w0 / w;
                    sum += s.strength * std::exp(-d.z / p.plume_rise - rh2 / (2.0f * w * w)) *
                           ratio * ratio;
                } else {
                    if (-d.z > max_drop || rh2 > 9.0f * w0 * w0) continue;
                    sum += s.strength * std::exp(d.z / p.plume_drop - rh2 / (2.0f * w0 * w0));
                }
            }
            exposure_[n] = 1.0f - std::exp(-sum);
        }
    });

    // The igniter: a flame held at a fixed world point for its duration.
    const bool lit = time_ < double(ignition_.duration);
    for (std::size_t n = 0; n < node_count_; ++n) {
        float d = glm::length(node_world_[n] - ignition_.point) / ignition_.radius;
        igniter_[n] = lit && d < 1.0f ? 1.0f - d * d : 0.0f;
    }
}

void BurnSim::step(std::span<const glm::vec3> world, float dt) {
    if (!(dt > 0.0f) || !std::isfinite(dt)) throw Error("burn step: dt must be > 0 and finite");
    if (world.size() != vertex_count())
        throw Error("burn step: " + std::to_string(world.size()) + " world positions for " +
                    std::to_string(vertex_count()) + " vertices");
    const BurnParams& p = params_;
    compute_exposure(world);

    // Reaction steps of at most reaction_step seconds, each with enough explicit diffusion
    // substeps to be stable.
    const int reactions = std::max(1, int(std::min<double>(p.max_substeps,
                                                           std::ceil(double(dt) / p.reaction_step))));
    const float hr = dt / float(reactions);
    const float kappa_max = p.diffusivity * max_weight_sum_;
    int diffusions = 0;
    if (kappa_max > 0.0f)
        diffusions = std::max(1, int(std::min<double>(std::max(1, p.max_substeps / reactions),
                                                      std::ceil(double(hr) * kappa_max / p.stability))));
    const float hd = diffusions > 0 ? hr / float(diffusions) : 0.0f;
    const float flame_k = p.flame_heat_transfer * hr, ign_k = ignition_.heat_transfer * hr;
    const float cool = 1.0f - std::exp(-p.cooling_rate * hr);
    std::vector<float> fuel_before = fuel_;

    for (int r = 0; r < reactions; ++r) {
        for (int s = 0; s < diffusions; ++s) {
            // Jacobi: T_scratch from T, then swap. Serial: a substep is far too short to
            // pay for starting threads.
            for (std::size_t n = 0; n < node_count_; ++n) {
                float acc = 0.0f, t = T_[n];
                for (std::uint32_t i = adj_offsets_[n]; i < adj_offsets_[n + 1]; ++i)
                    acc += adj_weights_[i] * (T_[adj_nodes_[i]] - t);
                T_scratch_[n] = t + hd * p.diffusivity * acc;
            }
            std::swap(T_, T_scratch_);
        }
        // Local processes per node; exponential updates are stable for any step.
        parallel_for(node_count_, p.threads, [&](std::size_t begin, std::size_t end) {
            for (std::size_t n = begin; n < end; ++n) {
                float t = T_[n];
                if (!charred_[n] && t >= p.ignition_temperature && fuel_[n] > 0.0f) {
                    float rate = p.pre_exponential *
                                 std::exp(-p.activation_energy / (p.gas_constant * t)) * fuel_[n];
                    float burnt = std::min(fuel_[n], rate * hr);
                    fuel_[n] -= burnt;
                    t += p.combustion_heat * burnt;
                    if (fuel_[n] <= p.char_fuel) charred_[n] = 1;
                }
                if (exposure_[n] > 0.0f && t < p.flame_temperature)
                    t += (p.flame_temperature - t) * (1.0f - std::exp(-flame_k * exposure_[n]));
                if (igniter_[n] > 0.0f && t < ignition_.temperature)
                    t += (ignition_.temperature - t) * (1.0f - std::exp(-ign_k * igniter_[n]));
                t += (p.ambient_temperature - t) * cool;
                T_[n] = t;
            }
        });
    }
    const int substeps = reactions * std::max(diffusions, 1);
    for (std::size_t n = 0; n < node_count_; ++n) rate_[n] = (fuel_before[n] - fuel_[n]) / dt;
    time_ += double(dt);

    stats_ = {};
    stats_.substeps = substeps;
    std::size_t burning = 0, charred = 0;
    double fuel_sum = 0.0;
    for (std::size_t n = 0; n < node_count_; ++n) {
        stats_.max_temperature = std::max(stats_.max_temperature, T_[n]);
        burning += rate_[n] > 0.0f;
        charred += charred_[n];
        fuel_sum += fuel_[n];
    }
    if (node_count_ > 0) {
        stats_.burning_fraction = float(double(burning) / double(node_count_));
        stats_.charred_fraction = float(double(charred) / double(node_count_));
        stats_.fuel_left = float(fuel_sum / double(node_count_));
    }
    write_outputs(rate_);
}

void BurnSim::write_outputs(std::span<const float> step_rate) {
    const std::size_t nv = node_of_vertex_.size();
    temperature_out_.resize(nv);
    rate_out_.resize(nv);
    fuel_out_.resize(nv);
    charred_out_.resize(nv);
    for (std::size_t v = 0; v < nv; ++v) {
        std::uint32_t n = node_of_vertex_[v];
        temperature_out_[v] = T_[n];
        rate_out_[v] = step_rate[n];
        fuel_out_[v] = fuel_[n];
        charred_out_[v] = charred_[n];
    }
}

}  // namespace simffd::burn
