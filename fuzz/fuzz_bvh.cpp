// libFuzzer target: the BVH reader (hierarchy, channels, skeleton profiles, forward kinematics,
// angular velocities by differences). Bad input must end in retarget::Error; a motion that is
// returned must be sound (motion_checks.hpp).
#include <cstddef>
#include <cstdint>
#include <string>

#include "motion_checks.hpp"
#include "retarget/io/bvh.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(bytes), size);
  try {
    retarget::fuzz::requireSound(retarget::readBvhString(text, "<fuzz bvh>"));
  } catch (const retarget::Error&) {
  }
  return 0;
}
