// libFuzzer target: the URDF loader (urdfdom parse, then our model building, then forward
// kinematics and Jacobians at the zero posture). Every bad input must end in retarget::Error;
// any other exception, crash, hang, leak or sanitizer report is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "model_checks.hpp"
#include "retarget/model/urdf.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  const std::string xml(reinterpret_cast<const char*>(bytes), size);
  try {
    retarget::fuzz::exercise(
        retarget::loadUrdfString(xml, retarget::Base::Floating, "<fuzz urdf>"));
  } catch (const retarget::Error&) {
    // The documented outcome for bad input.
  }
  return 0;
}
