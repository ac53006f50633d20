// Mesh files in and out: any triangle mesh assimp reads (OBJ, PLY, STL, OFF, glTF, ...),
// and OBJ out for exported frames.
#pragma once

#include <cstddef>
#include <span>
#include <string>

#include <glm/glm.hpp>

#include <simffd/mesh.hpp>

namespace simffd::app {

// Limits on importing one mesh file: the import runs in a child process, so a malformed
// file that makes the importer hang, crash or allocate without bound becomes an Error.
// The child dies with the thread that started it (PR_SET_PDEATHSIG: a killed CLI leaves no
// importer behind) and has a CPU-time limit of its own, the deadline rounded up plus 1 s.
struct ImportLimits {
    double timeout_seconds = 120.0;  // wall-clock deadline
    std::size_t memory_bytes = std::size_t(8) << 30;  // address-space limit of the child
};

// The default limits, with the deadline from the environment variable SIMFFD_IMPORT_TIMEOUT
// (seconds, in (0, 86400]) when it is set; throws simffd::Error naming the variable for a
// value that is not such a number.
ImportLimits import_limits_from_environment();

// Loads every triangle of every mesh in the file (node transforms applied, polygons
// triangulated, identical vertices joined, points and lines dropped) as one mesh with
// smooth normals. Throws simffd::Error with the file name and the reason for a missing,
// unreadable, malformed or empty file, or one that simffd::validate_mesh rejects; among
// them: a NaN/Inf or beyond-±1e15 position (naming the first, its mesh and face), a file
// of zero-area triangles only (naming the first), an ASCII PLY holding fewer elements or
// values than its header promises, header counts beyond the file's size, and any triangle
// the import would drop (degenerate triangles are kept, not dropped).
Mesh load_mesh(const std::string& path, const ImportLimits& limits = {});

// Scales uniformly so the longest bounding-box extent is `longest` and moves the box
// centre to `center`.
void normalize_mesh(Mesh& mesh, float longest, glm::vec3 center);

// Wavefront OBJ text: v, vn, f (1-based, v//vn).
std::string obj_text(std::span<const glm::vec3> positions, std::span<const glm::vec3> normals,
                     std::span<const std::uint32_t> indices);

// Reads back what obj_text writes (v and f lines; tests).
Mesh parse_obj(const std::string& text);

}  // namespace simffd::app
