// simffd's one error type: every precondition the library checks throws simffd::Error
// with a message that names the problem and, where there is one, the first bad index.
#pragma once

#include <stdexcept>
#include <string>

#include <simffd/export.hpp>

namespace simffd {

// Thread safety: as std::runtime_error (immutable once thrown).
class SIMFFD_API Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

}  // namespace simffd
