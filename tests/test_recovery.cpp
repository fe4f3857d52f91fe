// Recovery from discontinuities, offline (offline/jump_recovery.hpp) and streaming
// (retargeting/stream_recovery.hpp). What it guards: a take whose second half is turned 180°
// about the vertical, jumping there in one frame, follows the person right after the jump as
// closely as that second half retargeted on its own does from its start (the recovery finds the
// basin a fresh start finds), the jump frame is reported, and without the recovery the robot
// lags far behind for that while (the test can fail). Streaming, the robot moves to the fresh
// posture within its velocity limits, in no more ticks than the slowest joint's distance over
// its limit, and the ticks allocate nothing.

#include <catch2/catch.hpp>
#include <cstdio>

#include "allocation_counter.hpp"
#include "retarget/generators/human_motion.hpp"
#include "retarget/io/bvh.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/offline/retarget_motion.hpp"
#include "retarget/retargeting/stream_recovery.hpp"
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

TEST_CASE("Streaming: after a 180-degree jump, a bounded move to the fresh posture", "[recovery]") {
  const Model robot =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
  const MappingFile file =
      loadMapping((test::sourceDir() / "configs/retarget_humanoid.yaml").string());
  const Motion take = ProceduralHumanMotion{}.record(4.0, 60.0);
  const std::size_t half = take.frames.size() / 2;
  std::vector<HumanFrame> jumped = take.frames;
  for (std::size_t k = half; k < jumped.size(); ++k)
    turn(jumped[k], axisAngle(Vector3::UnitZ(), kPi));
  const std::vector<HumanFrame> second(jumped.begin() + long(half), jumped.end());
  const LinkMap map = resolveMapping(file, robot, take);
  const double dt = 1.0 / 60.0;
  const Eigen::VectorXd velocityLimit =
      DefaultRetargeter(robot, map).constraint<JointVelocityLimits>().limits();
  // The mean link error over the 0.5 s after tick `from`.
  const auto meanAfter = [&](const std::vector<double>& errors, std::size_t from) {
    double sum = 0;
    long n = 0;
    for (std::size_t k = from; k < errors.size() && k <= from + 30; ++k, ++n) sum += errors[k];
    return n ? sum / double(n) : 0.0;
  };
  // Streamed with the recovery, then without, then the second half from a fresh start.
  DefaultRetargeter rt(robot, map);
  rt.initialize(jumped.front());
  StreamRecovery<DefaultRetargeter> recovery(rt);
  std::vector<double> errors;
  std::vector<long> jumpTicks;
  long moveTicks = 0, maxTicks = 0, notOk = 0;
  double worstSpeed = 0;  // the largest |Δs| / (v dt) between ticks
  Eigen::VectorXd last = rt.jointPositions();
  errors.reserve(jumped.size());
  jumpTicks.reserve(4);
  test::AllocationCounter counter;
  for (std::size_t k = 1; k < jumped.size(); ++k) {
    moveTicks += recovery.recovering();  // this tick moves to the fresh posture
    notOk += recovery.tick(rt, jumped[k], dt) != Status::Ok;  // (no Catch macro: it allocates)
    if (recovery.jumped()) {
      jumpTicks.push_back(long(k));
      // The bound, from the distance the move covers and each joint's limit.
      for (int v = 0; v < robot.variableCount(); ++v)
        maxTicks = std::max(
            maxTicks, long(std::ceil(std::abs(recovery.goalJoints()[v] - rt.jointPositions()[v]) /
                                     (velocityLimit[v] * dt))));
    }
    for (int v = 0; v < robot.variableCount(); ++v)
      worstSpeed = std::max(worstSpeed,
                            std::abs(rt.jointPositions()[v] - last[v]) / (velocityLimit[v] * dt));
    last = rt.jointPositions();
    errors.push_back(rt.trackingErrors().mean());
  }
  const long allocations = static_cast<long>(counter.count());
  DefaultRetargeter stuck(robot, map), fresh(robot, map);
  stuck.initialize(jumped.front());
  std::vector<double> stuckErrors, freshErrors;
  for (std::size_t k = 1; k < jumped.size(); ++k) {
    stuck.setTargets(jumped[k]);
    stuck.step(dt);
    stuckErrors.push_back(stuck.trackingErrors().mean());
  }
  fresh.initialize(second.front());
  freshErrors.push_back(fresh.trackingErrors().mean());
  for (std::size_t k = 1; k < second.size(); ++k) {
    fresh.setTargets(second[k]);
    fresh.step(dt);
    freshErrors.push_back(fresh.trackingErrors().mean());
  }
  // errors[k - 1] is tick k's; the move takes the ticks after the jump's, and the first tick
  // stepped after it is half + moveTicks + 1, second[moveTicks + 1] from the fresh start.
  const std::size_t after = half + std::size_t(moveTicks);
  const double recovered = meanAfter(errors, after);
  const double fromFresh = meanAfter(freshErrors, std::size_t(moveTicks) + 1);
  // From the jump on, the move included, against the stream without the recovery.
  const double sinceJump = meanAfter(errors, half - 1),
               withoutRecovery = meanAfter(stuckErrors, half - 1);
  std::printf(
      "streamed 180-degree jump at tick %zu: moved to the fresh posture in %ld ticks (bound "
      "%ld), joints at most %.3f of their velocity limit; mean link error over the next 0.5 s "
      "%.3f deg recovered, %.3f deg from a fresh start; from the jump on %.3f deg, %.3f deg "
      "without recovery; %ld allocations\n",
      half, moveTicks, maxTicks, worstSpeed, recovered * 180 / kPi, fromFresh * 180 / kPi,
      sinceJump * 180 / kPi, withoutRecovery * 180 / kPi, allocations);
  CHECK(notOk == 0);
  CHECK(jumpTicks == std::vector<long>{long(half)});
  CHECK(recovery.recoveries() == 1);
  CHECK(moveTicks >= 1);
  CHECK(moveTicks <= maxTicks);
  CHECK(worstSpeed <= 1.0 + 1e-9);
  CHECK(allocations == 0);
  // This take's stream finds its own way back within two ticks (from the jump on 4.3° without
  // the recovery, 4.6° with it); what the recovery must give is the fresh start's basin
  // (measured 0.094° against 0.093°). 05_14_daz below is where streaming alone stays lost.
  CHECK(std::abs(recovered - fromFresh) < 0.05 * kPi / 180);
}

// CMU 05_14_daz streamed onto iCub (frame 0 the rest pose, frame 1 the hips turned 178°): the
// stepped stream stays in a wrong basin for the whole take; with StreamRecovery it follows the
// person about as well as the offline loop, which lets its output jump (11.15°).
TEST_CASE("Streaming: 05_14_daz onto iCub recovers from its first frame", "[recovery][data]") {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping 05_14_daz");
    return;
  }
  const Motion motion = readBvh((test::sharedData() / "motions/bvh/05_14_daz.bvh").string());
  const Model model =
      loadUrdf((test::sharedData() / "robots/icub/iCubGazeboV2_5.urdf").string(), Base::Floating);
  const MappingFile file = loadMapping((test::sourceDir() / "configs/icub.yaml").string());
  const LinkMap map = resolveMapping(file, model, motion);
  RetargeterOptions options;
  if (file.regularization) options.regularization = *file.regularization;
  const auto stream = [&](bool recover) {
    DefaultRetargeter rt(model, map, options);
    applyJointOverrides(rt, model, file);
    rt.initialize(motion.frames.front());
    StreamRecovery<DefaultRetargeter> recovery(rt);
    double sum = rt.trackingErrors().mean();
    for (std::size_t k = 1; k < motion.frames.size(); ++k) {
      const double dt = motion.frames[k].time - motion.frames[k - 1].time;
      if (recover) {
        recovery.tick(rt, motion.frames[k], dt);
      } else {
        rt.setTargets(motion.frames[k]);
        rt.step(dt);
      }
      sum += rt.trackingErrors().mean();
    }
    return std::pair{sum / double(motion.frames.size()), recovery.recoveries()};
  };
  const auto [recovered, recoveries] = stream(true);
  const auto [stepped, none] = stream(false);
  std::printf(
      "05_14_daz streamed onto iCub: mean link error %.3f deg with the recovery (%ld), "
      "%.3f deg without\n",
      recovered * 180 / kPi, recoveries, stepped * 180 / kPi);
  CHECK(recoveries >= 1);
  CHECK(none == 0);
  CHECK(recovered < stepped - 10 * kPi / 180);
  CHECK(recovered < 12.5 * kPi / 180);
}
