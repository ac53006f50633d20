#include <simffd/version.hpp>
namespace simffd {
const char* version_string() { return SIMFFD_VERSION; }
}  // namespace simffd
