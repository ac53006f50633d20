// Strain-limiting relaxation (paper §5 "relaxation step"; docs/design.md §6): Jacobi iterations
// that pull springs stretched past (1+τ)·L0 back, gathered per vertex, two buffers.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/binding.hpp>
#include <simffd/export.hpp>

namespace simffd {

// Thread safety: plain data with no hidden state; concurrent reads are safe, a write must
// not overlap any other access.
struct RelaxParams {
    float tau = 0.1f;       // allowed stretch: springs act only when L > (1+τ)·L0
    float omega = 1.0f;     // Jacobi scale, in (0, 2)
    int iterations = 16;    // K, 1..4096
};

SIMFFD_API void validate_relax_params(const RelaxParams& params);

// One Jacobi iteration: `out` = `in` moved by ω × the mean correction over each vertex's
// active springs (half each end; all of it when the other end is pinned). Pinned vertices
// (pinned[v] != 0; `pinned` may be empty) never move.
SIMFFD_API void relax_iteration(const Springs& springs, std::span<const std::uint8_t> pinned,
                                std::span<const glm::vec3> in, std::span<glm::vec3> out,
                                const RelaxParams& params, int threads = 0);

// K iterations, ping-pong; `positions` is replaced by the result.
SIMFFD_API void relax(const Springs& springs, std::span<const std::uint8_t> pinned,
                      std::vector<glm::vec3>& positions, const RelaxParams& params, int threads = 0);

// max over springs of L / L0.
SIMFFD_API float max_stretch(const Springs& springs, std::span<const glm::vec3> positions);

}  // namespace simffd
