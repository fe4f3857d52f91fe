#pragma once
// The one exception type of the library. Set-up code (model building, file loading) throws it
// with a message that names the file, link, joint or key at fault; the per-tick code never
// throws and reports a status instead.

#include <stdexcept>
#include <string>

namespace retarget {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace retarget
