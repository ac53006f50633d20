#include <simffd/relax.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include <simffd/detail/parallel.hpp>
#include <simffd/detail/shared_math.hpp>
#include <simffd/error.hpp>

namespace simffd {

void validate_relax_params(const RelaxParams& p) {
    if (!(std::isfinite(p.tau) && p.tau >= 0.0f))
        throw Error("relax: tau must be >= 0 and finite, got " + std::to_string(p.tau));
    if (!(p.omega > 0.0f && p.omega < 2.0f))
        throw Error("relax: omega must be within (0, 2), got " + std::to_string(p.omega));
    if (p.iterations < 1 || p.iterations > 4096)
        throw Error("relax: iterations must be within 1..4096, got " + std::to_string(p.iterations));
}

void relax_iteration(const Springs& s, std::span<const std::uint8_t> pinned,
                     std::span<const glm::vec3> in, std::span<glm::vec3> out,
                     const RelaxParams& p, int threads) {
    const std::size_t n = s.offsets.size() - 1;
    if (in.size() != n || out.size() != n || (!pinned.empty() && pinned.size() != n))
        throw Error("relax: position/pin arrays do not match the springs' vertex count");
    auto is_pinned = [&](std::size_t v) { return !pinned.empty() && pinned[v] != 0; };
    detail::parallel_for(n, threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t v = begin; v < end; ++v) {
            if (is_pinned(v)) {
                out[v] = in[v];
                continue;
            }
            glm::vec4 sum(0.0f);
            for (std::uint32_t e = s.offsets[v]; e < s.offsets[v + 1]; ++e) {
                const std::uint32_t u = s.neighbours[e];
                sum += shared::simffd_spring_correction(in[v], in[u], s.rest_lengths[e], p.tau,
                                                        is_pinned(u));
            }
            out[v] = shared::simffd_relaxed_position(in[v], sum, p.omega);
        }
    });
}

void relax(const Springs& s, std::span<const std::uint8_t> pinned,
           std::vector<glm::vec3>& positions, const RelaxParams& p, int threads) {
    validate_relax_params(p);
    std::vector<glm::vec3> other(positions.size());
    for (int it = 0; it < p.iterations; ++it) {
        relax_iteration(s, pinned, positions, other, p, threads);
        positions.swap(other);
    }
}

float max_stretch(const Springs& s, std::span<const glm::vec3> x) {
    float worst = 0.0f;
    for (std::size_t e = 0; e < s.edges.size(); ++e)
        worst = std::max(worst, glm::length(x[s.edges[e].y] - x[s.edges[e].x]) / s.edge_rest_lengths[e]);
    return worst;
}

}  // namespace simffd
