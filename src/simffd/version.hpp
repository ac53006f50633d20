#pragma once

#include <simffd/export.hpp>

namespace simffd {
// "MAJOR.MINOR.PATCH" of the library.
SIMFFD_API const char* version_string();
}  // namespace simffd
