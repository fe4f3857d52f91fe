// libFuzzer target: the MVNX reader. Bad input must end in retarget::Error; a motion that is
// returned must be sound (finite, unit quaternions: motion_checks.hpp).
#include <cstddef>
#include <cstdint>
#include <string>

#include "motion_checks.hpp"
#include "retarget/io/mvnx.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  const std::string xml(reinterpret_cast<const char*>(bytes), size);
  try {
    retarget::fuzz::requireSound(retarget::readMvnxString(xml, "<fuzz mvnx>"));
  } catch (const retarget::Error&) {
  }
  return 0;
}
