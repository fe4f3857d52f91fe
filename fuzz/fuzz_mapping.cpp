// libFuzzer target: mapping files, parsed and then resolved against the shipped humanoid and a
// short procedural motion (link and segment names, calibration poses and windows, joint
// overrides). Bad input must end in retarget::Error; a resolved map must have finite rotations,
// finite non-negative weights and positive gains.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "retarget/generators/human_motion.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/model/urdf.hpp"

namespace {

struct Fixture {
  retarget::Model floating = retarget::loadUrdf(
      RETARGET_SOURCE_DIR "/models/retarget_humanoid.urdf", retarget::Base::Floating);
  retarget::Model fixed = retarget::loadUrdf(RETARGET_SOURCE_DIR "/models/retarget_humanoid.urdf",
                                             retarget::Base::Fixed);
  retarget::Motion motion = retarget::ProceduralHumanMotion{}.record(0.05, 100.0);
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  static const Fixture fixture;
  const std::string text(reinterpret_cast<const char*>(bytes), size);
  try {
    const retarget::MappingFile file = retarget::parseMapping(text, "<fuzz mapping>");
    const retarget::LinkMap map = retarget::resolveMapping(
        file, file.floatingBase ? fixture.floating : fixture.fixed, fixture.motion);
    for (const retarget::MappedLink& link : map.links)
      if (!link.H_R_R.allFinite() || !std::isfinite(link.weight) || link.weight < 0 ||
          !(link.gain > 0))  // the gain may be +∞: kDeadbeatGain
        std::abort();
  } catch (const retarget::Error&) {
  }
  return 0;
}
