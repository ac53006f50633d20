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

#include "burn_detail.hpp"

namespace simffd::burn {

using namespace detail;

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
        if (params_.heating_only) fuel0_[n] = 0.0f;  // nothing to burn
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
