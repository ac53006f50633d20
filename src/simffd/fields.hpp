// Simulation values in, proxy-face values out: the per-face averaging stage (docs/design.md §3).
#pragma once

#include <cstddef>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <simffd/binding.hpp>
#include <simffd/export.hpp>
#include <simffd/mesh.hpp>

namespace simffd {

enum class FieldDomain { per_vertex, per_triangle };

// Temperature T (kelvin) and pyrolysis rate dP/dt (fraction of fuel per second), one value
// per vertex or per triangle. NaN/Inf values are "no data": the triangle is left out of its
// face's average (a face left with nothing is empty), so they never reach the output.
//
// Thread safety: a non-owning view (plain data); concurrent reads are safe, and so is
// concurrent use by simffd calls, which only read through it. The viewed arrays must not
// change during a call that reads them.
struct FieldsView {
    const float* temperature = nullptr;
    const float* pyrolysis_rate = nullptr;
    std::size_t count = 0;
    FieldDomain domain = FieldDomain::per_vertex;
};

// Throws simffd::Error when a pointer is null or `count` is not the mesh's vertex (or
// triangle) count.
SIMFFD_API void validate_fields(const FieldsView& fields, const MeshView& mesh);

// Per proxy face (T, dP/dt, total area, 0): the area-weighted means; area 0 marks an empty
// face (T and dP/dt are then 0). Sums in the fixed order of FaceBins' blocks (a lane
// split and a pairwise tree per block, then the same per face: binding.hpp), exactly the
// additions the Vulkan kernels make, so it is deterministic and independent of `threads`
// (0: hardware concurrency), which only splits the blocks and faces between threads.
SIMFFD_API void average_faces(const FaceBins& bins, const MeshView& mesh, const FieldsView& fields,
                              std::vector<glm::vec4>& face_values, int threads = 0);

}  // namespace simffd
