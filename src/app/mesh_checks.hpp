// Checks of a mesh file made before it is imported (mesh_io.cpp): internal to the app.
#pragma once

#include <cstdint>
#include <string>

namespace simffd::app {

// The file's extension, lower case, with the dot ("" when none).
std::string lower_extension(const std::string& path);

// Throws simffd::Error "mesh file 'PATH' is malformed: WHY".
[[noreturn]] void malformed(const std::string& path, const std::string& why);

// Throws simffd::Error when an OFF or PLY header promises more vertices or faces than a
// file of `file_size` bytes can hold, or an ASCII PLY holds fewer elements than it promises.
void check_header_counts(const std::string& path, std::uintmax_t file_size);

}  // namespace simffd::app
