#pragma once

namespace simffd {
// "MAJOR.MINOR.PATCH" of the library.
const char* version_string();
}  // namespace simffd
