// libFuzzer target: the MJCF reader (tinyxml2 parse, default classes, the tree walk, geom
// inertia, equalities), then our model building, forward kinematics, Jacobians and the CoM at
// the zero posture. Every bad input must end in retarget::Error; any other exception, crash,
// hang, leak or sanitizer report is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "model_checks.hpp"
#include "retarget/model/mjcf.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  const std::string xml(reinterpret_cast<const char*>(bytes), size);
  try {
    const retarget::MjcfDescription d = retarget::mjcfDescriptionFromString(xml, "<fuzz mjcf>");
    retarget::fuzz::exercise(retarget::buildModel(d.description, d.base));
  } catch (const retarget::Error&) {
    // The documented outcome for bad input.
  }
  return 0;
}
