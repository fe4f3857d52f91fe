// LimbOrder: the hands (and feet) kept on their sides. The separations are measured here from
// the robot's posture by forward kinematics of the hand and hip frames (and, on the shared
// clips, by quality/'s crossing figures), not by the constraint's own rows.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <random>

#include "allocation_counter.hpp"
#include "retarget/constraints/joint_position_limits.hpp"
#include "retarget/constraints/joint_velocity_limits.hpp"
#include "retarget/constraints/limb_order.hpp"
#include "retarget/io/bvh.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/offline/retarget_motion.hpp"
#include "retarget/quality/motion_quality.hpp"
#include "retarget/retargeting/retargeter.hpp"
#include "robot_motion.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

using Ordered = Retargeter<LogMap, ActiveSet, JointPositionLimits, JointVelocityLimits, LimbOrder>;

Model humanoid() {
  return loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
}

/// Frame `left`'s origin − frame `right`'s along the hips' axis (right hip to left,
/// horizontal), in m.
double separation(const Model& model, const Pose& base, const Eigen::VectorXd& s, const char* left,
                  const char* right) {
  Data data(model);
  forwardKinematics(model, data, base, s);
  const auto at = [&](const char* frame) {
    return updateFramePlacement(model, data, model.frameIndex(frame)).p;
  };
  Vector3 lateral = at("l_upper_leg") - at("r_upper_leg");
  lateral.z() = 0;
  return (at(left) - at(right)).dot(lateral.normalized());
}

double handSeparation(const Model& model, const Pose& base, const Eigen::VectorXd& s) {
  return separation(model, base, s, "l_hand", "r_hand");
}

/// A posture whose hands cross: the most crossed of random arm postures within the limits
/// (the arms' joints only; the rest at zero).
Eigen::VectorXd crossedArms(const Model& model) {
  std::mt19937_64 rng(7);
  Eigen::VectorXd best = Eigen::VectorXd::Zero(model.variableCount());
  double most = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    Eigen::VectorXd s = Eigen::VectorXd::Zero(model.variableCount());
    for (const char* side : {"l_", "r_"})
      for (const char* joint : {"shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow"}) {
        const int v = model.findVariable(std::string(side) + joint);
        const JointLimits& l = model.variable(v).limits;
        s[v] = std::uniform_real_distribution<double>(l.lower, l.upper)(rng);
      }
    const double d = handSeparation(model, Pose{}, s);
    if (d < most) most = d, best = s;
  }
  return best;
}

/// The robot's own posture (base, s) as targets, laid out as selfMap's segments, held still.
HumanFrame standingStill(const Model& model, const LinkMap& map, const Pose& base,
                         const Eigen::VectorXd& s) {
  Data data(model);
  forwardKinematics(model, data, base, s);
  HumanFrame frame(static_cast<int>(map.segments.size()));
  for (const MappedLink& link : map.links) {
    const Pose at = updateFramePlacement(model, data, model.frameIndex(link.robotLink));
    frame.orientations[link.segment] = Quaternion(at.R);
    frame.angularVelocities[link.segment].setZero();
    frame.positions[link.segment] = at.p;
  }
  return frame;
}

struct OrderRun {
  double finalSeparation = 0, leastSeparation = 1e9;
  int ok = 0;
  std::size_t allocations = 0;
  double reportedOff = 0.0;  // m: LimbOrder::separation against the one measured here
};

OrderRun reachFor(const Model& model, const Eigen::VectorXd& target, bool ordered,
                  double margin = LimbOrder::kMargin) {
  const LinkMap map = test::selfMap(model);
  LimbOrder order(model, "l_upper_leg", "r_upper_leg");
  order.addPair(model, "l_hand", "r_hand", margin);
  order.setOrdered(0, ordered);
  Ordered rt(model, map, RetargeterOptions{}, JointPositionLimits(model),
             JointVelocityLimits(model), order);
  const Pose base{Matrix3::Identity(), Vector3(0, 0, 0.9)};
  rt.setConfiguration(base, Eigen::VectorXd::Zero(model.variableCount()));
  HumanFrame frame = standingStill(model, map, base, target);
  OrderRun run;
  double start = handSeparation(model, rt.basePose(), rt.jointPositions());
  for (int k = 0; k < 400; ++k) {
    frame.time = k / 200.0;
    rt.setTargets(frame);
    std::size_t before = 0;
    {
      test::AllocationCounter counter;
      before = counter.count();
      run.ok += rt.step(1.0 / 200) == Status::Ok;
      run.allocations += counter.count() - before;
    }
    // What the constraint reports is the separation at the step's start, ordered or not.
    run.reportedOff =
        std::max(run.reportedOff, std::abs(rt.constraint<LimbOrder>().separation(0) - start));
    const double d = handSeparation(model, rt.basePose(), rt.jointPositions());
    start = d;
    run.leastSeparation = std::min(run.leastSeparation, d);
    run.finalSeparation = d;
  }
  return run;
}

}  // namespace

TEST_CASE("Limb order: hands reaching across each other stop at the margin", "[limb_order]") {
  // Guards the row's sign and right side (a wrong sign lets the hands cross, a wrong offset
  // stops them short or lets them pass the margin), that an unordered pair writes nothing, and
  // that the step with the rows allocates nothing.
  const Model model = humanoid();
  const Eigen::VectorXd target = crossedArms(model);
  const double crossedBy = handSeparation(model, Pose{}, target);
  const OrderRun free = reachFor(model, target, false), kept = reachFor(model, target, true);
  std::printf(
      "limb order: the target crosses the hands by %.1f cm; unordered they end %.1f cm apart, "
      "ordered %.2f cm (least %.2f cm, margin %.0f cm), %d of 400 steps Ok\n",
      100 * crossedBy, 100 * free.finalSeparation, 100 * kept.finalSeparation,
      100 * kept.leastSeparation, 100 * LimbOrder::kMargin, kept.ok);
  REQUIRE(crossedBy < -0.05);           // the test's premise: the target crosses them
  CHECK(free.finalSeparation < -0.04);  // followed, the hands cross
  CHECK(kept.ok == 400);
  CHECK(kept.leastSeparation > LimbOrder::kMargin - 1.5e-3);  // linearised: 0.4 mm measured
  CHECK(kept.finalSeparation < LimbOrder::kMargin + 2e-3);    // and as close as that
  CHECK(kept.allocations == 0);
  CHECK(kept.reportedOff < 1e-12);
  CHECK(free.reportedOff < 1e-12);
  // A pair's own margin (the offline loop's feet without contacts) is held as the default is.
  const double wide = 0.03;
  const OrderRun apart = reachFor(model, target, true, wide);
  CHECK(apart.ok == 400);
  CHECK(apart.leastSeparation > wide - 1.5e-3);
  CHECK(apart.finalSeparation < wide + 2e-3);
}

TEST_CASE("Limb order: the row is the separation's rate, by finite differences", "[limb_order]") {
  // Guards g = yᵀ ΔJ + Δpᵀ (I − y yᵀ) P ΔJ_hips / w against central differences of the
  // separation d(q) computed here by forward kinematics, over random postures and velocities of
  // the floating humanoid (the axis term matters: without it a turning base moves hands 30 cm
  // ahead of the hips across each other unseen).
  const Model model = humanoid();
  LimbOrder order(model, "l_upper_leg", "r_upper_leg");
  order.addPair(model, "l_hand", "r_hand");
  order.addPair(model, "l_foot", "r_foot");
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  double worst = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::VectorXd s = test::randomJoints(model, rng);
    Vector3 turn(normal(rng), normal(rng), normal(rng));
    const Pose base{exp(0.5 * turn), Vector3(normal(rng), normal(rng), 1.0)};
    Eigen::VectorXd nu(model.nv());
    for (int k = 0; k < nu.size(); ++k) nu[k] = normal(rng);
    Data data(model);
    forwardKinematics(model, data, base, s);
    QpProblem p(model.nv(), order.rows(), 0);
    order.apply(ConstraintContext{model, data, base, s, 1.0}, p, 0);
    const double h = 1e-6;
    const auto moved = [&](double t) {
      return std::pair{Pose{exp(t * nu.segment<3>(3)) * base.R, base.p + t * nu.head<3>()},
                       Eigen::VectorXd(s + t * nu.tail(model.variableCount()))};
    };
    const auto [plusBase, plusS] = moved(h);
    const auto [minusBase, minusS] = moved(-h);
    const char* ends[2][2] = {{"l_hand", "r_hand"}, {"l_foot", "r_foot"}};
    for (int i = 0; i < 2; ++i) {
      const double rate = (separation(model, plusBase, plusS, ends[i][0], ends[i][1]) -
                           separation(model, minusBase, minusS, ends[i][0], ends[i][1])) /
                          (2 * h);
      const double row = -p.A.row(i).dot(nu);
      worst = std::max(worst, std::abs(rate - row) / std::max(1.0, std::abs(rate)));
    }
  }
  std::printf("limb order: row against central differences, worst relative error %.2e\n", worst);
  CHECK(worst < 1e-8);  // 1.2e-9 measured (the differences' round-off)
}

TEST_CASE("Limb order: set-up errors name the frame", "[limb_order]") {
  const Model model = humanoid();
  CHECK_THROWS_WITH(LimbOrder(model, "l_upper_leg", "r_thigh"), Catch::Contains("r_thigh"));
  LimbOrder order(model, "l_upper_leg", "r_upper_leg");
  CHECK_THROWS_WITH(order.addPair(model, "l_hand", "r_palm"), Catch::Contains("r_palm"));
  CHECK_THROWS_WITH(order.addPair(model, "l_hand", "r_hand", -0.01), Catch::Contains("margin"));
  order.addPair(model, "l_hand", "r_hand");
  order.addPair(model, "l_foot", "r_foot");
  CHECK_THROWS_WITH(order.addPair(model, "l_hand", "r_hand"), Catch::Contains("at most 2"));
  CHECK_THROWS_WITH(LimbOrder().addPair(model, "l_hand", "r_hand"), Catch::Contains("hips"));
  CHECK(LimbOrder().rows() == 0);  // no pair: the tree path stays open
  CHECK(order.rows() == LimbOrder::kMaxPairs);
  CHECK_FALSE(order.setOrdered(2, true));
}

TEST_CASE("Limb order: iCub's hands on CMU 13_26 no longer cross", "[limb_order][data]") {
  // Guards the offline loop's use of the person's sides (with the preview): measured by
  // quality/'s crossing count from the written postures. iCub's shorter arms crossed its hands
  // on 105 frames where the person's were 1-45 cm apart.
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping iCub");
    return;
  }
  const Model model =
      loadUrdf((test::sharedData() / "robots/icub/iCubGazeboV2_5.urdf").string(), Base::Floating);
  const MappingFile file = loadMapping((test::sourceDir() / "configs/icub.yaml").string());
  const Motion motion = readBvh((test::sharedData() / "motions/bvh/13_26.bvh").string());
  const LinkMap map = resolveMapping(file, model, motion);
  const auto run = [&](bool limbOrder, long& handsCrossed) {
    MotionQuality quality(model, QualitySetup::from(model, map, {}));
    OfflineOptions o;
    o.limbOrder = limbOrder;
    const RetargetingSummary s = retargetMotion<LogMap>(
        model, file, map, motion, 0.0,
        [&](const HumanFrame& f, const Pose& base, const Eigen::VectorXd& q) {
          quality.add(f.time, base, q, f);
        },
        o);
    handsCrossed = quality.clip().handsCrossed;
    return s;
  };
  long crossedOff = 0, crossedOn = 0;
  const RetargetingSummary off = run(false, crossedOff), on = run(true, crossedOn);
  const double deg = 180 / kPi;
  std::printf(
      "iCub 13_26: hands crossed on %ld frames without the limb order, %ld with; mean link "
      "error %.3f -> %.3f deg; %ld steps not Ok\n",
      crossedOff, crossedOn, off.meanOverLinks() * deg, on.meanOverLinks() * deg, on.notOk);
  CHECK(crossedOff > 50);
  CHECK(crossedOn == 0);
  CHECK(on.notOk == 0);
  CHECK(on.meanOverLinks() < off.meanOverLinks() + 0.1 / deg);
}

// ------------------------------------------------------------------ crossed feet on the ground
// What it guards: two feet held down cannot part (LimbOrder leaves them be), so the contact
// schedule keeps them from getting there and steps them apart: a swing foot the host says is
// across the other (feetCrossed) stays in the air while the other is down, for
// maxLandingHold at most, and lands at once when apart; feet held down across each other for
// partingDelay step apart (the foot the CoM is least over, off the support even when the
// other lifts soon), land once apart, and a step that could not part them is not repeated
// until the feet have been apart.

TEST_CASE("Contact schedule: crossed feet part in the air, not on the ground", "[limb_order]") {
  const auto soles = test::sideBySideSoles();
  const Eigen::Vector2d overLeft(0, 0.1), nearerLeft(0, 0.04);
  const bool both[] = {true, true}, leftOnly[] = {true, false};
  const bool crossed = true, apart = false;  // ContactSchedule::update's feetCrossed
  const ContactSchedule::Turns none;
  const double dt = 0.01;
  SECTION("a swing foot across the other waits in the air, then lands") {
    ContactScheduleOptions options;
    ContactSchedule schedule(2, options);
    schedule.update(leftOnly, nullptr, overLeft, soles.data(), dt, nullptr, &none, apart);
    REQUIRE(!schedule.contact(1));  // the right foot swings
    int held = 0;
    while (!schedule.contact(1) && held < 100) {
      schedule.update(both, nullptr, overLeft, soles.data(), dt, nullptr, &none, crossed);
      held += !schedule.contact(1);
    }
    CHECK(held == Approx(options.maxLandingHold / dt).margin(1));  // ... at most maxLandingHold
    CHECK(schedule.delayedTouchdowns() == 1);
    // Apart, it lands at once.
    schedule.update(leftOnly, nullptr, overLeft, soles.data(), dt, nullptr, &none, apart);
    REQUIRE(!schedule.contact(1));
    schedule.update(both, nullptr, overLeft, soles.data(), dt, nullptr, &none, crossed);
    CHECK(!schedule.contact(1));
    schedule.update(both, nullptr, overLeft, soles.data(), dt, nullptr, &none, apart);
    CHECK(schedule.contact(1));
    CHECK(schedule.delayedTouchdowns() == 2);
  }
  SECTION("feet held down across each other step apart") {
    ContactScheduleOptions options;
    ContactSchedule schedule(2, options);
    const int delay = int(std::ceil(options.partingDelay / dt));
    for (int k = 0; k < delay - 1; ++k)
      schedule.update(both, nullptr, nearerLeft, soles.data(), dt, nullptr, &none, crossed);
    CHECK(schedule.partingSteps() == 0);  // not before partingDelay
    schedule.update(both, nullptr, nearerLeft, soles.data(), dt, nullptr, &none, crossed);
    schedule.update(both, nullptr, nearerLeft, soles.data(), dt, nullptr, &none, crossed);
    REQUIRE(schedule.partingSteps() == 1);
    CHECK(schedule.turning(1));  // the foot the CoM is least over
    CHECK(!schedule.turning(0));
    CHECK(schedule.contact(1));   // waits for the weight ...
    CHECK(!schedule.support(1));  // ... off the support
    // The person's left lifts soon: the stepping foot stays off the support all the same.
    const bool leftSoon[] = {true, false};
    schedule.update(both, leftSoon, nearerLeft, soles.data(), dt, nullptr, &none, crossed);
    CHECK(schedule.support(0));
    CHECK(!schedule.support(1));
    schedule.update(both, nullptr, overLeft, soles.data(), dt, nullptr, &none, crossed);
    CHECK(!schedule.contact(1));  // lifted once the CoM is over the left foot
    schedule.update(both, nullptr, overLeft, soles.data(), dt, nullptr, &none, crossed);
    CHECK((schedule.turning(1) && !schedule.contact(1)));  // in the air while crossed
    schedule.update(both, nullptr, overLeft, soles.data(), dt, nullptr, &none, apart);
    CHECK((!schedule.turning(1) && schedule.contact(1)));  // apart: down
    CHECK(schedule.turnSteps() == 0);
  }
  SECTION("a step that cannot part them is not repeated until they are apart") {
    ContactScheduleOptions options;
    ContactSchedule schedule(2, options);
    for (int k = 0; k < 300; ++k)  // crossed for 3 s, the CoM over the left throughout
      schedule.update(both, nullptr, overLeft, soles.data(), dt, nullptr, &none, crossed);
    CHECK(schedule.partingSteps() == 1);
    CHECK(schedule.contact(1));  // down after turnTimeout and maxLandingHold
    schedule.update(both, nullptr, overLeft, soles.data(), dt, nullptr, &none, apart);
    for (int k = 0; k < 20; ++k)
      schedule.update(both, nullptr, overLeft, soles.data(), dt, nullptr, &none, crossed);
    CHECK(schedule.partingSteps() == 2);
  }
  SECTION("not crossed: a step to turn counts for the support when the other lifts soon") {
    ContactSchedule schedule(2);
    ContactSchedule::Turns turned;
    turned.feet[1] = 0.6;  // the right foot's heading 34 degrees behind: a step to turn
    const bool leftSoon[] = {true, false};
    schedule.update(both, leftSoon, nearerLeft, soles.data(), dt, nullptr, &turned, apart);
    REQUIRE(schedule.turning(1));
    CHECK((schedule.support(0) && schedule.support(1)));
    CHECK(schedule.partingSteps() == 0);
  }
}

namespace {

/// A shared clip onto Atlas with its configs/ mapping, measured by quality/ from the written
/// postures; `summary` receives the loop's own counts.
ClipQuality atlasQuality(const std::string& clip, const OfflineOptions& options,
                         RetargetingSummary& summary) {
  const Model model = loadUrdf(
      (test::sharedData() / "robots/atlas/atlas_convex_hull.urdf").string(), Base::Floating);
  const MappingFile file = loadMapping((test::sourceDir() / "configs/atlas.yaml").string());
  const Motion motion = readBvh((test::sharedData() / "motions/bvh" / (clip + ".bvh")).string());
  const LinkMap map = resolveMapping(file, model, motion);
  MotionQuality quality(model, QualitySetup::from(model, map, test::solesOf(model, file)));
  summary = retargetMotion<LogMap>(
      model, file, map, motion, 0.0,
      [&](const HumanFrame& f, const Pose& base, const Eigen::VectorXd& q, const Eigen::VectorXd&,
          const FrameEvents& events) { quality.add(f.time, base, q, f, events.recovered); },
      options);
  return quality.clip();
}

}  // namespace

TEST_CASE("Limb order: Atlas's feet on CMU 10_02_daz part before they land", "[limb_order][data]") {
  // Guards the touchdown held back while the swing foot is across the other, and the support
  // that leaves a stepping foot while the feet are crossed, measured by quality/'s crossing
  // count from the written postures. The person kicks across the body (the feet cross, which
  // the robot follows), then uncrosses while Atlas waits for its weight; its foot then landed
  // across the other and both were held there, crossed on 137 frames where the person's were
  // 1-34 cm apart. Measured now: 39 (the wait for the weight, before the foot can lift).
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping Atlas");
    return;
  }
  OfflineOptions o;
  o.contacts = true;
  o.balance = true;
  RetargetingSummary s;
  const ClipQuality q = atlasQuality("10_02_daz", o, s);
  std::printf(
      "Atlas 10_02_daz with balance: feet crossed on %ld frames; %ld touchdowns held back, %ld "
      "steps to part; %.3f deg; skating %.1f mm; supported %ld of %ld\n",
      q.feetCrossed, s.delayedTouchdowns, s.partingSteps, s.meanOverLinks() * 180 / kPi,
      1000 * q.skate, q.supported, q.frames);
  CHECK(s.delayedTouchdowns >= 1);
  CHECK(q.feetCrossed < 60);
  CHECK(q.supported == q.frames);
  CHECK(q.skate < 0.002);
}

TEST_CASE("Limb order: Atlas's feet on CMU 05_06 stay apart through a jump", "[limb_order][data]") {
  // Guards the feet's own margin without contacts, where the loop steps at the clip's rate:
  // at the hands' 1 cm, the step's linearisation let Atlas's feet cross by up to 3 mm on a
  // frame of the jumps at 1.9 s (2 frames with its init-map draft), measured by quality/ from
  // the written postures. 0 now.
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping Atlas");
    return;
  }
  RetargetingSummary s;
  const ClipQuality q = atlasQuality("05_06", OfflineOptions{}, s);
  std::printf("Atlas 05_06: feet crossed on %ld frames, hands on %ld\n", q.feetCrossed,
              q.handsCrossed);
  CHECK(q.feetCrossed == 0);
  CHECK(q.handsCrossed == 0);
}
