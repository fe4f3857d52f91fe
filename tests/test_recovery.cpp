// Recovery from discontinuities in the offline loop (offline/jump_recovery.hpp). What it guards:
// a take whose second half is turned 180° about the vertical, jumping there in one frame,
// follows the person right after the jump as closely as that second half retargeted on its own
// does from its start (the recovery finds the basin a fresh start finds), the jump frame is
// reported, and without the recovery the robot lags far behind for that while (the test can
// fail).

#include <catch2/catch.hpp>
#include <cstdio>

#include "retarget/generators/human_motion.hpp"
#include "retarget/io/bvh.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/offline/retarget_motion.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

/// Every segment of `f` turned by R about the world origin (orientations, velocities,
/// positions).
void turn(HumanFrame& f, const Matrix3& R) {
  const Quaternion q(R);
  for (int s = 0; s < f.segmentCount(); ++s) {
    f.orientations[s] = (q * f.orientations[s]).normalized();
    if (!f.angularVelocities.empty()) f.angularVelocities[s] = R * f.angularVelocities[s];
    if (!f.positions.empty()) f.positions[s] = R * f.positions[s];
  }
}

/// Mean link error (rad) over the frames from `from` on.
struct Tail {
  double sum = 0;
  long frames = 0;
  double mean() const { return frames ? sum / double(frames) : 0; }
};

}  // namespace

TEST_CASE("Offline loop: after a 180-degree jump mid-take, as a fresh start", "[recovery]") {
  const Model robot =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
  const MappingFile file =
      loadMapping((test::sourceDir() / "configs/retarget_humanoid.yaml").string());
  const Motion take = ProceduralHumanMotion{}.record(4.0, 60.0);
  const std::size_t half = take.frames.size() / 2;
  Motion jumped = take, second = take;
  second.frames.assign(take.frames.begin() + long(half), take.frames.end());
  for (std::size_t k = half; k < jumped.frames.size(); ++k)
    turn(jumped.frames[k], axisAngle(Vector3::UnitZ(), kPi));
  for (HumanFrame& f : second.frames) turn(f, axisAngle(Vector3::UnitZ(), kPi));
  const LinkMap map = resolveMapping(file, robot, take);
  // The half second after the jump, and the fresh start's first half second.
  const double jumpTime = take.frames[half].time;
  const auto run = [&](const Motion& m, double from, bool recover,
                       RetargetingSummary* out = nullptr) {
    OfflineOptions o;
    o.recoverJumps = recover;
    Tail tail;
    const RetargetingSummary s = retargetMotion<LogMap>(
        robot, file, map, m, 0.0,
        [&](const HumanFrame& f, const Pose&, const Eigen::VectorXd&, const Eigen::VectorXd& e) {
          if (f.time < from || f.time > from + 0.5) return;
          tail.sum += e.mean();
          ++tail.frames;
        },
        o);
    if (out) *out = s;
    return tail.mean();
  };
  RetargetingSummary summary;
  const double recovered = run(jumped, jumpTime, true, &summary);
  const double fresh = run(second, second.frames.front().time, true);
  const double stuck = run(jumped, jumpTime, false);
  std::printf(
      "180-degree jump at frame %zu: mean link error over the next 0.5 s %.3f deg recovered, "
      "%.3f deg from a fresh start, %.3f deg without recovery\n",
      half, recovered * 180 / kPi, fresh * 180 / kPi, stuck * 180 / kPi);
  CHECK(summary.jumpFrames == std::vector<long>{long(half)});
  CHECK(summary.recoveredFrames == std::vector<long>{long(half)});
  CHECK(std::abs(recovered - fresh) < 0.05 * kPi / 180);  // measured equal to 0.001°
  CHECK(stuck > fresh + 2 * kPi / 180);                   // measured 4.1° more
}

// CMU 05_14_daz: frame 0 is the rest pose, frame 1 turns the hips 178°. Whole and without
// frame 0 must end within 0.5° of each other, with and without balance; without the recovery
// the balanced robot stays in a wrong basin on the whole take (iCub 72.8° against 16.1°, Atlas
// 86.5° against 15.1°), and so does iCub without balance (38.3° against 11.2°; Atlas finds its
// way back, 12.0°).
TEST_CASE("Offline loop: 05_14_daz whole and without its rest frame", "[recovery][data]") {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping 05_14_daz");
    return;
  }
  const Motion whole = readBvh((test::sharedData() / "motions/bvh/05_14_daz.bvh").string());
  Motion from1 = whole;
  from1.frames.erase(from1.frames.begin());
  const auto robots = test::sharedData() / "robots";
  for (const auto& [name, urdf] : {std::pair{"icub", robots / "icub/iCubGazeboV2_5.urdf"},
                                   {"atlas", robots / "atlas/atlas_convex_hull.urdf"}}) {
    const Model model = loadUrdf(urdf.string(), Base::Floating);
    const MappingFile file =
        loadMapping((test::sourceDir() / "configs" / (std::string(name) + ".yaml")).string());
    const LinkMap map = resolveMapping(file, model, whole);
    for (const bool balance : {false, true}) {
      const auto mean = [&](const Motion& m, bool recover) {
        OfflineOptions o;
        o.contacts = o.balance = balance;
        o.recoverJumps = recover;
        return retargetMotion<LogMap>(
                   model, file, map, m, 0.0,
                   [](const HumanFrame&, const Pose&, const Eigen::VectorXd&) {}, o)
            .meanOverLinks();
      };
      const double a = mean(whole, true), b = mean(from1, true);
      std::printf("05_14_daz onto %s%s: mean link error %.3f deg whole, %.3f without frame 0\n",
                  name, balance ? " with balance" : "", a * 180 / kPi, b * 180 / kPi);
      INFO(name << (balance ? " with balance" : ""));
      CHECK(std::abs(a - b) < 0.5 * kPi / 180);
      if (balance || std::string(name) == "icub") CHECK(mean(whole, false) > a + 20 * kPi / 180);
    }
  }
}
