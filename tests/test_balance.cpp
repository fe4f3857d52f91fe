// Balance: CenterOfMassSupport and FootContact. What each CoM test guards:
//  - the support hull is the convex hull of the stance soles' corners (every corner inside,
//    every vertex a corner, counter-clockwise), from forward kinematics computed here;
//  - a person leaning far forward, retargeted with the constraint: after every step the robot's
//    CoM (computed here, from the output posture) projects inside the start-of-step hull shrunk
//    by the margin, to first order (1 mm); without the constraint the same stream leaves the
//    hull by centimetres (the test can fail);
//  - no stance foot: the rows are inactive; one foot: the hull is that sole;
//  - the step with the constraint allocates nothing.

#include <rapidcheck/catch.h>
#include <array>
#include <catch2/catch.hpp>
#include <cstdio>
#include <random>
#include <tuple>
#include <type_traits>

#include "allocation_counter.hpp"
#include "retarget/constraints/center_of_mass_support.hpp"
#include "retarget/constraints/foot_contact.hpp"
#include "retarget/constraints/sole_free_axis.hpp"
#include "retarget/generators/human_motion.hpp"
#include "retarget/generators/humanoid.hpp"
#include "retarget/io/bvh.hpp"
#include "retarget/io/mapping.hpp"
#include "retarget/kinematics/center_of_mass.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/offline/contact_schedule.hpp"
#include "retarget/offline/retarget_motion.hpp"
#include "retarget/offline/stance_detector.hpp"
#include "retarget/quality/ground_support.hpp"
#include "retarget/quality/motion_quality.hpp"
#include "retarget/retargeting/retargeter.hpp"
#include "robot_motion.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

using Balanced =
    Retargeter<LogMap, ActiveSet, JointPositionLimits, JointVelocityLimits, CenterOfMassSupport>;

Model humanoid() {
  return loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
}

CenterOfMassSupport feet(const Model& model) {
  CenterOfMassSupport support(model);
  support.addFoot("l_sole", 0.16, 0.08);
  support.addFoot("r_sole", 0.16, 0.08);
  support.setMargin(0.01);
  return support;
}

/// The robot's own posture as targets, with the chest, head and arms turned forward by `lean`
/// about the world y axis (a person bowing): the CoM goes forward of the feet.
HumanFrame leaning(const Model& model, const LinkMap& map, double lean) {
  Data data(model);
  forwardKinematics(model, data, Pose{Matrix3::Identity(), Vector3(0, 0, 0.9)},
                    Eigen::VectorXd::Zero(model.variableCount()));
  HumanFrame frame(static_cast<int>(map.segments.size()));
  const Matrix3 bow = axisAngle(Vector3::UnitY(), lean);
  for (const MappedLink& link : map.links) {
    const Frame& f = model.frame(model.frameIndex(link.robotLink));
    Matrix3 R = data.oMb[f.body].R * f.body_M_frame.R;
    const bool upper = link.robotLink.find("hip") == std::string::npos &&
                       link.robotLink.find("leg") == std::string::npos &&
                       link.robotLink.find("ankle") == std::string::npos &&
                       link.robotLink.find("foot") == std::string::npos &&
                       link.robotLink.find("root") == std::string::npos;
    if (upper) R = bow * R;
    frame.orientations[link.segment] = Quaternion(R);
  }
  return frame;
}

struct Run {
  double worstInside = -1e9;  // max over ticks of the CoM's signed distance past the shrunk hull
  double worstHullCheck = 0;  // a stance corner outside the hull (should be 0)
};

/// Signed distance of p past the polygon (≤ 0 inside), polygon CCW.
double outside(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& p) {
  double worst = -1e9;
  for (std::size_t e = 0; e < hull.size(); ++e) {
    const Eigen::Vector2d a = hull[e], b = hull[(e + 1) % hull.size()];
    const Eigen::Vector2d n = Eigen::Vector2d(b.y() - a.y(), a.x() - b.x()).normalized();
    worst = std::max(worst, n.dot(p - a));
  }
  return worst;
}

template <class R>
Run bow(R& rt, const Model& model, const LinkMap& map) {
  constexpr bool constrained = std::is_same_v<R, Balanced>;
  Run run;
  Data data(model);
  const int feetFrames[] = {model.frameIndex("l_sole"), model.frameIndex("r_sole")};
  for (int k = 0; k <= 200; ++k) {  // bow down to 80° over 2 s
    rt.setTargets(leaning(model, map, 1.4 * std::min(1.0, k / 150.0)));
    // The hull at the start of the step, from the corners computed here.
    forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
    std::vector<Eigen::Vector2d> corners;
    for (const int f : feetFrames) {
      const Pose sole = updateFramePlacement(model, data, f);
      for (const double sx : {-0.08, 0.08})
        for (const double sy : {-0.04, 0.04})
          corners.push_back(sole.act(Vector3(sx, sy, 0)).head<2>());
    }
    REQUIRE(rt.step(0.01) == Status::Ok);
    if constexpr (constrained) {
      const CenterOfMassSupport& support = rt.template constraint<CenterOfMassSupport>();
      std::vector<Eigen::Vector2d> hull;
      for (int i = 0; i < support.hullSize(); ++i) hull.push_back(support.hullVertex(i));
      REQUIRE(hull.size() >= 3);
      for (const Eigen::Vector2d& c : corners)
        run.worstHullCheck = std::max(run.worstHullCheck, outside(hull, c));
      for (const Eigen::Vector2d& v : hull) {
        double nearest = 1e9;
        for (const Eigen::Vector2d& c : corners) nearest = std::min(nearest, (c - v).norm());
        run.worstHullCheck = std::max(run.worstHullCheck, nearest);
      }
      forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
      const Vector3 com = centerOfMass(model, data);
      run.worstInside = std::max(run.worstInside, outside(hull, com.head<2>()) + 0.01);
    } else {
      // The same hull, built here from the corners (the constraint is not there to ask).
      std::sort(corners.begin(), corners.end(), [](auto& a, auto& b) { return a.x() < b.x(); });
      forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
      const Vector3 com = centerOfMass(model, data);
      double ahead = -1e9;  // forward of the front corners, the way a bow tips
      for (const auto& c : corners) ahead = std::max(ahead, c.x());
      run.worstInside = std::max(run.worstInside, com.x() - ahead + 0.01);
    }
  }
  return run;
}

}  // namespace

TEST_CASE("Centre of mass support: a bow keeps the CoM over the feet", "[balance]") {
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  Balanced rt(model, map, {}, JointPositionLimits(model), JointVelocityLimits(model), feet(model));
  rt.initialize(leaning(model, map, 0.0));
  const Run with = bow(rt, model, map);
  DefaultRetargeter free(model, map);
  free.initialize(leaning(model, map, 0.0));
  const Run without = bow(free, model, map);
  std::printf(
      "CoM past the support hull shrunk by 1 cm: with the constraint %.2f mm, without "
      "%.1f mm (worst over the bow)\n",
      1000 * with.worstInside, 1000 * without.worstInside);
  CHECK(with.worstHullCheck < 1e-9);
  CHECK(with.worstInside < 1e-3);     // first order in dt: within a millimetre
  CHECK(without.worstInside > 0.02);  // the bow tips the unconstrained robot (28 mm)
}

TEST_CASE("Centre of mass support: stance changes, bad feet, no allocation", "[balance]") {
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  Balanced rt(model, map, {}, JointPositionLimits(model), JointVelocityLimits(model), feet(model));
  rt.initialize(leaning(model, map, 0.0));
  CenterOfMassSupport& support = rt.constraint<CenterOfMassSupport>();
  support.setStance(0, false);  // on the right foot only: the hull is that sole
  rt.setTargets(leaning(model, map, 0.1));
  rt.step(0.01);
  CHECK(support.hullSize() == 4);
  support.setStance(1, false);  // in flight: no rows
  rt.step(0.01);
  CHECK(support.hullSize() == 0);
  CHECK(rt.status() == Status::Ok);
  CHECK_THROWS_WITH(support.addFoot("no_sole", 0.1, 0.05), Catch::Contains("no_sole"));
  CHECK_THROWS_WITH(support.addFoot("l_sole", -0.1, 0.05), Catch::Contains("size"));
  CHECK(!support.setStance(7, true));
  support.setStance(0, true);
  support.setStance(1, true);
  std::vector<HumanFrame> frames;
  for (int k = 0; k < 50; ++k) frames.push_back(leaning(model, map, 0.02 * k));
  test::AllocationCounter counter;
  int ok = 0;  // a step that fails early allocates nothing and would prove nothing
  for (const HumanFrame& f : frames) {
    rt.setTargets(f);
    ok += rt.step(0.01) == Status::Ok;
  }
  CHECK(counter.count() == 0);
  CHECK(ok == static_cast<int>(frames.size()));
}

// ------------------------------------------------------------------ foot contact
// What it guards: a stance foot neither slides nor sinks nor tilts while the person's targets
// wander (slip and height of the sole origin and of its corners, computed here from the output
// posture), where the unconstrained step lets it slide by centimetres; a swing foot's corners
// never go below the ground though its targets push it down; a foot that touches down tilted
// is put flat on the ground; the step stays allocation-free.

namespace {

using Grounded =
    Retargeter<LogMap, ActiveSet, JointPositionLimits, JointVelocityLimits, FootContact>;

FootContact soles(const Model& model) {
  FootContact contact(model);
  contact.addFoot("l_sole", 0.16, 0.08);
  contact.addFoot("r_sole", 0.16, 0.08);
  return contact;
}

/// The standing posture's targets, every link turned by a slowly wandering rotation.
struct Wander {
  Wander(const Model& model, const LinkMap& map) : still(leaning(model, map, 0.0)), rng(4) {
    turns.assign(still.orientations.size(), Vector3::Zero());
    rates.assign(still.orientations.size(), Vector3::Zero());
  }
  HumanFrame next(double amplitude) {
    HumanFrame f = still;
    for (std::size_t i = 0; i < turns.size(); ++i) {
      rates[i] = 0.97 * rates[i] + 0.02 * randomUnitVector(rng);
      turns[i] += rates[i];
      if (turns[i].norm() > amplitude) turns[i] *= amplitude / turns[i].norm();
      f.orientations[i] = Quaternion(exp(turns[i]) * still.orientations[i].toRotationMatrix());
    }
    return f;
  }
  HumanFrame still;
  std::mt19937_64 rng;
  std::vector<Vector3> turns, rates;
};

struct Soles {
  double slip = 0, lowest = 1e9, highest = -1e9, tilt = 0;
};

/// Slip (xy from the first tick's place), lowest and highest corner, tilt (rad) of a sole.
void measure(const Model& model, Data& data, const Pose& base, const Eigen::VectorXd& s, int frame,
             const Vector3& start, Soles& out) {
  forwardKinematics(model, data, base, s);
  const Pose sole = updateFramePlacement(model, data, frame);
  out.slip = std::max(out.slip, (sole.p - start).head<2>().norm());
  for (const double sx : {-0.08, 0.08})
    for (const double sy : {-0.04, 0.04}) {
      const double z = sole.act(Vector3(sx, sy, 0)).z();
      out.lowest = std::min(out.lowest, z);
      out.highest = std::max(out.highest, z);
    }
  out.tilt = std::max(out.tilt, std::acos(std::min(1.0, sole.R(2, 2))));
}

/// Initialises on the standing targets, one step puts both feet on the ground, then the left
/// foot is set to swing; returns the contact constraint.
FootContact& standThenLiftLeft(Grounded& rt, const Wander& wander) {
  rt.initialize(wander.still);
  rt.setTargets(wander.still);
  rt.step(0.01);
  FootContact& contact = rt.constraint<FootContact>();
  contact.setStance(0, false);
  return contact;
}

}  // namespace

TEST_CASE("Foot contact: stance feet stay put, flat on the ground", "[balance]") {
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  Grounded rt(model, map, {}, JointPositionLimits(model), JointVelocityLimits(model), soles(model));
  DefaultRetargeter free(model, map);
  Wander wander(model, map), same(model, map);
  rt.initialize(wander.still);
  free.initialize(wander.still);
  Data data(model);
  const int left = model.frameIndex("l_sole");
  rt.setTargets(wander.still);
  REQUIRE(rt.step(0.01) == Status::Ok);  // the first step puts the feet on the ground
  forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
  const Vector3 start = updateFramePlacement(model, data, left).p;
  CHECK(std::abs(start.z()) < 1e-6);
  forwardKinematics(model, data, free.basePose(), free.jointPositions());
  const Vector3 freeStart = updateFramePlacement(model, data, left).p;
  Soles with, without;
  for (int k = 0; k < 400; ++k) {
    rt.setTargets(wander.next(0.5));
    REQUIRE(rt.step(0.01) == Status::Ok);
    measure(model, data, rt.basePose(), rt.jointPositions(), left, start, with);
    free.setTargets(same.next(0.5));
    free.step(0.01);
    measure(model, data, free.basePose(), free.jointPositions(), left, freeStart, without);
  }
  std::printf(
      "stance foot over 4 s of wandering targets: slip %.3f mm, corners %.3f..%.3f mm, "
      "tilt %.4f deg (without FootContact: slip %.1f mm)\n",
      1000 * with.slip, 1000 * with.lowest, 1000 * with.highest, with.tilt * 180 / kPi,
      1000 * without.slip);
  CHECK(with.slip < 1e-3);
  CHECK(with.lowest > -1e-3);
  CHECK(with.highest < 1e-3);
  CHECK(without.slip > 0.01);
}

// What it guards: a held sole does not jitter while the body moves fast about it. The
// velocity rows hold the sole still to first order; the linearisation's drift of each step
// (second order in the step, a few tenths of a mm when a leg swings fast) is compensated from
// the drift of the step before, so that the corners' path along the ground stays well below
// what the deadbeat correction alone leaves (measured over 1.8 s at 200 Hz: 2.0 mm with the
// compensation, 6.1 mm without).
TEST_CASE("Foot contact: a held sole does not jitter while the body moves fast", "[balance]") {
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  Grounded rt(model, map, {}, JointPositionLimits(model), JointVelocityLimits(model), soles(model));
  Wander wander(model, map);
  standThenLiftLeft(rt, wander);
  // Every link's target swung smoothly about its own axis, 0.6 rad at 1.5 Hz: the fast and
  // smooth motion of a dance, not a random one (whose velocity no step can predict).
  std::mt19937_64 rng(11);
  std::vector<Vector3> axes;
  for (std::size_t i = 0; i < wander.still.orientations.size(); ++i)
    axes.push_back(randomUnitVector(rng));
  Data data(model);
  const int right = model.frameIndex("r_sole");
  std::array<Vector3, 4> last;
  last.fill(Vector3::Zero());
  double path = 0;  // summed horizontal travel of the corners, each tick, after the lift-off
  int ok = 0;
  constexpr int kTicks = 400;
  constexpr double dt = 0.005;
  for (int k = 0; k < kTicks; ++k) {
    HumanFrame f = wander.still;
    const double swing = 0.6 * std::sin(2 * kPi * 1.5 * k * dt);
    for (std::size_t i = 0; i < axes.size(); ++i)
      f.orientations[i] =
          Quaternion(exp(swing * axes[i]) * wander.still.orientations[i].toRotationMatrix());
    rt.setTargets(f);
    ok += rt.step(dt) == Status::Ok;
    forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
    const Pose sole = updateFramePlacement(model, data, right);
    int c = 0;
    for (const double sx : {-0.08, 0.08})
      for (const double sy : {-0.04, 0.04}) {
        const Vector3 corner = sole.act(Vector3(sx, sy, 0));
        if (k > 40) path += (corner - last[std::size_t(c)]).head<2>().norm();
        last[std::size_t(c++)] = corner;
      }
  }
  std::printf("held sole under fast targets at 200 Hz: corners' path %.3f mm over %.1f s\n",
              1000 * path, (kTicks - 41) * dt);
  CHECK(ok == kTicks);
  CHECK(path < 3e-3);
}

TEST_CASE("Foot contact: a swing foot does not sink, touchdown flattens it", "[balance]") {
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  Grounded rt(model, map, {}, JointPositionLimits(model), JointVelocityLimits(model), soles(model));
  Wander wander(model, map);
  FootContact& contact = standThenLiftLeft(rt, wander);  // lift the left foot ...
  Data data(model);
  const int left = model.frameIndex("l_sole");
  Soles swing;
  for (int k = 0; k < 300; ++k) {  // ... while its targets wander, down into the ground too
    rt.setTargets(wander.next(0.8));
    REQUIRE(rt.step(0.01) == Status::Ok);
    measure(model, data, rt.basePose(), rt.jointPositions(), left, Vector3::Zero(), swing);
  }
  std::printf("swing foot: lowest corner %.3f mm, highest %.1f mm\n", 1000 * swing.lowest,
              1000 * swing.highest);
  CHECK(swing.lowest > -1e-3);
  CHECK(swing.highest > 0.005);  // it did leave the ground
  contact.setStance(0, true);    // touchdown wherever it is: flat on the ground in 0.3 s
  rt.setTargets(wander.still);
  for (int k = 0; k < 30; ++k) REQUIRE(rt.step(0.01) == Status::Ok);
  Soles landed;
  measure(model, data, rt.basePose(), rt.jointPositions(), left, Vector3::Zero(), landed);
  CHECK(std::abs(landed.lowest) < 1e-3);
  CHECK(std::abs(landed.highest) < 1e-3);
  CHECK(landed.tilt < 1e-3);
  CHECK(std::abs(contact.anchor(0).p.z()) == 0.0);
  std::vector<HumanFrame> frames;
  for (int k = 0; k < 50; ++k) frames.push_back(wander.next(0.5));
  test::AllocationCounter counter;
  int ok = 0;  // a step that fails early allocates nothing and would prove nothing
  for (const HumanFrame& f : frames) {
    rt.setTargets(f);
    ok += rt.step(0.01) == Status::Ok;
  }
  CHECK(counter.count() == 0);
  CHECK(ok == static_cast<int>(frames.size()));
}

// Guards the phases of a foot that steps (FootContact): a lift-off rises flat where it stood
// (no corner drags along the ground), the swing sole's corners keep kClearance above the ground
// though its targets push it down, and a touchdown while tilted is turned level in the air,
// its lowest corner kept kHover up, before it is put down flat (no corner lands first).
TEST_CASE("Foot contact: a foot lifts flat in place, swings clear, and lands level", "[balance]") {
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  Grounded rt(model, map, {}, JointPositionLimits(model), JointVelocityLimits(model), soles(model));
  Wander wander(model, map);
  FootContact& contact = standThenLiftLeft(rt, wander);
  Data data(model);
  const int left = model.frameIndex("l_sole");
  forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
  const Vector3 start = updateFramePlacement(model, data, left).p;
  Soles lifting, swing;
  int liftSteps = 0;
  for (int k = 0; k < 300; ++k) {
    const bool wasLifting = contact.phase(0) == FootContact::Phase::Lifting;
    rt.setTargets(wander.next(0.8));
    REQUIRE(rt.step(0.01) == Status::Ok);
    if (wasLifting && contact.phase(0) == FootContact::Phase::Lifting) {
      measure(model, data, rt.basePose(), rt.jointPositions(), left, start, lifting);
      ++liftSteps;
    } else if (contact.phase(0) == FootContact::Phase::Swing) {
      measure(model, data, rt.basePose(), rt.jointPositions(), left, start, swing);
    }
  }
  std::printf(
      "lift-off: %d steps, moved %.2e m, tilt %.2e deg; swing: lowest corner %.3f mm, "
      "tilt up to %.1f deg\n",
      liftSteps, lifting.slip, lifting.tilt * 180 / kPi, 1000 * swing.lowest,
      swing.tilt * 180 / kPi);
  CHECK(liftSteps > 0);
  CHECK(liftSteps * 0.01 <= FootContact::kLiftTimeout);
  CHECK(lifting.slip < 2e-4);  // the linearisation's drift at 100 Hz (measured 6.2e-5 m)
  CHECK(lifting.tilt < 5e-4);
  CHECK(swing.lowest > FootContact::kClearance - 1e-4);
  // The leg swung forward by 0.5 rad, the foot with it (tilted), then a touchdown there:
  // levelled in the air, then put down.
  HumanFrame forward = wander.still;
  for (const MappedLink& link : map.links)
    if (link.robotLink.rfind("l_", 0) == 0 && link.robotLink.find("hip") == std::string::npos &&
        link.robotLink.find("shoulder") == std::string::npos &&
        link.robotLink.find("arm") == std::string::npos &&
        link.robotLink.find("elbow") == std::string::npos &&
        link.robotLink.find("wrist") == std::string::npos &&
        link.robotLink.find("hand") == std::string::npos)
      forward.orientations[link.segment] =
          Quaternion(axisAngle(Vector3::UnitY(), -0.5) *
                     forward.orientations[link.segment].toRotationMatrix());
  rt.setTargets(forward);
  for (int k = 0; k < 100; ++k) REQUIRE(rt.step(0.01) == Status::Ok);
  forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
  const double tiltAtTouchdown =
      std::acos(std::min(1.0, updateFramePlacement(model, data, left).R(2, 2)));
  REQUIRE(tiltAtTouchdown > 2 * kPi / 180);
  contact.setStance(0, true);
  rt.setTargets(wander.still);
  double lowestWhileTilted = 1e9, tiltWhenDown = -1;
  int steps = 0;
  for (; steps < 100 && !contact.grounded(0); ++steps) {
    REQUIRE(rt.step(0.01) == Status::Ok);
    Soles now;
    measure(model, data, rt.basePose(), rt.jointPositions(), left, Vector3::Zero(), now);
    if (now.tilt > FootContact::kLevel) lowestWhileTilted = std::min(lowestWhileTilted, now.lowest);
    if (tiltWhenDown < 0 && now.lowest < 0.002) tiltWhenDown = now.tilt;  // a corner reached the
  }                                                                       // ground's 2 mm band
  Soles landed;
  measure(model, data, rt.basePose(), rt.jointPositions(), left, Vector3::Zero(), landed);
  std::printf(
      "touchdown at %.1f deg of tilt: lowest corner %.3f mm while tilted, %.4f deg when a "
      "corner came down, on the ground in %d steps\n",
      tiltAtTouchdown * 180 / kPi, 1000 * lowestWhileTilted, tiltWhenDown * 180 / kPi, steps);
  CHECK(lowestWhileTilted > FootContact::kHover - 1e-4);
  CHECK(tiltWhenDown >= 0);
  CHECK(tiltWhenDown < FootContact::kLevel + 1e-3);
  CHECK(contact.grounded(0));
  CHECK(std::abs(landed.lowest) < 1e-4);
  CHECK(std::abs(landed.highest) < 1e-4);
}

// Guards the relaxation of equality rows: a foot put down in the air while the legs cannot
// move (their limits pinned to the posture) asks for a correction no step can give; the rows
// are then held at zero velocity, so the other stance foot stays exactly where it is while the
// upper body follows its targets — dropping the rows instead (as before) let the base, and the
// stance foot with it, follow the targets.
TEST_CASE("Foot contact: a turned anchor pivots the stance foot in place", "[balance]") {
  // What it guards: turnAnchor turns a held foot about the vertical through its sole's centre
  // (the pivot of the offline schedule): the sole follows the turned anchor, stays flat and on
  // the ground, and its centre does not travel; a foot in swing has no anchor to turn.
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  Grounded rt(model, map, {}, JointPositionLimits(model), JointVelocityLimits(model), soles(model));
  Wander wander(model, map);
  rt.initialize(wander.still);
  rt.setTargets(wander.still);
  REQUIRE(rt.step(0.01) == Status::Ok);
  Data data(model);
  const int left = model.frameIndex("l_sole");
  forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
  const Pose start = updateFramePlacement(model, data, left);
  FootContact& contact = rt.constraint<FootContact>();
  for (int k = 0; k < 10; ++k) {  // 0.3 rad in ten ticks, as the schedule's pivot rate gives
    REQUIRE(contact.turnAnchor(0, 0.03));
    rt.setTargets(wander.still);
    REQUIRE(rt.step(0.01) == Status::Ok);
  }
  for (int k = 0; k < 20; ++k) {
    rt.setTargets(wander.still);
    REQUIRE(rt.step(0.01) == Status::Ok);
  }
  forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
  const Pose end = updateFramePlacement(model, data, left);
  const double heading =
      std::atan2(end.R(1, 0), end.R(0, 0)) - std::atan2(start.R(1, 0), start.R(0, 0));
  std::printf("pivot of 0.3 rad: heading %.6f rad, centre moved %.4f mm, tilt %.5f deg\n", heading,
              1000 * (end.p - start.p).norm(), std::acos(std::min(1.0, end.R(2, 2))) * 180 / kPi);
  CHECK(heading == Approx(0.3).margin(1e-4));
  CHECK((end.p - start.p).norm() < 1e-4);
  CHECK(end.R(2, 2) > std::cos(1e-3));
  CHECK(!contact.turnAnchor(0, std::numeric_limits<double>::quiet_NaN()));
  CHECK(!contact.turnAnchor(7, 0.1));
  contact.setStance(0, false);
  CHECK(!contact.turnAnchor(0, 0.1));  // in the air: nothing to turn
}

TEST_CASE("Foot contact: an impossible correction holds the feet still", "[balance]") {
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  Grounded rt(model, map, {}, JointPositionLimits(model), JointVelocityLimits(model), soles(model));
  Wander wander(model, map);
  FootContact& contact = standThenLiftLeft(rt, wander);
  for (int k = 0; k < 100; ++k) {
    rt.setTargets(wander.next(0.8));
    REQUIRE(rt.step(0.01) == Status::Ok);
  }
  Data data(model);
  const int left = model.frameIndex("l_sole"), right = model.frameIndex("r_sole");
  forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
  REQUIRE(updateFramePlacement(model, data, left).p.z() > 0.01);  // up in the air
  for (int v = 0; v < model.variableCount(); ++v) {
    const std::string& name = model.variable(v).name;
    if (name.find("hip") != std::string::npos || name.find("knee") != std::string::npos ||
        name.find("ankle") != std::string::npos)
      rt.constraint<JointPositionLimits>().setLimits(name, rt.jointPositions()[v],
                                                     rt.jointPositions()[v]);
  }
  contact.setStance(0, true);  // touchdown in the air, legs frozen: no step can put it down
  const Vector3 rightStart = updateFramePlacement(model, data, right).p;
  double slip = 0, moved = 0;
  const Eigen::VectorXd start = rt.jointPositions();
  std::vector<HumanFrame> frames;
  for (int k = 0; k < 50; ++k) frames.push_back(wander.next(0.8));
  long allocations = 0;  // the relaxation path is part of step(): it allocates nothing either
  test::AllocationCounter counter;
  for (const HumanFrame& f : frames) {
    const long before = static_cast<long>(counter.count());
    rt.setTargets(f);
    const Status status = rt.step(0.01);
    allocations += static_cast<long>(counter.count()) - before;
    CHECK(status == Status::ConstraintsInfeasible);
    CHECK((rt.relaxedConstraints() & (1u << 2)) != 0);  // FootContact, the third constraint
    forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
    slip = std::max(slip, (updateFramePlacement(model, data, right).p - rightStart).norm());
    moved = std::max(moved, (rt.jointPositions() - start).lpNorm<Eigen::Infinity>());
  }
  std::printf("frozen legs, foot put down in the air: stance foot moved %.2e m, joints %.3f rad\n",
              slip, moved);
  CHECK(slip < 1e-9);
  CHECK(moved > 0.01);  // the arms still follow their targets
  CHECK(allocations == 0);
}

// Guards the safe answer to an iteration limit: an unfinished iterate is not integrated (a free
// variable such as the base's could be anywhere); the posture is held and ν is 0.
// Both solvers of a bounds-only step: the tree solver (the default) and the dense ActiveSet.
TEST_CASE("Retargeter: an iteration limit holds the posture", "[balance]") {
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  const auto run = [&]<class Backend>(bool tree) {
    CAPTURE(tree);
    Retargeter<LogMap, Backend, JointPositionLimits, JointVelocityLimits> rt(model, map);
    REQUIRE((rt.qpPath() == QpPath::Tree) == tree);
    Wander wander(model, map);
    rt.initialize(wander.still);
    if constexpr (requires { rt.backend().tree(); }) {
      rt.backend().tree().options.maxIterations = 1;
      rt.backend().tree().options.warmStart = false;
    } else {
      rt.backend().options.maxIterations = 1;
      rt.backend().options.warmStart = false;
    }
    int limited = 0;
    for (int k = 0; k < 50; ++k) {
      rt.setTargets(wander.next(2.5));  // far beyond the limits: many bounds to add
      const Eigen::VectorXd before = rt.jointPositions();
      const Pose base = rt.basePose();
      const Status status = rt.step(0.01);
      if (status != Status::IterationLimit) continue;
      ++limited;
      CHECK(rt.jointPositions() == before);
      CHECK(rt.basePose().p == base.p);
      CHECK(rt.velocity().isZero(0.0));
    }
    std::printf("iteration limit of 1 (%s): %d of 50 steps held\n", tree ? "tree" : "dense",
                limited);
    CHECK(limited > 0);
  };
  run.template operator()<TreeOrDense<ActiveSet>>(true);
  run.template operator()<ActiveSet>(false);
}

// ------------------------------------------------------------------ the contact schedule
// What it guards: a lift-off waits until the CoM is over the remaining foot (and is counted);
// the foot waiting no longer counts for the support, so the CoM can move; the last foot on the
// ground waits for another however long (no robot flight); any other hold ends after maxHold
// (counted as forced);
// the preview moves the support before the lift-off; a person in the air leaves the support on
// the foot the CoM is most over.

TEST_CASE("Contact schedule: lift-offs wait for the weight", "[balance]") {
  const auto soles = test::sideBySideSoles();
  const Eigen::Vector2d middle(0, 0), overRight(0, -0.1), overLeft(0, 0.1);
  const bool both[] = {true, true}, rightOnly[] = {false, true}, leftOnly[] = {true, false},
             none[] = {false, false};
  SECTION("a lift-off waits until the CoM is over the other foot") {
    ContactSchedule schedule(2);
    schedule.update(both, nullptr, middle, soles.data(), 0.01);
    CHECK((schedule.contact(0) && schedule.contact(1) && schedule.support(0)));
    schedule.update(rightOnly, nullptr, middle, soles.data(), 0.01);
    CHECK(schedule.contact(0));   // held on the ground ...
    CHECK(!schedule.support(0));  // ... but no longer counted: the CoM goes to the right foot
    CHECK(schedule.support(1));
    CHECK(schedule.held() == 1);
    schedule.update(rightOnly, nullptr, overRight, soles.data(), 0.01);
    CHECK(!schedule.contact(0));  // the weight is over: it lifts
    CHECK(schedule.delayedLiftOffs() == 1);
    CHECK(schedule.forcedLiftOffs() == 0);
    CHECK(schedule.longestHold() == Approx(0.01));
  }
  SECTION("the last foot waits for another, however long; a hold ends after maxHold") {
    ContactScheduleOptions options;
    options.maxHold = 0.05;
    ContactSchedule schedule(2, options);
    schedule.update(rightOnly, nullptr, overRight, soles.data(), 0.01);
    REQUIRE(!schedule.contact(0));
    for (int k = 0; k < 20; ++k) {
      schedule.update(none, nullptr, overRight, soles.data(), 0.01);  // the person jumps
      CHECK(schedule.contact(1));
      CHECK(schedule.support(1));
    }
    schedule.update(both, nullptr, overRight, soles.data(), 0.01);  // lands on both feet
    for (int k = 0; k < 4; ++k) {  // lifts the right, the CoM stays over it: held ...
      schedule.update(leftOnly, nullptr, overRight, soles.data(), 0.01);
      CHECK(schedule.contact(1));
    }
    for (int k = 0; k < 3; ++k) schedule.update(leftOnly, nullptr, overRight, soles.data(), 0.01);
    CHECK(!schedule.contact(1));  // ... until maxHold
    CHECK(schedule.forcedLiftOffs() == 1);
  }
  SECTION("the preview moves the support before the lift-off") {
    ContactSchedule schedule(2);
    const bool leftSoon[] = {true, false};
    schedule.update(both, leftSoon, middle, soles.data(), 0.01);
    CHECK((schedule.contact(0) && schedule.contact(1)));
    CHECK(!schedule.support(0));
    CHECK(schedule.support(1));
    const bool bothSoon[] = {true, true};  // both due: the preview is ignored
    schedule.update(both, bothSoon, middle, soles.data(), 0.01);
    CHECK((schedule.support(0) && schedule.support(1)));
  }
  SECTION("a person in the air: the support is the foot the CoM is most over") {
    ContactSchedule schedule(2);
    schedule.update(none, nullptr, Eigen::Vector2d(0, 0.03), soles.data(), 0.01);
    CHECK((schedule.contact(0) && schedule.contact(1)));
    CHECK(schedule.support(0));
    CHECK(!schedule.support(1));
    schedule.update(none, nullptr, overLeft, soles.data(), 0.01);
    CHECK(!schedule.contact(1));  // the weight is on the left: the right lifts
    CHECK(schedule.contact(0));   // the left waits for a touchdown
  }
  CHECK_THROWS_WITH(ContactSchedule(5), Catch::Contains("feet"));
}

TEST_CASE("Contact schedule: steps to turn and pivots", "[balance]") {
  // What it guards: a stance foot the person turned beyond turnStart steps (off the CoM's
  // support at once, lifted once the weight is over the other foot, down once within turnEnd
  // or after turnTimeout); what a step could not reach is not stepped for again until the
  // target moves turnStart beyond it; below turnStart nothing happens; a foot alone on the
  // ground pivots at pivotRate once beyond pivotStart: on the person's foot towards its heading,
  // with the person in the air towards the base's (the hip's twist; a leg swung round is no
  // turn), never through the person's swing of that foot, and never with pivots off.
  const auto soles = test::sideBySideSoles();
  const Eigen::Vector2d middle(0, 0), overRight(0, -0.1), overLeft(0, 0.1);
  const bool both[] = {true, true}, leftOnly[] = {true, false}, rightOnly[] = {false, true},
             none[] = {false, false};
  constexpr double deg = kPi / 180;
  auto turned = [](double left, double right = 0.0) {
    ContactSchedule::Turns t;
    t.feet[0] = left;
    t.feet[1] = right;
    return t;
  };
  SECTION("a step to turn") {
    ContactSchedule schedule(2);
    auto t = turned(20 * deg);
    schedule.update(both, nullptr, middle, soles.data(), 0.01, nullptr, &t);
    CHECK((!schedule.turning(0) && schedule.support(0)));  // below turnStart: stays
    t = turned(30 * deg);
    schedule.update(both, nullptr, middle, soles.data(), 0.01, nullptr, &t);
    CHECK(schedule.turning(0));
    CHECK(schedule.contact(0));   // waits for the weight ...
    CHECK(!schedule.support(0));  // ... which goes to the other foot
    CHECK(schedule.support(1));
    schedule.update(both, nullptr, overRight, soles.data(), 0.01, nullptr, &t);
    CHECK(!schedule.contact(0));  // lifted
    t = turned(10 * deg);
    schedule.update(both, nullptr, overRight, soles.data(), 0.01, nullptr, &t);
    CHECK((schedule.turning(0) && !schedule.contact(0)));  // still turning in the air
    t = turned(4 * deg);
    schedule.update(both, nullptr, overRight, soles.data(), 0.01, nullptr, &t);
    CHECK(!schedule.turning(0));
    schedule.update(both, nullptr, overRight, soles.data(), 0.01, nullptr, &t);
    CHECK(schedule.contact(0));  // lands
    CHECK(schedule.turnSteps() == 1);
    CHECK(schedule.pivots() == 0);
  }
  SECTION("an unreachable heading is not stepped for again") {
    ContactSchedule schedule(2);
    auto t = turned(40 * deg);
    schedule.update(both, nullptr, overRight, soles.data(), 0.01, nullptr, &t);
    schedule.update(both, nullptr, overRight, soles.data(), 0.01, nullptr, &t);
    REQUIRE(!schedule.contact(0));
    t = turned(20 * deg);  // the hip's limit: 20 degrees short, for the whole timeout
    for (int k = 0; k < 51 && schedule.turning(0); ++k)
      schedule.update(both, nullptr, overRight, soles.data(), 0.01, nullptr, &t);
    CHECK(!schedule.turning(0));
    schedule.update(both, nullptr, overRight, soles.data(), 0.01, nullptr, &t);
    CHECK(schedule.contact(0));
    t = turned(44 * deg);  // 24 degrees beyond what was reached: no step
    schedule.update(both, nullptr, middle, soles.data(), 0.01, nullptr, &t);
    CHECK(!schedule.turning(0));
    t = turned(46 * deg);
    schedule.update(both, nullptr, middle, soles.data(), 0.01, nullptr, &t);
    CHECK(schedule.turning(0));
    CHECK(schedule.turnSteps() == 2);
  }
  SECTION("a foot alone on the ground pivots") {
    ContactScheduleOptions options;
    ContactSchedule schedule(2, options);
    schedule.update(leftOnly, nullptr, overLeft, soles.data(), 0.01);
    REQUIRE((schedule.contact(0) && !schedule.contact(1)));
    auto t = turned(options.pivotStart - 5 * deg);
    schedule.update(leftOnly, nullptr, overLeft, soles.data(), 0.01, nullptr, &t);
    CHECK(schedule.pivotTurn(0) == 0.0);  // below pivotStart: the hip takes it
    t = turned(-(options.pivotStart + 15 * deg));
    schedule.update(leftOnly, nullptr, overLeft, soles.data(), 0.01, nullptr, &t);
    CHECK(schedule.pivotTurn(0) == Approx(-options.pivotRate * 0.01));
    CHECK(schedule.pivotTurn(1) == 0.0);
    t = turned(-20 * deg);  // still pivoting, down to turnEnd
    schedule.update(leftOnly, nullptr, overLeft, soles.data(), 0.01, nullptr, &t);
    CHECK(schedule.pivotTurn(0) == Approx(-options.pivotRate * 0.01));
    t = turned(-0.01 * deg);
    schedule.update(leftOnly, nullptr, overLeft, soles.data(), 0.01, nullptr, &t);
    CHECK(schedule.pivotTurn(0) == 0.0);
    CHECK(schedule.pivots() == 1);
    // The person's left foot swings, the right bears the weight.
    t = turned(-(options.pivotStart + 15 * deg));
    schedule.update(rightOnly, nullptr, overLeft, soles.data(), 0.01, nullptr, &t);
    CHECK(schedule.contact(0));           // held for the weight, ...
    CHECK(schedule.pivotTurn(0) == 0.0);  // ... not turned with the swing foot's target
    CHECK(schedule.turnSteps() == 0);
  }
  SECTION("in the air, the foot pivots with the body, not with a swung leg") {
    ContactScheduleOptions options;
    ContactSchedule schedule(2, options);
    schedule.update(leftOnly, nullptr, overLeft, soles.data(), 0.01);
    auto t = turned(90 * deg);  // a leg swung round in a jump: the body still faces the foot
    schedule.update(none, nullptr, overLeft, soles.data(), 0.01, nullptr, &t);
    CHECK(schedule.pivotTurn(0) == 0.0);
    // The body turned in the air: the hip would twist beyond pivotStart.
    t.twist[0] = options.pivotStart + 5 * deg;
    schedule.update(none, nullptr, overLeft, soles.data(), 0.01, nullptr, &t);
    CHECK(schedule.pivotTurn(0) == Approx(options.pivotRate * 0.01));
    CHECK(schedule.pivots() == 1);
  }
  SECTION("pivots off") {
    ContactScheduleOptions options;
    options.pivots = false;
    ContactSchedule schedule(2, options);
    schedule.update(leftOnly, nullptr, overLeft, soles.data(), 0.01);
    auto t = turned(90 * deg);
    schedule.update(leftOnly, nullptr, overLeft, soles.data(), 0.01, nullptr, &t);
    CHECK(schedule.pivotTurn(0) == 0.0);
    CHECK(schedule.pivots() == 0);
  }
  ContactScheduleOptions bad;
  bad.turnEnd = bad.turnStart;
  CHECK_THROWS_WITH(ContactSchedule(2, bad), Catch::Contains("turnEnd < turnStart"));
}

// ------------------------------------------------------------------ offline: files to feet
// What it guards: the mapping file's `feet` entry parses (and its faults name file and line);
// the stance detector's hysteresis; the offline loop with --contacts --balance on the shipped
// humanoid and person keeps the stance soles put and on the ground and the CoM over them,
// measured from the written postures, where the same run without them does not.

TEST_CASE("Mapping files: feet", "[balance]") {
  const std::string head =
      "floating_base: true\nbase: {human: Pelvis, robot: root_link}\n"
      "links:\n  - {human: T8, robot: chest}\n";
  const MappingFile m = parseMapping(
      head +
          "feet:\n  left: {frame: l_foot, size: [0.2, 0.1], offset: [0.04, 0, -0.08]}\n"
          "  right: {frame: r_sole, size: [0.12, 0.06], human: RightToe}\n",
      "feet.yaml");
  REQUIRE(m.feet.size() == 2);
  CHECK(m.feet[0].frame == "l_foot");
  CHECK(m.feet[0].human == "LeftFoot");
  CHECK(m.feet[0].offset.z() == -0.08);
  CHECK(m.feet[1].human == "RightToe");
  CHECK(m.feet[1].length == 0.12);
  CHECK_THROWS_WITH(parseMapping(head + "feet:\n  left: {frame: l_sole}\n", "f.yaml"),
                    Catch::Contains("f.yaml:6") && Catch::Contains("'size'"));
  CHECK_THROWS_WITH(parseMapping(head + "feet:\n  middle: {frame: x, size: [1, 1]}\n", "f.yaml"),
                    Catch::Contains("unknown key 'middle'"));
  CHECK_THROWS_WITH(
      parseMapping(head + "feet:\n  left: {frame: l_sole, size: [0.1, -1]}\n", "f.yaml"),
      Catch::Contains("'size' must be > 0"));
  // The free axis: found from the joints unless named.
  CHECK(m.feet[0].freeAxis == "auto");
  CHECK(parseMapping(head + "feet:\n  left: {frame: l_sole, size: [0.1, 0.05], free_axis: roll}\n",
                     "f.yaml")
            .feet[0]
            .freeAxis == "roll");
  CHECK_THROWS_WITH(
      parseMapping(head + "feet:\n  left: {frame: l_sole, size: [0.1, 0.05], free_axis: yaw}\n",
                   "f.yaml"),
      Catch::Contains("f.yaml:6") &&
          Catch::Contains("free_axis: expected auto, none, roll or pitch, got 'yaw'"));
  // The offline defaults (what `retarget run` turns on for this robot unasked).
  const std::string feet = "feet:\n  left: {frame: l_sole, size: [0.1, 0.05]}\n";
  const MappingFile o = parseMapping(
      head + feet + "offline: {contacts: true, balance: true, base_position: true, smooth: 0.1}\n",
      "f.yaml");
  CHECK((o.offline.contacts && o.offline.balance && o.offline.basePosition));
  CHECK(o.offline.smooth == 0.1);
  CHECK(!m.offline.contacts);  // off unless asked
  CHECK_THROWS_WITH(parseMapping(head + feet + "offline: {jump: true}\n", "f.yaml"),
                    Catch::Contains("f.yaml:7") && Catch::Contains("unknown key 'jump'"));
  CHECK_THROWS_WITH(parseMapping(head + feet + "offline: {smooth: -1}\n", "f.yaml"),
                    Catch::Contains("'smooth'"));
  CHECK_THROWS_WITH(parseMapping(head + "offline: {balance: true}\n", "f.yaml"),
                    Catch::Contains("needs 'feet'"));
}

TEST_CASE("Stance detector: height and speed with hysteresis", "[balance]") {
  StanceOptions frameToFrame;
  frameToFrame.speedWindow = 0.0;  // the speed between consecutive frames
  StanceDetector detector({0, 1, -1, -1}, 2, frameToFrame);
  HumanFrame frame(2);
  auto at = [&](double zLeft, double zRight) {
    frame.positions[0] = Vector3(0, 0.1, zLeft);
    frame.positions[1] = Vector3(0, -0.1, zRight);
    detector.update(frame, 0.01);
    return std::make_pair(detector.stance(0), detector.stance(1));
  };
  CHECK(at(0.08, 0.08) == std::make_pair(true, true));   // both at the same height: standing
  CHECK(at(0.12, 0.08) == std::make_pair(false, true));  // left lifted 4 cm, and fast
  CHECK(at(0.125, 0.08) == std::make_pair(false, true));
  CHECK(at(0.10, 0.08) == std::make_pair(false, true));   // 2 cm up, but 2.5 m/s: still swing
  CHECK(at(0.10, 0.08) == std::make_pair(true, true));    // low and still: stance
  CHECK(at(0.10, 0.08) == std::make_pair(true, true));    // 2 cm up and still: stays
  CHECK(at(0.125, 0.08) == std::make_pair(false, true));  // 4.5 cm, but 2.5 m/s: lift-off
}

// Guards the speed window: CMU takes repeat frames, so that a foot moving slowly (0.5 m/s, in
// stance by the thresholds) shows 0 and 1 m/s between alternate frames; frame to frame, it left
// stance (1 > speedOff 0.7); over the 50 ms window it stays. A foot really moving at 1 m/s still
// leaves stance.
TEST_CASE("Stance detector: the speed is taken over a window", "[balance]") {
  auto stanceAfter = [](double speed, bool repeatFrames, double window) {
    StanceOptions options;
    options.speedWindow = window;
    StanceDetector detector({0, 1, -1, -1}, 2, options);
    HumanFrame frame(2);
    const double dt = 1.0 / 120;
    bool alwaysStance = true;
    double x = 0;
    for (int k = 0; k < 120; ++k) {
      if (!repeatFrames || k % 2 == 1) x = speed * dt * k;  // a repeat keeps the last position
      frame.positions[0] = Vector3(x, 0.1, 0.08);
      frame.positions[1] = Vector3(0, -0.1, 0.08);
      detector.update(frame, dt);
      alwaysStance = alwaysStance && detector.stance(0);
    }
    return alwaysStance;
  };
  CHECK(stanceAfter(0.5, true, 0.05));
  CHECK(!stanceAfter(0.5, true, 0.0));  // frame to frame: the repeats read as 1 m/s
  CHECK(stanceAfter(0.5, false, 0.05));
  CHECK(!stanceAfter(1.0, false, 0.05));
}

TEST_CASE("Offline loop: contacts and balance on the shipped humanoid", "[balance]") {
  const MappingFile file =
      loadMapping((test::sourceDir() / "configs/retarget_humanoid.yaml").string());
  REQUIRE(file.feet.size() == 2);
  const Model robot = humanoid();
  const Motion motion = ProceduralHumanMotion{}.record(4.0, 100.0);
  const LinkMap map = resolveMapping(file, robot, motion);
  auto run = [&](bool on) {
    OfflineOptions o;
    o.contacts = o.balance = on;
    return retargetMotion<LogMap>(
        robot, file, map, motion, 0.0,
        [](const HumanFrame&, const Pose&, const Eigen::VectorXd&) {}, o);
  };
  const RetargetingSummary off = run(false), on = run(true);
  std::printf(
      "humanoid, procedural person, 4 s: CoM over the soles %.1f%% / %.1f%%, slip %.2f / "
      "%.2f mm, deepest corner %.2f / %.2f mm (off / on)\n",
      100.0 * off.comInside / std::max(1L, off.supportedFrames),
      100.0 * on.comInside / std::max(1L, on.supportedFrames), 1000 * off.worstSlip,
      1000 * on.worstSlip, 1000 * off.worstPenetration, 1000 * on.worstPenetration);
  REQUIRE(on.supportedFrames > 0);
  CHECK(on.notOk == 0);
  CHECK(on.comInside == on.supportedFrames);
  CHECK(on.worstSlip < 2e-3);
  CHECK(on.worstPenetration < 1e-3);
  CHECK(on.meanOverLinks() < off.meanOverLinks() + 0.2);  // the upper body still tracks
  // --base-position: the base follows the pelvis, its travel scaled by the leg-length ratio.
  // Guards the target (scale, world turn, the ground offset): with nothing else on the base's
  // position (no contacts), deadbeat tracking puts the base on it each frame, so its path from
  // the first frame is scale × the pelvis's path, turned into the robot's world (to 1e-6 m: the
  // regularisation's share).
  {
    OfflineOptions tracking;
    tracking.basePosition = true;
    const int pelvis = motion.findSegment(file.links[std::size_t(file.baseLink)].human);
    REQUIRE(pelvis >= 0);
    std::vector<Vector3> path, pelvisPath;
    const RetargetingSummary tracked = retargetMotion<LogMap>(
        robot, file, map, motion, 0.0,
        [&](const HumanFrame& f, const Pose& base, const Eigen::VectorXd&) {
          path.push_back(base.p);
          pelvisPath.push_back(f.positions[std::size_t(pelvis)]);
        },
        tracking);
    const double scale = tracked.baseScale;
    CHECK(scale > 0.3);
    CHECK(scale < 3.0);
    double worst = 0, travel = 0;
    for (std::size_t k = 1; k < path.size(); ++k) {
      travel = std::max(travel, (pelvisPath[k] - pelvisPath.front()).norm());
      const Vector3 expected =
          scale * (map.robotWorld_R_humanWorld * (pelvisPath[k] - pelvisPath.front()));
      worst = std::max(worst, (path[k] - path.front() - expected).norm());
    }
    std::printf(
        "base position: leg-length ratio %.3f; pelvis moved %.1f mm, base off its target "
        "%.1e m\n",
        scale, 1000 * travel, worst);
    CHECK(worst < 1e-6);
    CHECK(travel > 0.01);  // the person's pelvis did move (it dips with the knees)
    MappingFile noLegs = file;
    noLegs.links.erase(std::remove_if(noLegs.links.begin(), noLegs.links.end(),
                                      [](const MappingFile::Link& l) {
                                        return l.human.find("Leg") != std::string::npos;
                                      }),
                       noLegs.links.end());
    noLegs.baseLink = file.baseLink;
    CHECK_THROWS_WITH(legLengthRatio(robot, noLegs, motion), Catch::Contains("UpperLeg"));
  }
  // --contacts without feet in the mapping is an error naming the file.
  MappingFile bare = file;
  bare.feet.clear();
  OfflineOptions o;
  o.contacts = true;
  CHECK_THROWS_WITH(retargetMotion<LogMap>(
                        robot, bare, map, motion, 0.0,
                        [](const HumanFrame&, const Pose&, const Eigen::VectorXd&) {}, o),
                    Catch::Contains("feet"));
}

// ------------------------------------------------------------------ soles a robot cannot hold flat
// What it guards: the free axis is found from the joints (none for full ankles, roll for
// pitch-only ankles, pitch for roll-only ones); with both feet down and the legs spread by the
// targets, pitch-only ankles rest the soles on their inner edges, which neither slide nor
// leave the ground, with no corner in it and every step Ok (held flat instead, as before, the
// same steps fail); a sole then held flat turns back flat about that edge; and the offline
// loop on the generated pitch-only humanoid keeps every step Ok, with the CoM over the corners
// on the ground on every frame, measured from the output by MotionQuality.

namespace {

Model pitchOnlyAnkles() {  // the generator's (committed as models/, checked in test_generators)
  return loadUrdf((test::sourceDir() / "models/retarget_humanoid_pitch_ankles.urdf").string(),
                  Base::Floating);
}

/// Targets from the robot's own posture `s` (base upright, 0.9 m up).
HumanFrame postureTargets(const Model& model, const LinkMap& map, const Eigen::VectorXd& s) {
  Data data(model);
  forwardKinematics(model, data, Pose{Matrix3::Identity(), Vector3(0, 0, 0.9)}, s);
  HumanFrame frame(static_cast<int>(map.segments.size()));
  for (const MappedLink& link : map.links) {
    const Frame& f = model.frame(model.frameIndex(link.robotLink));
    frame.orientations[link.segment] = Quaternion(Matrix3(data.oMb[f.body].R * f.body_M_frame.R));
  }
  return frame;
}

struct EdgeRun {
  int ok = 0;
  double innerSlip = 0, innerHighest = 0, lowest = 0, outerLowest = 1e9;
  double heldTilt = 0;  // the left sole's tilt after it was held flat (rad)
};

/// Both feet anchored with the legs spread by `spread` of hip roll each, then 1 s of targets
/// that sway the spread by ±0.1 rad and bend the knees (then, with `holdLeft`, 1 s more with
/// the left sole held flat); the inner edges' corners (computed here from the 16 × 8 cm sole
/// rectangles) measured against where they were after the first step.
EdgeRun spreadLegs(const Model& model, SoleFreeAxis free, double spread, bool holdLeft = false) {
  const LinkMap map = test::selfMap(model);
  FootContact contact = soles(model);
  contact.setFreeAxis(0, free);
  contact.setFreeAxis(1, free);
  Grounded rt(model, map, {}, JointPositionLimits(model), JointVelocityLimits(model), contact);
  const auto posture = [&](double roll, double knee) {
    Eigen::VectorXd s = Eigen::VectorXd::Zero(model.variableCount());
    for (const char* side : {"l_", "r_"}) {
      s[model.variableIndex(std::string(side) + "hip_roll")] = roll;
      s[model.variableIndex(std::string(side) + "hip_pitch")] = 0.5 * knee;
      s[model.variableIndex(std::string(side) + "knee")] = knee;
      s[model.variableIndex(std::string(side) + "ankle_pitch")] = -0.5 * knee;
    }
    return postureTargets(model, map, s);
  };
  Data data(model);
  const int frames[] = {model.frameIndex("l_sole"), model.frameIndex("r_sole")};
  const auto corner = [&](int foot, double x, double y) {
    return updateFramePlacement(model, data, frames[foot]).act(Vector3(x, y, 0));
  };
  // Standing spread, the lowest corners on the ground, and the feet anchored there.
  rt.initialize(posture(spread, 0.0));
  Eigen::VectorXd spreadPosture = Eigen::VectorXd::Zero(model.variableCount());
  spreadPosture[model.variableIndex("l_hip_roll")] = spread;
  spreadPosture[model.variableIndex("r_hip_roll")] = spread;
  Pose base = Pose::identity();
  forwardKinematics(model, data, base, spreadPosture);
  double lowest = 1e9;
  for (int foot = 0; foot < 2; ++foot)
    for (const double x : {-0.08, 0.08})
      for (const double y : {-0.04, 0.04}) lowest = std::min(lowest, corner(foot, x, y).z());
  base.p.z() = -lowest;
  rt.setConfiguration(base, spreadPosture);
  for (int foot = 0; foot < 2; ++foot) {
    rt.constraint<FootContact>().setStance(foot, false);
    rt.constraint<FootContact>().setStance(foot, true);
  }
  rt.setTargets(posture(spread, 0.0));
  EdgeRun run;
  run.ok += rt.step(0.01) == Status::Ok;
  // The inner edge: the left sole's −y side, the right sole's +y side.
  const auto inner = [](int foot) { return foot == 0 ? -0.04 : 0.04; };
  forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
  std::array<Vector3, 4> start;
  for (int foot = 0; foot < 2; ++foot)
    for (int e = 0; e < 2; ++e)
      start[std::size_t(2 * foot + e)] = corner(foot, e ? 0.08 : -0.08, inner(foot));
  for (int k = 1; k < (holdLeft ? 200 : 100); ++k) {
    if (k == 100) rt.constraint<FootContact>().setHeldFlat(0, true);
    const double t = 0.01 * k;
    rt.setTargets(posture(spread + 0.1 * std::sin(2 * kPi * t), 0.3 * (1 - std::cos(2 * kPi * t))));
    run.ok += rt.step(0.01) == Status::Ok;
    forwardKinematics(model, data, rt.basePose(), rt.jointPositions());
    for (int foot = 0; foot < 2; ++foot) {
      for (int e = 0; e < 2; ++e) {
        const Vector3 c = corner(foot, e ? 0.08 : -0.08, inner(foot));
        run.innerSlip =
            std::max(run.innerSlip, (c - start[std::size_t(2 * foot + e)]).head<2>().norm());
        run.innerHighest = std::max(run.innerHighest, c.z());
        const double outer = corner(foot, e ? 0.08 : -0.08, -inner(foot)).z();
        if (k < 100) run.outerLowest = std::min(run.outerLowest, outer);
        run.lowest = std::min({run.lowest, c.z(), outer});
      }
    }
  }
  run.heldTilt = std::acos(std::min(1.0, updateFramePlacement(model, data, frames[0]).R(2, 2)));
  return run;
}

}  // namespace

TEST_CASE("Soles a robot cannot hold flat: the free axis from the joints", "[balance]") {
  const Model full = humanoid(), pitchOnly = pitchOnlyAnkles();
  for (const char* sole : {"l_sole", "r_sole"}) {
    CHECK(soleFreeAxis(full, sole, 0.16) == SoleFreeAxis::None);
    CHECK(soleFreeAxis(pitchOnly, sole, 0.16) == SoleFreeAxis::Roll);
  }
  ModelDescription rollOnly = humanoidDescription();
  for (JointDescription& j : rollOnly.joints)
    if (j.name.find("ankle_pitch") != std::string::npos) j.type = JointType::Fixed;
  CHECK(soleFreeAxis(buildModel(rollOnly, Base::Floating), "l_sole", 0.16) == SoleFreeAxis::Pitch);
  CHECK_THROWS_WITH(soleFreeAxis(full, "l_toe", 0.16), Catch::Contains("l_toe"));
}

TEST_CASE("Soles a robot cannot hold flat: spread legs rest the soles on their inner edges",
          "[balance]") {
  const Model model = pitchOnlyAnkles();
  const EdgeRun edges = spreadLegs(model, SoleFreeAxis::Roll, 0.25);
  const EdgeRun flat = spreadLegs(model, SoleFreeAxis::None, 0.25);
  std::printf(
      "pitch-only ankles, legs spread 0.25 rad: on edges %d of 100 steps Ok, inner edges slid "
      "%.4f mm and rose %.4f mm, lowest corner %.4f mm, outer corners %.1f mm up; held flat "
      "%d of 100 Ok\n",
      edges.ok, 1000 * edges.innerSlip, 1000 * edges.innerHighest, 1000 * edges.lowest,
      1000 * edges.outerLowest, flat.ok);
  CHECK(edges.ok == 100);
  CHECK(edges.innerSlip < 5e-6);
  CHECK(edges.innerHighest < 1e-4);
  CHECK(edges.lowest > -1e-4);
  CHECK(edges.outerLowest > 0.005);  // on the edge: at 0.25 − 0.1 rad, 8 cm × sin 0.15 = 12 mm
  CHECK(flat.ok < 50);               // a sole held flat by a pitch-only ankle: the steps fail
  // Held flat (the foot the CoM is to be over alone), the left sole turns back flat about its
  // inner edge, which stays where it was, as the pelvis moves over it.
  const EdgeRun held = spreadLegs(model, SoleFreeAxis::Roll, 0.25, true);
  std::printf("left sole then held flat: tilt %.3f deg, inner edges slid %.4f mm, %d of 200 Ok\n",
              held.heldTilt * 180 / kPi, 1000 * held.innerSlip, held.ok);
  CHECK(held.ok == 200);
  CHECK(held.heldTilt < 0.5 * kPi / 180);
  CHECK(held.innerSlip < 5e-4);
  CHECK(held.lowest > -1e-4);
}

namespace {

struct PitchOnlyRun {
  RetargetingSummary summary;
  ClipQuality ground;  // measured from the output postures (quality/, not the constraints)
};

/// The offline loop with contacts and balance on the pitch-only humanoid, with the shipped
/// humanoid's mapping file (its feet's free axis set to `freeAxis`).
PitchOnlyRun pitchOnlyRun(const Motion& motion, const std::string& freeAxis) {
  const Model model = pitchOnlyAnkles();
  MappingFile file = loadMapping((test::sourceDir() / "configs/retarget_humanoid.yaml").string());
  for (MappingFile::Foot& foot : file.feet) foot.freeAxis = freeAxis;
  const LinkMap map = resolveMapping(file, model, motion);
  const std::vector<SoleRectangle> soles = test::solesOf(model, file);
  MotionQuality quality(model, QualitySetup::from(model, map, soles));
  OfflineOptions o;
  o.contacts = o.balance = true;
  PitchOnlyRun run;
  run.summary = retargetMotion<LogMap>(
      model, file, map, motion, 0.0,
      [&](const HumanFrame& f, const Pose& base, const Eigen::VectorXd& s) {
        quality.add(f.time, base, s, f);
      },
      o);
  run.ground = quality.clip();
  return run;
}

void printPitchOnly(const char* clip, const PitchOnlyRun& edges, const PitchOnlyRun& flat) {
  std::printf(
      "pitch-only humanoid, %s, balance: %ld of %ld steps not Ok (held flat: %ld); CoM over the "
      "corners on the ground %ld of %ld frames, %ld on a point or edge, skating %.2f mm, "
      "penetration %.2f mm; mean link error %.2f deg\n",
      clip, edges.summary.notOk, long(edges.summary.stepMicros.size()), flat.summary.notOk,
      edges.ground.supported, edges.ground.frames, edges.ground.pointOrEdge,
      1000 * edges.ground.skate, 1000 * edges.ground.penetration,
      edges.summary.meanOverLinks() * 180 / kPi);
}

}  // namespace

TEST_CASE("Soles a robot cannot hold flat: the offline loop on the pitch-only humanoid",
          "[balance]") {
  const Motion motion = ProceduralHumanMotion{}.record(4.0, 100.0);
  const PitchOnlyRun edges = pitchOnlyRun(motion, "auto"), flat = pitchOnlyRun(motion, "none");
  printPitchOnly("procedural person 4 s", edges, flat);
  CHECK(edges.summary.soleFreeAxes ==
        std::vector<SoleFreeAxis>{SoleFreeAxis::Roll, SoleFreeAxis::Roll});
  CHECK(edges.summary.notOk == 0);
  CHECK(edges.ground.supported == edges.ground.frames);
  CHECK(edges.ground.skate < 0.002);
  CHECK(edges.ground.penetration < 0.001);
  // Held flat (free_axis: none on a 5-joint leg), each sole's six rows are near-singular with
  // the legs straight under the hips (equality multipliers up to 1e12, against 1e3 on the
  // edges). Whether a step is then relaxed is decided by round-off: factor updates equal in
  // exact arithmetic (rotations against a rebuild of the QR, any one of three) moved it from
  // 2900 of 4000 steps relaxed to none, so it is not asserted here; 02_01 below, where holding
  // flat fails on every step either way, and the spread legs above assert the failure.
}

TEST_CASE("Soles a robot cannot hold flat: CMU 02_01 onto the pitch-only humanoid",
          "[balance][data]") {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping 02_01 onto the pitch-only humanoid");
    return;
  }
  const Motion motion = readBvh((test::sharedData() / "motions/bvh/02_01.bvh").string());
  const PitchOnlyRun edges = pitchOnlyRun(motion, "auto"), flat = pitchOnlyRun(motion, "none");
  printPitchOnly("02_01", edges, flat);
  CHECK(edges.summary.notOk == 0);
  CHECK(edges.ground.supported == edges.ground.frames);
  CHECK(edges.ground.pointOrEdge == 0);
  CHECK(edges.ground.skate < 0.002);
  CHECK(edges.ground.penetration < 0.001);
  CHECK(flat.summary.notOk > long(edges.summary.stepMicros.size()) / 2);
}

// Balance on real data (docs/balance.md): CMU 05_14_daz (a hopping dance), 10_02_daz (a kick) and
// 02_01 (a walk) onto iCub and Atlas with contacts and balance on: the CoM projects inside the
// hull of the feet on the ground on the frames that have one (but a few after a fresh solve,
// below), no foot slips 2 mm within a contact phase, no sole corner goes 1 mm into the ground; with
// the options off the same runs fail all three (the test can fail). Measured from the written
// postures by the same loop as `retarget run` (figures printed).
TEST_CASE("Offline loop: balance on CMU clips onto iCub and Atlas", "[balance][data]") {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the CMU clips onto iCub and Atlas");
    return;
  }
  const auto robots = test::sharedData() / "robots";
  const std::pair<const char*, std::filesystem::path> cases[] = {
      {"icub", robots / "icub/iCubGazeboV2_5.urdf"},
      {"atlas", robots / "atlas/atlas_convex_hull.urdf"}};
  for (const auto& [name, urdf] : cases) {
    const MappingFile file =
        loadMapping((test::sourceDir() / "configs" / (std::string(name) + ".yaml")).string());
    const Model model = loadUrdf(urdf.string(), Base::Floating);
    for (const char* clip : {"05_14_daz", "10_02_daz", "02_01"}) {
      const Motion motion =
          readBvh((test::sharedData() / "motions/bvh" / (std::string(clip) + ".bvh")).string());
      const LinkMap map = resolveMapping(file, model, motion);
      // The deepest sole corner, measured here from each written posture (forward kinematics
      // of the output, the corners from the mapping file's sizes, not the offline loop's Sole).
      Data data(model);
      double deepest = 0.0;
      auto run = [&](bool on) {
        OfflineOptions o;
        o.contacts = o.balance = on;
        deepest = 0.0;
        return retargetMotion<LogMap>(
            model, file, map, motion, 0.0,
            [&](const HumanFrame&, const Pose& base, const Eigen::VectorXd& s) {
              forwardKinematics(model, data, base, s);
              for (const MappingFile::Foot& foot : file.feet) {
                const Pose sole = updateFramePlacement(model, data, model.frameIndex(foot.frame));
                for (const double x : {-0.5, 0.5})
                  for (const double y : {-0.5, 0.5}) {
                    const Vector3 corner =
                        sole.act(foot.offset + Vector3(x * foot.length, y * foot.width, 0.0));
                    deepest = std::max(deepest, -corner.z());
                  }
              }
            },
            o);
      };
      const RetargetingSummary off = run(false);
      const double deepestOff = deepest;
      const RetargetingSummary on = run(true);
      const double deepestOn = deepest;
      const double inside = 100.0 * on.comInside / std::max(1L, on.supportedFrames);
      std::printf(
          "%s %s: CoM over the soles %.1f%% / %.1f%%, slip %.2f / %.1f mm, deepest corner %.2f "
          "/ %.1f mm (on / off)\n",
          name, clip, inside, 100.0 * off.comInside / std::max(1L, off.supportedFrames),
          1000 * on.worstSlip, 1000 * off.worstSlip, 1000 * on.worstPenetration,
          1000 * off.worstPenetration);
      INFO(name << " " << clip);
      CHECK(on.supportedFrames > 0);
      // The CoM outside the stance soles on a few frames after a fresh solve of the whole
      // posture (the start, a recovered jump), while it moves over the soles the schedule
      // keeps (measured: 02_01 onto iCub frames 1-8; 05_14_daz 21 frames onto iCub, 33 onto
      // Atlas): at most 6 % of the frames, none elsewhere.
      const long misses = on.supportedFrames - on.comInside;
      CHECK(misses <= on.supportedFrames * 6 / 100);
      if (std::string(clip) == "10_02_daz") CHECK(misses == 0);
      CHECK(on.worstSlip < 2e-3);
      CHECK(deepestOn < 1e-3);  // measured here; the summary must say the same
      CHECK(std::abs(on.worstPenetration - deepestOn) < 1e-12);
      CHECK(std::abs(off.worstPenetration - deepestOff) < 1e-12);
      CHECK(off.comInside < off.supportedFrames);
      CHECK(off.worstSlip > 2e-3);
      // (On 05_14_daz the recovered jump leaves the free robot above the ground.)
      if (std::string(clip) != "05_14_daz") CHECK(deepestOff > 1e-3);
    }
  }
}

// What it guards: which flights of the person the schedule bridges on the foot they land on
// (offline/feet_schedule.hpp, FlightBridge), on a stance made by hand at 100 Hz: the last
// `window` seconds of a flight onto the other foot, not a flight under 0.1 s (a walk's double
// support the detector missed) or over 0.5 s (no jump lasts that long), not a landing on the
// foot it left from, not a flight the person turns in, not one the take ends in; stance frames
// are never changed.
TEST_CASE("Flight bridge: the landing foot's stance ahead of the person's", "[balance]") {
  const int frames = 100;
  Motion motion;
  for (int k = 0; k < frames; ++k) {
    HumanFrame f(1);
    f.time = 0.01 * k;
    motion.frames.push_back(f);
  }
  // Right foot down until frame 20, a flight of 30 frames (0.3 s), then left down.
  auto stanceOf = [&](int flightStart, int landing, FeetFlags before, FeetFlags after) {
    std::vector<FeetFlags> s(std::size_t(frames), FeetFlags{});
    for (int k = 0; k < frames; ++k)
      if (k < flightStart)
        s[std::size_t(k)] = before;
      else if (k >= landing)
        s[std::size_t(k)] = after;
    return s;
  };
  const FeetFlags right{false, true}, left{true, false}, none{};
  FlightBridge bridge;
  bridge.window = 0.2;
  bridge.baseSegment = 0;
  SECTION("onto the other foot: its last 0.2 s") {
    const auto stance = stanceOf(20, 50, right, left);
    long count = -1;
    const auto b = bridgeFlights(stance, motion, 2, bridge, &count);
    CHECK(count == 1);
    for (int k = 0; k < frames; ++k) {
      INFO("frame " << k);
      const FeetFlags expected = k >= 30 && k < 50 ? left : stance[std::size_t(k)];
      CHECK(b[std::size_t(k)] == expected);
    }
    bridge.window = 0.0;
    CHECK(bridgeFlights(stance, motion, 2, bridge) == stance);
  }
  SECTION("shorter than 0.1 s: a missed double support") {
    const auto stance = stanceOf(20, 29, right, left);
    long count = -1;
    CHECK(bridgeFlights(stance, motion, 2, bridge, &count) == stance);
    CHECK(count == 0);
    CHECK(bridgeFlights(stanceOf(20, 31, right, left), motion, 2, bridge)[20] == left);
  }
  SECTION("longer than 0.5 s: the detector's, not a jump") {
    const auto stance = stanceOf(20, 80, right, left);
    CHECK(bridgeFlights(stance, motion, 2, bridge) == stance);
    CHECK(bridgeFlights(stanceOf(30, 80, right, left), motion, 2, bridge)[70] == left);
  }
  SECTION("back onto the foot it left from") {
    const auto stance = stanceOf(20, 50, right, right);
    CHECK(bridgeFlights(stance, motion, 2, bridge) == stance);
  }
  SECTION("a turn in the air: the robot pivots instead") {
    const auto stance = stanceOf(20, 50, right, left);
    for (int k = 50; k < frames; ++k)  // turned 70° about the vertical on landing
      motion.frames[std::size_t(k)].orientations[0] =
          Quaternion(Eigen::AngleAxisd(70 * kPi / 180, Vector3::UnitZ()));
    CHECK(bridgeFlights(stance, motion, 2, bridge) == stance);
    bridge.turnLimit = 80 * kPi / 180;
    CHECK(bridgeFlights(stance, motion, 2, bridge)[45] == left);
    bridge.baseSegment = -1;  // turns not measured
    bridge.turnLimit = 60 * kPi / 180;
    CHECK(bridgeFlights(stance, motion, 2, bridge)[45] == left);
  }
  SECTION("a flight the take ends in") {
    const auto stance = stanceOf(70, frames, right, none);
    CHECK(bridgeFlights(stance, motion, 2, bridge) == stance);
  }
}

// What it guards: the flight bridge on real data, measured from the written postures by the
// quality figures (quality/, which share no code with the constraints). CMU 10_02_daz onto
// iCub: the person skips onto the left foot (a flight of 0.25 s) and kicks with the right.
// Unbridged, the robot's left foot touched down only at the person's landing, the kicking foot
// stayed down through the kick, and a pivot on it skated (measured: 75.5 mm, 4.2° more error
// than with contacts alone, beyond the 3° bar); bridged, the robot follows the kick standing
// on its soles (measured: 0.1 mm, 1.8° more, support on every frame).
TEST_CASE("Offline loop: a skip onto the other foot is bridged (CMU 10_02_daz onto iCub)",
          "[balance][data]") {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the flight bridge on 10_02_daz");
    return;
  }
  const Model model =
      loadUrdf((test::sharedData() / "robots/icub/iCubGazeboV2_5.urdf").string(), Base::Floating);
  const MappingFile file = loadMapping((test::sourceDir() / "configs/icub.yaml").string());
  const Motion motion = readBvh((test::sharedData() / "motions/bvh/10_02_daz.bvh").string());
  const LinkMap map = resolveMapping(file, model, motion);
  const std::vector<SoleRectangle> soles = test::solesOf(model, file);
  const QualitySetup setup = QualitySetup::from(model, map, soles);
  struct Run {
    double error;
    ClipQuality quality;
    long bridged, bridgedFrames;
  };
  auto run = [&](bool balance, double bridge) {
    OfflineOptions o;
    o.contacts = true;
    o.balance = balance;
    o.flightBridge = bridge;
    MotionQuality quality(model, setup);
    const RetargetingSummary sum = retargetMotion<LogMap>(
        model, file, map, motion, 0.0,
        [&](const HumanFrame& f, const Pose& base, const Eigen::VectorXd& s, const Eigen::VectorXd&,
            const FrameEvents& events) { quality.add(f.time, base, s, f, events.recovered); },
        o);
    return Run{sum.meanOverLinks() * 180 / kPi, quality.clip(), sum.bridgedFlights,
               long(sum.bridgedFrames.size())};
  };
  const OfflineOptions defaults;
  const Run contacts = run(false, 0.0), bridged = run(true, defaults.flightBridge),
            unbridged = run(true, 0.0);
  std::printf(
      "10_02_daz onto iCub: %.2f deg with contacts; balance bridged %.2f deg, skating %.1f mm, "
      "supported %ld of %ld; unbridged %.2f deg, skating %.1f mm\n",
      contacts.error, bridged.error, 1000 * bridged.quality.skate, bridged.quality.supported,
      bridged.quality.frames, unbridged.error, 1000 * unbridged.quality.skate);
  CHECK(bridged.bridged == 1);         // the skip at 2.6 s (0.25 s in the air)
  CHECK(bridged.bridgedFrames == 24);  // its last 0.2 s at 120 Hz, marked in the report
  CHECK(unbridged.bridged == 0);
  CHECK(bridged.error < contacts.error + 3.0);
  CHECK(bridged.quality.supported == bridged.quality.frames);
  CHECK(bridged.quality.skate < 0.002);
  CHECK(bridged.quality.feetCrossed == 0);
  // The bridge is what does it: without it the bar fails.
  CHECK(unbridged.error > contacts.error + 3.0);
  CHECK(unbridged.quality.skate > 0.02);
}

// ------------------------------------------------------------------ the support polygon's hull
// What it guards: convexHull and insideHull, which CenterOfMassSupport and the offline figures
// share, against brute force that shares nothing with them: a point lies in the convex hull of
// a plane set exactly when it lies in some triangle of three of its points (Carathéodory), and
// on integer coordinates the triangle test is exact. Also the hull's own shape: its vertices
// are input points, strictly convex and counter-clockwise, and every input point is inside.
// Turning on real data (docs/balance.md, Turning): CMU 131_03 (a dance that spins on one foot
// and in jumps) onto iCub and 13_26 (a person who turns round) onto Atlas, with balance. With
// the feet held at the heading they landed with, the hips' yaw ran out and the steps became
// infeasible (391 and 9609 steps not Ok); with steps to turn and pivots every step is Ok
// (measured: 0 and 0) and the robot follows the person closer. --no-pivot brings the failure
// back (the test can fail).
namespace {

/// One robot and clip of the turning check above (a test case each, so that the two long runs
/// go in parallel).
void checkTurning(const char* name, const char* robotFile, const char* clip) {
  if (!test::haveSharedData()) {
    WARN("../shared/data is absent: skipping the turning clips");
    return;
  }
  const MappingFile file =
      loadMapping((test::sourceDir() / "configs" / (std::string(name) + ".yaml")).string());
  const Model model =
      loadUrdf((test::sharedData() / "robots" / robotFile).string(), Base::Floating);
  const Motion motion =
      readBvh((test::sharedData() / "motions/bvh" / (std::string(clip) + ".bvh")).string());
  const LinkMap map = resolveMapping(file, model, motion);
  auto run = [&](bool pivots) {
    OfflineOptions o;
    o.contacts = o.balance = true;
    o.pivots = pivots;
    return retargetMotion<LogMap>(
        model, file, map, motion, 0.0,
        [](const HumanFrame&, const Pose&, const Eigen::VectorXd&) {}, o);
  };
  const RetargetingSummary on = run(true), off = run(false);
  std::printf(
      "%s %s with balance: %ld steps not Ok, %.2f deg, %ld steps to turn, %ld pivots (no "
      "pivot: %ld not Ok, %.2f deg)\n",
      name, clip, on.notOk, on.meanOverLinks() * 180 / kPi, on.turnSteps, on.pivots, off.notOk,
      off.meanOverLinks() * 180 / kPi);
  CHECK(on.notOk == 0);
  CHECK(on.pivots > 0);
  CHECK(off.pivots == 0);
  CHECK(off.notOk > 100);
  CHECK(on.meanOverLinks() < off.meanOverLinks() - 5 * kPi / 180);
}

}  // namespace

TEST_CASE("Offline loop: feet that turn with the person on CMU 131_03 onto iCub",
          "[balance][data]") {
  checkTurning("icub", "icub/iCubGazeboV2_5.urdf", "131_03");
}

TEST_CASE("Offline loop: feet that turn with the person on CMU 13_26 onto Atlas",
          "[balance][data]") {
  checkTurning("atlas", "atlas/atlas_convex_hull.urdf", "13_26");
}

TEST_CASE("Support polygon: convexHull and insideHull against brute force", "[balance]") {
  rc::prop("random point sets and queries on an integer grid", [] {
    const int n = *rc::gen::inRange(1, 17);
    const auto coordinate = rc::gen::inRange(-20, 21);
    std::vector<Eigen::Vector2d> points(static_cast<std::size_t>(n));
    for (Eigen::Vector2d& p : points) p = Eigen::Vector2d(*coordinate, *coordinate);
    const std::vector<Eigen::Vector2d> input = points;
    std::vector<Eigen::Vector2d> hull(static_cast<std::size_t>(n) + 1);
    const int size = convexHull(points.data(), n, hull.data());
    RC_ASSERT(size <= n);
    const auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a,
                          const Eigen::Vector2d& b) {  // exact on these integers
      return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
    };
    // The brute force: the quality figures' support test (tested on its own against the
    // supporting half-planes in test_quality.cpp), a triangle of three points containing q.
    const auto inSomeTriangle = [&](const Eigen::Vector2d& q) {
      return insideConvexHullOf(input, q);
    };
    const bool anyArea = spansArea(input);
    RC_ASSERT((size >= 3) == anyArea);  // a hull exactly when the points span an area
    for (int v = 0; v < size; ++v) {
      RC_ASSERT(std::find(input.begin(), input.end(), hull[v]) != input.end());
      if (size >= 3)  // (collinear points give a segment, which no test counts as support)
        RC_ASSERT(cross(hull[v], hull[(v + 1) % size], hull[(v + 2) % size]) > 0.0);
    }
    if (size >= 3)
      for (const Eigen::Vector2d& p : input) RC_ASSERT(insideHull(hull.data(), size, p));
    for (int query = 0; query < 20; ++query) {
      const Eigen::Vector2d q(*rc::gen::inRange(-22, 23), *rc::gen::inRange(-22, 23));
      RC_ASSERT(insideHull(hull.data(), size, q) == inSomeTriangle(q));
    }
  });
}
