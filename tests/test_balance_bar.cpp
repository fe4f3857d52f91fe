// The balance's bar on real clips (docs/balance.md, Measured): with `--contacts --balance` on
// CMU 05_14_daz, 10_02_daz and 02_01 onto iCub and Atlas, measured from the written postures
// by quality/ (which shares no code with the constraints): the CoM over the corners on the
// ground on every frame, no corner sliding 2 mm, none in the ground by 1 mm, no sole tilted 2°
// with a corner down; and the robot still follows the person, its mean link error within 3° of
// the same run with `--contacts` alone. That run stands on the ground too: a robot does not
// fly, and before it had its own schedule the robot followed the person's flights (or what a
// walk's double support looks like in the data) with every foot up, its floating base pushed
// up by the swing feet's clearance rows, and hovered on 94-499 frames of each clip (427 of
// 643 for iCub on 05_14_daz), a baseline that no robot on the ground can follow as closely.

#include <catch2/catch.hpp>
#include <cstdio>
#include <string>

#include "retarget/io/bvh.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/offline/retarget_motion.hpp"
#include "retarget/quality/motion_quality.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

struct BarRun {
  double error = 0;  // mean link error (deg)
  ClipQuality quality;
};

BarRun runClip(const Model& model, const MappingFile& file, const Motion& motion, bool balance) {
  const LinkMap map = resolveMapping(file, model, motion);
  MotionQuality quality(model, QualitySetup::from(model, map, test::solesOf(model, file),
                                                  enforcedVelocityLimits(model, file).limits()));
  OfflineOptions o;
  o.contacts = true;
  o.balance = balance;
  const RetargetingSummary sum = retargetMotion<LogMap>(
      model, file, map, motion, 0.0,
      [&](const HumanFrame& f, const Pose& base, const Eigen::VectorXd& s, const Eigen::VectorXd&,
          const FrameEvents& events) { quality.add(f.time, base, s, f, events.recovered); },
      o);
  return {sum.meanOverLinks() * 180 / kPi, quality.clip()};
}

/// The bar on the three clips for one robot. Measured (contacts alone / balance, deg): iCub
/// 14.32 / 16.44, 7.97 / 9.76, 5.95 / 7.87; Atlas 14.67 / 15.29, 10.17 / 13.04, 7.44 / 9.36.
void checkBar(const char* name, const char* robotFile) {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the balance's bar");
    return;
  }
  const Model model =
      loadUrdf((test::sharedData() / "robots" / robotFile).string(), Base::Floating);
  const MappingFile file =
      loadMapping((test::sourceDir() / "configs" / (std::string(name) + ".yaml")).string());
  for (const char* clip : {"05_14_daz", "10_02_daz", "02_01"}) {
    CAPTURE(name, clip);
    const Motion motion =
        readBvh((test::sharedData() / "motions/bvh" / (std::string(clip) + ".bvh")).string());
    const BarRun contacts = runClip(model, file, motion, false);
    const BarRun balance = runClip(model, file, motion, true);
    const ClipQuality& q = balance.quality;
    std::printf(
        "%s %s: contacts alone %.3f deg (%ld frames with no corner down); balance %.3f deg, "
        "supported %ld of %ld, skating %.2f mm, penetration %.2f mm, stance tilt %.2f deg\n",
        name, clip, contacts.error, contacts.quality.flight, balance.error, q.supported, q.frames,
        1000 * q.skate, 1000 * q.penetration, q.stanceTilt * 180 / kPi);
    CHECK(contacts.quality.flight == 0);  // a robot does not fly, balance or not
    CHECK(q.supported == q.frames);
    CHECK(q.skate < 0.002);
    CHECK(q.penetration < 0.001);
    CHECK(q.stanceTilt * 180 / kPi < 2.0);
    CHECK(balance.error < contacts.error + 3.0);
  }
}

}  // namespace

TEST_CASE("Balance bar: iCub on the CMU clips stands on its soles and follows the person",
          "[balance][data]") {
  checkBar("icub", "icub/iCubGazeboV2_5.urdf");
}

TEST_CASE("Balance bar: Atlas on the CMU clips stands on its soles and follows the person",
          "[balance][data]") {
  checkBar("atlas", "atlas/atlas_convex_hull.urdf");
}
