// The retargeter (design.md §2.3). What each test guards:
//  - self-retargeting: a robot fed its own link orientations recovers its joint trajectory
//    (catches wrong Jacobian columns, signs, error maps, integration, the heading alignment);
//  - limits: integrated joints never leave their limits, velocities never exceed theirs, over
//    long runs with wild targets (catches bound arithmetic and round-off past a limit);
//  - infeasible postures: the converged posture is a constrained minimum of the weighted
//    orientation error, checked by finite differences of that error (independent of the QP);
//  - bad input: NaN, non-unit quaternions, dt ≤ 0 give a status and a held, finite output;
//  - zero heap allocations in the tick.

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "allocation_counter.hpp"
#include "retarget/constraints/base_velocity_limits.hpp"
#include "retarget/constraints/foot_contact.hpp"
#include "retarget/constraints/linear_joint_coupling.hpp"
#include "retarget/kinematics/jacobian.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/qp/damped_least_squares.hpp"
#include "retarget/retargeting/retargeter.hpp"
#include "robot_motion.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

constexpr double kDeg = 180.0 / kPi;

struct Tracking {
  double rms = 0, max = 0;  // degrees, over joints and frames
  int worstJoint = -1;
};

template <class ErrorMap>
Tracking selfRetarget(const Model& model, double rate, double seconds, std::uint64_t seed,
                      const RetargeterOptions& options = {}) {
  const LinkMap map = test::selfMap(model);
  const test::SmoothMotion motion(model, seed);
  Retargeter<ErrorMap, TreeOrDense<ActiveSet>, JointPositionLimits, JointVelocityLimits> rt(
      model, map, options);
  rt.initialize(test::selfFrame(model, motion, map, 0.0));
  const double dt = 1.0 / rate;
  Tracking out;
  double sum = 0;
  long count = 0;
  auto accumulate = [&](double t) {
    const Eigen::VectorXd error = (rt.jointPositions() - motion.joints(t)).cwiseAbs() * kDeg;
    for (int i = 0; i < error.size(); ++i) {
      sum += error[i] * error[i];
      ++count;
      if (error[i] > out.max) {
        out.max = error[i];
        out.worstJoint = i;
      }
    }
  };
  accumulate(0.0);
  const int frames = static_cast<int>(seconds * rate);
  for (int k = 1; k <= frames; ++k) {
    const double t = k * dt;
    REQUIRE(rt.setTargets(test::selfFrame(model, motion, map, t)) == Status::Ok);
    REQUIRE(rt.step(dt) == Status::Ok);
    accumulate(t);
  }
  out.rms = std::sqrt(sum / count);
  return out;
}

}  // namespace

TEST_CASE("Self-retargeting recovers the joint trajectory on every robot, all error maps",
          "[retargeter]") {
  if (!test::haveSharedData()) WARN("../shared/data is absent: checking the shipped models only");
  for (const auto& robot : test::allRobots()) {
    const Model model = loadUrdf(robot.path.string(), robot.base);
    const Tracking log = selfRetarget<LogMap>(model, 100.0, 3.0, 11);
    const Tracking skew = selfRetarget<SkewVee>(model, 100.0, 3.0, 11);
    const Tracking quat = selfRetarget<QuaternionError>(model, 100.0, 3.0, 11);
    std::printf(
        "self-retargeting %-9s at 100 Hz, joint error in degrees (rms / max): "
        "log %.2e / %.2e, skew-vee %.2e / %.2e, quaternion %.2e / %.2e\n",
        robot.name.c_str(), log.rms, log.max, skew.rms, skew.max, quat.rms, quat.max);
    CAPTURE(robot.name, log.rms, log.max, skew.rms, skew.max, quat.rms, quat.max);
    CAPTURE(log.worstJoint < 0 ? "" : model.variable(log.worstJoint).name);
    // Measured: rms 1.8e-4 to 7.1e-4°, max 8.7e-4 to 5.3e-3° over these robots and maps.
    CHECK(log.rms < 2.5e-3);
    CHECK(log.max < 0.02);
    CHECK(skew.rms < 2.5e-3);
    CHECK(skew.max < 0.02);
    CHECK(quat.rms < 2.5e-3);
    CHECK(quat.max < 0.02);
  }
}

TEST_CASE("End-of-step targets track far closer than the textbook timing", "[retargeter]") {
  // Guards the feed-forward's timing (TargetTiming::EndOfStep, y = K E + (1 − K dt) ω*): a
  // regression to the textbook form (StartOfStep: error and feed-forward both at the start,
  // explicit Euler) must show. Measured on the shipped humanoid at 100 Hz: rms 6.8e-4° at the
  // end of the step, 0.19° with the textbook timing (277 times more).
  const Model model =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
  RetargeterOptions textbook;
  textbook.timing = TargetTiming::StartOfStep;
  const Tracking end = selfRetarget<LogMap>(model, 100.0, 3.0, 11);
  const Tracking start = selfRetarget<LogMap>(model, 100.0, 3.0, 11, textbook);
  CAPTURE(end.rms, start.rms);
  CHECK(start.rms > 50.0 * end.rms);
  CHECK(end.rms < 2.5e-3);
}

namespace {

Model humanoid(Base base = Base::Floating) {
  return loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), base);
}

/// A target stream that wanders and jumps: each tick every segment turns by up to 0.3 rad, and
/// one tick in fifty throws a segment to a uniformly random orientation.
struct WildTargets {
  explicit WildTargets(int segments, std::uint64_t seed) : rng(seed), frame(segments) {}
  const HumanFrame& next() {
    for (int i = 0; i < frame.segmentCount(); ++i) {
      Quaternion& q = frame.orientations[i];
      if (uniformUnit(rng) < 0.02)
        q = randomQuaternion(rng);
      else
        q = Quaternion(exp(0.3 * uniformUnit(rng) * randomUnitVector(rng)) * q.toRotationMatrix())
                .normalized();
      frame.angularVelocities[i] = uniformIn(rng, 0.0, 20.0) * randomUnitVector(rng);
    }
    return frame;
  }
  std::mt19937_64 rng;
  HumanFrame frame;
};

}  // namespace

TEST_CASE("Integrated joints never leave their limits and respect velocity limits",
          "[retargeter]") {
  std::vector<Model> models = {humanoid(), humanoid(Base::Fixed)};
  for (const auto& r : test::sharedRobots()) models.push_back(loadUrdf(r.path.string(), r.base));
  for (std::size_t m = 0; m < models.size() + 1; ++m) {
    const Model& model = models[m % models.size()];
    RetargeterOptions options;
    options.substeps = m == models.size() ? 3 : 1;  // and once more with substeps
    CAPTURE(model.name(), model.floatingBase(), options.substeps);
    const LinkMap map = test::selfMap(model);
    DefaultRetargeter rt(model, map, options);
    const Eigen::VectorXd& vmax = rt.constraint<JointVelocityLimits>().limits();
    WildTargets wild(static_cast<int>(map.segments.size()), 7);
    rt.initialize(wild.next());
    std::mt19937_64 rng(3);
    long violations = 0, speeding = 0, atLimit = 0, notOk = 0;
    for (int tick = 0; tick < 1500; ++tick) {
      rt.setTargets(wild.next());
      const double dt = uniformIn(rng, 0.001, 0.03);
      const Eigen::VectorXd before = rt.jointPositions();
      const Status status = rt.step(dt);
      notOk += status != Status::Ok;
      const Eigen::VectorXd& s = rt.jointPositions();
      REQUIRE(s.allFinite());
      REQUIRE(rt.velocity().allFinite());
      for (int i = 0; i < model.variableCount(); ++i) {
        const JointLimits& l = model.variable(i).limits;
        violations += s[i] < l.lower || s[i] > l.upper;  // exact: no tolerance
        atLimit += s[i] == l.lower || s[i] == l.upper;
        speeding += std::abs(s[i] - before[i]) > vmax[i] * dt * (1 + 1e-12);
      }
    }
    CAPTURE(atLimit, notOk);
    CHECK(violations == 0);
    CHECK(speeding == 0);
    // The stream did push joints onto their limits (not on the IIT human, whose placeholder
    // limits of ±10 rad are out of reach of orientations).
    if (model.name().find("XSens") == std::string::npos) CHECK(atLimit > 0);
    CHECK(notOk == 0);
  }
}

namespace {

/// ½ Σ w_i |log(R*_i R_i(s)ᵀ)|², the weighted orientation error the step minimises (LogMap).
double weightedError(const Model& model, const LinkMap& map, const std::vector<Matrix3>& targets,
                     const Pose& base, const Eigen::VectorXd& s) {
  Data data(model);
  forwardKinematics(model, data, base, s);
  double f = 0;
  for (std::size_t i = 0; i < map.links.size(); ++i) {
    const Frame& fr = model.frame(model.frameIndex(map.links[i].robotLink));
    const Matrix3 R = data.oMb[fr.body].R * fr.body_M_frame.R;
    f += 0.5 * map.links[i].weight * log(targets[i] * R.transpose()).squaredNorm();
  }
  return f;
}

/// KKT of min f over the joint box, by central differences of f (independent of the QP): free
/// joints and base rotations have zero slope; a joint at its upper limit a slope ≤ 0, at its
/// lower ≥ 0. Also asserts that the posture is inside the limits and many joints are at one.
void checkConstrainedMinimum(const Model& model, const LinkMap& map,
                             const std::vector<Matrix3>& targets, const Pose& base,
                             const Eigen::VectorXd& s) {
  const double h = 1e-6, tolerance = 1e-7;
  int atLimit = 0;
  for (int i = 0; i < model.variableCount(); ++i) {
    const JointLimits& l = model.variable(i).limits;
    Eigen::VectorXd up = s, down = s;
    up[i] += h;
    down[i] -= h;
    const double slope = (weightedError(model, map, targets, base, up) -
                          weightedError(model, map, targets, base, down)) /
                         (2 * h);
    CAPTURE(model.variable(i).name, s[i], l.lower, l.upper, slope);
    REQUIRE(s[i] >= l.lower);
    REQUIRE(s[i] <= l.upper);
    if (s[i] == l.upper) {
      ++atLimit;
      CHECK(slope <= tolerance);
    } else if (s[i] == l.lower) {
      ++atLimit;
      CHECK(slope >= -tolerance);
    } else {
      CHECK(std::abs(slope) < tolerance);
    }
  }
  if (model.floatingBase())
    for (int k = 0; k < 3; ++k) {
      Pose up = base, down = base;
      up.R = exp(h * Vector3::Unit(k)) * base.R;
      down.R = exp(-h * Vector3::Unit(k)) * base.R;
      const double slope = (weightedError(model, map, targets, up, s) -
                            weightedError(model, map, targets, down, s)) /
                           (2 * h);
      CAPTURE(k, slope);
      CHECK(std::abs(slope) < tolerance);
    }
  CHECK(atLimit >= model.variableCount() / 4);
}

/// A human posture well outside the robot's range (every third joint at 1.6 × its limit, the
/// others on `motion` at t = 0): the frame and each mapped link's target orientation.
struct BeyondLimits {
  HumanFrame frame;
  std::vector<Matrix3> targets;
};
BeyondLimits beyondLimits(const Model& model, const LinkMap& map,
                          const test::SmoothMotion& motion) {
  Eigen::VectorXd beyond = motion.joints(0.0);
  for (int i = 0; i < beyond.size(); ++i) {
    const JointLimits& l = model.variable(i).limits;
    beyond[i] = i % 3 == 0 ? 1.6 * (beyond[i] > 0 ? l.upper : l.lower) : beyond[i];
  }
  Data data(model);
  forwardKinematics(model, data, motion.base(0.0), beyond);
  BeyondLimits out{HumanFrame(static_cast<int>(map.segments.size())), {}};
  for (const MappedLink& link : map.links) {
    const Frame& f = model.frame(model.frameIndex(link.robotLink));
    out.targets.push_back(data.oMb[f.body].R * f.body_M_frame.R);
    out.frame.orientations[link.segment] = Quaternion(out.targets.back());
  }
  return out;
}

}  // namespace

TEST_CASE("Postures beyond the limits: the output is the constrained minimum of the error",
          "[retargeter]") {
  for (const Base baseMode : {Base::Fixed, Base::Floating}) {
    const Model model = humanoid(baseMode);
    const LinkMap map = test::selfMap(model);
    const test::SmoothMotion motion(model, 5);
    const auto [frame, targets] = beyondLimits(model, map, motion);

    // Static optimum: the step iterated to convergence.
    DefaultRetargeter converged(model, map);
    converged.initialize(frame);
    // Streaming: start from a feasible posture, then move onto the infeasible one and hold.
    DefaultRetargeter streamed(model, map);
    streamed.initialize(test::selfFrame(model, motion, map, 0.0));
    for (int tick = 0; tick < 300; ++tick) {
      streamed.setTargets(frame);
      REQUIRE(streamed.step(0.01) == Status::Ok);
    }
    CAPTURE(baseMode == Base::Floating);
    checkConstrainedMinimum(model, map, targets, converged.basePose(), converged.jointPositions());
    // Streaming onto the infeasible posture ends at a constrained minimum too: the tick and
    // the converged solve agree on what the best reachable posture is.
    checkConstrainedMinimum(model, map, targets, streamed.basePose(), streamed.jointPositions());
    std::printf(
        "infeasible posture (%s base): weighted error converged %.6f, streamed %.6f\n",
        baseMode == Base::Floating ? "floating" : "fixed",
        weightedError(model, map, targets, converged.basePose(), converged.jointPositions()),
        weightedError(model, map, targets, streamed.basePose(), streamed.jointPositions()));
  }
}

TEST_CASE("settle(): one tick onto the constrained minimum, a fixed point, refused on bad input",
          "[retargeter]") {
  // Guards Retargeter::settle (retarget run --converge): from a posture far from a target beyond
  // the limits, one step and a settle land on a constrained minimum of the weighted error
  // (checked by finite differences, independently of the QP and of settle's own stopping
  // test); settling again does not move; ν reports the whole motion over dt.
  for (const Base baseMode : {Base::Fixed, Base::Floating}) {
    CAPTURE(baseMode == Base::Floating);
    const Model model = humanoid(baseMode);
    const LinkMap map = test::selfMap(model);
    const test::SmoothMotion motion(model, 5);
    const auto [frame, targets] = beyondLimits(model, map, motion);
    DefaultRetargeter rt(model, map);
    rt.initialize(test::selfFrame(model, motion, map, 0.0));
    const Eigen::VectorXd before = rt.jointPositions();
    const double dt = 0.01;
    rt.setTargets(frame);
    REQUIRE(rt.step(dt) == Status::Ok);
    REQUIRE(rt.settle(dt) == Status::Ok);
    CHECK(rt.settleIterations() > 1);
    CHECK(rt.settleIterations() < rt.options().settleIterations);
    checkConstrainedMinimum(model, map, targets, rt.basePose(), rt.jointPositions());
    CHECK((rt.jointPositions() - before - dt * rt.jointVelocities()).cwiseAbs().maxCoeff() < 1e-12);
    // Far beyond what the velocity limits allow in one frame: settle() is not bounded by them.
    const Eigen::VectorXd& limit = rt.constraint<JointVelocityLimits>().limits();
    CHECK(((rt.jointPositions() - before).cwiseAbs().array() > limit.array() * dt).any());
    const Eigen::VectorXd settled = rt.jointPositions();
    REQUIRE(rt.settle(dt) == Status::Ok);
    CHECK((rt.jointPositions() - settled).cwiseAbs().maxCoeff() < 1e-7);
    const Eigen::VectorXd again = rt.jointPositions();
    CHECK(rt.settle(0.0) == Status::InvalidTimeStep);
    CHECK(rt.jointPositions() == again);

    // Links with their own gains: the step's fixed point weighs each link by w K, and so must
    // the potential settle() backtracks on, or it stops short of the point the step goes to.
    LinkMap mixed = map;
    for (std::size_t i = 0; i < mixed.links.size(); i += 3) mixed.links[i].gain = 2.0;  // ≪ 1/dt
    DefaultRetargeter gains(model, mixed);
    gains.initialize(test::selfFrame(model, motion, map, 0.0));
    gains.setTargets(frame);
    REQUIRE(gains.step(dt) == Status::Ok);
    REQUIRE(gains.settle(dt) == Status::Ok);
    CHECK(gains.settleIterations() < gains.options().settleIterations);
    const Eigen::VectorXd fixedPoint = gains.jointPositions();
    REQUIRE(gains.step(dt) == Status::Ok);  // the same targets, no angular velocity
    CHECK((gains.jointPositions() - fixedPoint).cwiseAbs().maxCoeff() < 1e-7);
  }
}

TEST_CASE("Bad input is rejected with a status and the output held", "[retargeter]") {
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  const test::SmoothMotion motion(model, 2);
  DefaultRetargeter rt(model, map);
  // Before any target is set, the step refuses.
  CHECK(rt.step(0.01) == Status::InvalidTarget);
  rt.initialize(test::selfFrame(model, motion, map, 0.0));
  HumanFrame good = test::selfFrame(model, motion, map, 0.01);
  const Eigen::VectorXd held = rt.jointPositions();
  const Pose heldBase = rt.basePose();
  auto expectHeld = [&] {
    CHECK(rt.jointPositions() == held);
    CHECK(rt.basePose().R == heldBase.R);
    CHECK(rt.velocity().isZero(0.0));
  };

  SECTION("dt ≤ 0, NaN or infinite") {
    for (const double dt : {0.0, -0.01, std::nan(""), std::numeric_limits<double>::infinity()}) {
      rt.setTargets(good);
      CHECK(rt.step(dt) == Status::InvalidTimeStep);
      expectHeld();
    }
  }
  SECTION("non-finite, non-unit and zero quaternions, NaN angular velocity, missing segments") {
    std::vector<HumanFrame> bad(5, good);
    bad[0].orientations[3].w() = std::nan("");
    bad[1].orientations[3].coeffs() *= 2.0;
    bad[2].orientations[3].coeffs().setZero();
    bad[3].angularVelocities[3].x() = std::numeric_limits<double>::infinity();
    bad[4].orientations.resize(2);
    for (const HumanFrame& frame : bad) {
      CHECK(rt.setTargets(frame) == Status::InvalidTarget);
      CHECK(rt.step(0.01) == Status::InvalidTarget);
      expectHeld();
    }
    CHECK(rt.setTarget(0, Matrix3::Constant(0.5), Vector3::Zero()) == Status::InvalidTarget);
    CHECK(rt.setTarget(99, Matrix3::Identity(), Vector3::Zero()) == Status::InvalidTarget);
  }
  // Good data again: tracking resumes at once.
  CHECK(rt.setTargets(good) == Status::Ok);
  CHECK(rt.step(0.01) == Status::Ok);
  CHECK((rt.jointPositions() - motion.joints(0.01)).cwiseAbs().maxCoeff() < 1e-4);
}

TEST_CASE("Set-up errors name the entry at fault", "[retargeter]") {
  const Model model = humanoid();
  LinkMap map;
  map.add("Pelvis", "root_link");
  map.add("Head", "no_such_link");
  CHECK_THROWS_WITH(DefaultRetargeter(model, map),
                    Catch::Contains("entry 1") && Catch::Contains("no_such_link"));
  LinkMap twice;
  twice.add("Pelvis", "root_link");
  twice.add("Chest", "root_link");
  CHECK_THROWS_WITH(DefaultRetargeter(model, twice), Catch::Contains("already mapped"));
  LinkMap skewed;
  skewed.add("Pelvis", "root_link", Matrix3::Constant(1.0));
  CHECK_THROWS_WITH(DefaultRetargeter(model, skewed), Catch::Contains("not a rotation"));
  LinkMap ok;
  ok.add("Pelvis", "root_link");
  RetargeterOptions bad;
  bad.regularization = 0.0;
  CHECK_THROWS_WITH(DefaultRetargeter(model, ok, bad), Catch::Contains("regularization"));
  DefaultRetargeter rt(model, ok);
  CHECK_THROWS_WITH(rt.constraint<JointVelocityLimits>().setLimit("elbow", 1.0),
                    Catch::Contains("no independent joint 'elbow'"));
  CHECK_THROWS_WITH(rt.initialize(HumanFrame(0)), Catch::Contains("Pelvis"));
}

TEST_CASE("Weights enter the QP: the heavier of two conflicting links wins", "[retargeter]") {
  // l_foot and l_sole are one rigid body: targets 0.4 rad apart cannot both be met. The base
  // floats, so no joint limit takes part.
  const Model model = humanoid(Base::Floating);
  for (const double ratio : {10.0, 0.1}) {
    LinkMap map;
    map.add("Foot", "l_foot", Matrix3::Identity(), ratio);
    map.add("Sole", "l_sole", Matrix3::Identity(), 1.0);
    DefaultRetargeter rt(model, map);
    Data data(model);
    forwardKinematics(model, data, Pose{}, Eigen::VectorXd::Constant(model.variableCount(), 0.1));
    const Matrix3 foot = data.oMb[model.frame(model.frameIndex("l_foot")).body].R;
    HumanFrame frame(2);
    frame.orientations[0] = Quaternion(foot);
    frame.orientations[1] = Quaternion(exp(Vector3(0.4, 0, 0)) * foot);
    rt.initialize(frame);
    const Eigen::VectorXd e = rt.trackingErrors();
    CAPTURE(ratio, e[0], e[1]);
    // Weighted least squares on one rotation: errors split in inverse proportion to weight.
    CHECK(e[0] + e[1] == Approx(0.4).epsilon(1e-3));
    CHECK(e[1] / e[0] == Approx(ratio).epsilon(1e-2));
  }
}

TEST_CASE("Fixed base: the human's heading is turned onto the robot's", "[retargeter]") {
  const Model model = humanoid(Base::Fixed);
  const LinkMap map = test::selfMap(model);
  const test::SmoothMotion motion(model, 4);
  // The human faces 170° away from the robot: SkewVee alone would hardly pull (sin 170°).
  const Matrix3 turn = axisAngle(Vector3::UnitZ(), 170.0 / kDeg);
  HumanFrame frame = test::selfFrame(model, motion, map, 0.0);
  for (Quaternion& q : frame.orientations) q = Quaternion(turn * q.toRotationMatrix());
  Retargeter<SkewVee, TreeOrDense<ActiveSet>, JointPositionLimits, JointVelocityLimits> rt(model,
                                                                                           map);
  LinkMap withHeading = map;
  withHeading.headingLink = 0;  // torso_1: the first body above the fixed root
  Retargeter<SkewVee, TreeOrDense<ActiveSet>, JointPositionLimits, JointVelocityLimits> aligned(
      model, withHeading);
  aligned.initialize(frame);
  CHECK(angleBetween(aligned.headingAlignment(), turn.transpose()) < 1e-9);  // measured: 0
  // Without a heading link (a fixed base's root carries no mapped link) nothing is turned.
  rt.initialize(frame);
  CHECK(rt.headingAlignment() == Matrix3::Identity());
  CHECK(aligned.trackingErrors().maxCoeff() < 1e-6);
}

TEST_CASE("Coupling rows hold after integration", "[retargeter]") {
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  LinearJointCoupling coupling(model);
  // An iCub-like shoulder row: pitch + roll ≤ 1.2, and roll − yaw ≥ −0.6 (written as ≤).
  coupling.addRow({{"r_shoulder_pitch", 1.0}, {"r_shoulder_roll", 1.0}}, 1.2);
  coupling.addRow({{"r_shoulder_roll", -1.0}, {"r_shoulder_yaw", 1.0}}, 0.6);
  Retargeter<LogMap, ActiveSet, JointPositionLimits, JointVelocityLimits, LinearJointCoupling> rt(
      model, map, {}, JointPositionLimits(model), JointVelocityLimits(model), coupling);
  WildTargets wild(static_cast<int>(map.segments.size()), 9);
  rt.initialize(wild.next());
  const int pitch = model.variableIndex("r_shoulder_pitch");
  const int roll = model.variableIndex("r_shoulder_roll");
  const int yaw = model.variableIndex("r_shoulder_yaw");
  int active = 0;
  for (int tick = 0; tick < 1000; ++tick) {
    rt.setTargets(wild.next());
    REQUIRE(rt.step(0.01) == Status::Ok);
    const Eigen::VectorXd& s = rt.jointPositions();
    REQUIRE(s[pitch] + s[roll] <= 1.2 + 1e-9);
    REQUIRE(-s[roll] + s[yaw] <= 0.6 + 1e-9);
    active += rt.qpSolution().activeRows[0] || rt.qpSolution().activeRows[1];
  }
  CHECK(active > 50);
}

namespace {

/// A second row constraint type (the same rows as LinearJointCoupling under another name), so
/// that two conflicting row sets can be given priorities by their order in Constraints...; it
/// counts the steps that told it its rows were relaxed (constraint.hpp, rowsRelaxed).
struct OtherCoupling : LinearJointCoupling {
  using LinearJointCoupling::LinearJointCoupling;
  int relaxedSteps = 0;
  void rowsRelaxed() noexcept { ++relaxedSteps; }
};
static_assert(RetargetingConstraint<OtherCoupling>);

/// One step from shoulder pitch + roll = 0.55 with two row sets that cannot both hold
/// (p + r ≤ 0.5 and p + r ≥ 0.6): returns p + r after the step, status, relaxed mask and how
/// many steps told OtherCoupling that its rows were relaxed.
template <class First, class Second>
std::tuple<double, Status, std::uint32_t, int> conflictingRows(double firstBound,
                                                               double secondBound, double firstSign,
                                                               double secondSign) {
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  First first(model);
  Second second(model);
  first.addRow({{"r_shoulder_pitch", firstSign}, {"r_shoulder_roll", firstSign}}, firstBound);
  second.addRow({{"r_shoulder_pitch", secondSign}, {"r_shoulder_roll", secondSign}}, secondBound);
  Retargeter<LogMap, ActiveSet, JointPositionLimits, JointVelocityLimits, First, Second> rt(
      model, map, {}, JointPositionLimits(model), JointVelocityLimits(model), first, second);
  Eigen::VectorXd s = Eigen::VectorXd::Zero(model.variableCount());
  const int pitch = model.variableIndex("r_shoulder_pitch");
  const int roll = model.variableIndex("r_shoulder_roll");
  s[pitch] = 0.3;
  s[roll] = 0.25;
  rt.setConfiguration(Pose{}, s);
  WildTargets wild(static_cast<int>(map.segments.size()), 4);
  REQUIRE(rt.setTargets(wild.next()) == Status::Ok);
  const Status status = rt.step(0.05);
  return {rt.jointPositions()[pitch] + rt.jointPositions()[roll], status, rt.relaxedConstraints(),
          rt.template constraint<OtherCoupling>().relaxedSteps};
}

}  // namespace

TEST_CASE("Conflicting rows: the later constraint is relaxed, the earlier holds", "[retargeter]") {
  // Guards the fixed priority order of the infeasibility fallback: constraints listed
  // first win; the step reports ConstraintsInfeasible and which constraint gave way; the bounds
  // (joint limits) are never relaxed; the constraint relaxed, and only it, is told so.
  {  // p + r ≤ 0.5 first (bit 2), p + r ≥ 0.6 second (bit 3): the second gives way
    const auto [sum, status, relaxed, told] =
        conflictingRows<LinearJointCoupling, OtherCoupling>(0.5, -0.6, 1.0, -1.0);
    CHECK(status == Status::ConstraintsInfeasible);
    CHECK(relaxed == (1u << 3));
    CHECK(told == 1);
    CHECK(sum <= 0.5 + 1e-9);
  }
  {  // the same rows in the other order: now p + r ≥ 0.6 holds
    const auto [sum, status, relaxed, told] =
        conflictingRows<OtherCoupling, LinearJointCoupling>(-0.6, 0.5, -1.0, 1.0);
    CHECK(status == Status::ConstraintsInfeasible);
    CHECK(relaxed == (1u << 3));
    CHECK(told == 0);  // OtherCoupling (bit 2) held
    CHECK(sum >= 0.6 - 1e-9);
  }
  {  // compatible rows: nothing relaxed
    const auto [sum, status, relaxed, told] =
        conflictingRows<LinearJointCoupling, OtherCoupling>(0.7, -0.4, 1.0, -1.0);
    CHECK(status == Status::Ok);
    CHECK(relaxed == 0);
    CHECK(told == 0);
    CHECK(sum <= 0.7 + 1e-9);
    CHECK(sum >= 0.4 - 1e-9);
  }
}

namespace {
/// Keeps the optimiser from eliding an allocation whose result is never read.
void escape(const void* p) {
  asm volatile("" : : "r"(p) : "memory");
}
}  // namespace

// Guards the counter that the zero-allocation tests rely on: Eigen allocates its dynamic
// matrices with malloc, not operator new, so a counter of operator new alone saw none of them.
TEST_CASE("The allocation counter sees operator new, Eigen's heap and malloc", "[retargeter]") {
  {
    test::AllocationCounter counter;
    auto* p = new double[16];
    escape(p);
    delete[] p;
    CHECK(counter.count() == 1);
  }
  {
    test::AllocationCounter counter;
    Eigen::VectorXd v(1000);
    escape(v.data());
    CHECK(counter.count() == 1);
  }
  {
    test::AllocationCounter counter;
    void* p = std::malloc(64);
    escape(p);
    std::free(p);
    CHECK(counter.count() == 1);
  }
  {
    test::AllocationCounter counter;
    Eigen::VectorXd v = Eigen::VectorXd::Zero(8);
    const Eigen::VectorXd w = v;
    escape(w.data());
    const std::size_t before = counter.count();  // v and w: 2
    v.noalias() = w * 2.0;                       // no temporary: nothing more counted
    escape(v.data());
    CHECK(counter.count() == before);
  }
}

TEST_CASE("The step allocates nothing", "[retargeter]") {
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  LinearJointCoupling coupling(model);
  coupling.addRow({{"r_shoulder_pitch", 1.0}, {"r_shoulder_roll", 1.0}}, 1.2);
  Retargeter<LogMap, ActiveSet, JointPositionLimits, JointVelocityLimits, BaseVelocityLimits,
             LinearJointCoupling>
      rt(model, map, {}, JointPositionLimits(model), JointVelocityLimits(model),
         BaseVelocityLimits(model), coupling);
  RetargeterOptions twoSubsteps;
  twoSubsteps.substeps = 2;
  Retargeter<QuaternionError, DampedLeastSquares, JointPositionLimits> dls(model, map, twoSubsteps);
  DefaultRetargeter tree(model, map);  // bounds only: the tree solver's path
  REQUIRE(rt.qpPath() == QpPath::Dense);
  REQUIRE(tree.qpPath() == QpPath::Tree);
  WildTargets wild(static_cast<int>(map.segments.size()), 1);
  rt.initialize(wild.next());
  dls.initialize(wild.frame);
  tree.initialize(wild.frame);
  std::vector<HumanFrame> frames;
  for (int k = 0; k < 200; ++k) frames.push_back(wild.next());
  test::AllocationCounter counter;
  double sum = 0;
  int solved = 0, settled = 0;  // steps that ran the whole tick (a step that fails early
                                // allocates nothing and would prove nothing)
  for (const HumanFrame& frame : frames) {
    rt.setTargets(frame);
    solved += rt.step(0.005) == Status::Ok;
    sum += rt.trackingErrors().sum();
    dls.setTargets(frame);
    solved += dls.step(0.005) == Status::Ok;
    tree.setTargets(frame);
    solved += tree.step(0.005) == Status::Ok;
    sum += tree.trackingErrors().sum();
    CHECK(rt.step(-1.0) == Status::InvalidTimeStep);  // rejected input: the same, no allocation
    if (&frame - frames.data() < 20) {                // settle(): many steps and its backtracking
      settled += rt.settle(0.005) == Status::Ok;
      settled += dls.settle(0.005) == Status::Ok;
      settled += tree.settle(0.005) == Status::Ok;
    }
  }
  // restart(): the way out of a trap while streaming, so the same no-allocation path.
  const std::size_t beforeRestart = counter.count();
  CHECK(tree.restart(frames.back()) == Status::Ok);
  CHECK(rt.restart(frames.back()) == Status::Ok);
  CHECK(counter.count() == beforeRestart);
  CHECK(counter.count() == 0);
  CHECK(std::isfinite(sum));
  CAPTURE(solved, settled);
  CHECK(solved >= 3 * 200 * 9 / 10);
  CHECK(settled >= 3 * 20 * 9 / 10);
}

TEST_CASE("Damped least squares backend tracks a feasible motion", "[retargeter]") {
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  const test::SmoothMotion motion(model, 8);
  Retargeter<LogMap, DampedLeastSquares, JointPositionLimits, JointVelocityLimits> rt(model, map);
  rt.initialize(test::selfFrame(model, motion, map, 0.0));
  double worst = 0;
  for (int k = 1; k <= 100; ++k) {
    rt.setTargets(test::selfFrame(model, motion, map, 0.01 * k));
    REQUIRE(rt.step(0.01) == Status::Ok);
    worst = std::max(worst, (rt.jointPositions() - motion.joints(0.01 * k)).cwiseAbs().maxCoeff());
  }
  CHECK(worst * kDeg < 0.5);
}

TEST_CASE("The tree-sparse normal matrix (and the tree QP) equals the dense Σ w JᵀJ + λI",
          "[retargeter]") {
  // Guards the backward-pass assembly (subtree weights, ancestor pairs, mimic joints sharing a
  // column, the base's angular block) against the textbook product of dense Jacobians; and,
  // since H is not cleared between ticks when no column is shared, that every entry of its
  // pattern is rewritten each tick: the second check follows a step where half the links were
  // taken out of the cost (weight 0), so that joints with no weighted link below them must
  // write zeros over the last tick's values. With the tree solver, its per-body problem must
  // state the same QP (TreeQpProblem::toDense, whose own test checks it against the tree's cost).
  std::vector<Model> models = {humanoid(), humanoid(Base::Fixed)};
  for (const auto& r : test::sharedRobots()) models.push_back(loadUrdf(r.path.string(), r.base));
  for (const Model& model : models) {
    CAPTURE(model.name(), model.floatingBase());
    LinkMap map = test::selfMap(model);
    std::mt19937_64 rng(17);
    for (MappedLink& link : map.links) link.weight = uniformIn(rng, 0.0, 3.0);
    const auto check = [&]<class Backend>(bool tree) {
      RetargeterOptions options;
      options.regularization = 1e-3;
      options.baseRegularization = 2e-3;
      Retargeter<LogMap, Backend, JointPositionLimits, JointVelocityLimits> rt(model, map, options);
      const test::SmoothMotion motion(model, 23);
      rt.initialize(test::selfFrame(model, motion, map, 0.0));
      for (int round = 0; round < 2; ++round) {
        CAPTURE(tree, round);
        if (round == 1)
          for (int i = 1; i < rt.linkCount(); i += 2) rt.setLinkWeight(i, 0.0);
        rt.setTargets(test::selfFrame(model, motion, map, 0.3 + 0.2 * round));
        const Pose base = rt.basePose();
        const Eigen::VectorXd s = rt.jointPositions();
        const double dt = 0.01;
        REQUIRE(rt.step(dt) == Status::Ok);

        Data data(model);
        forwardKinematics(model, data, base, s);
        const int nv = model.nv();
        Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nv, nv), J(3, nv);
        Eigen::VectorXd g = Eigen::VectorXd::Zero(nv);
        for (int i = 0; i < rt.linkCount(); ++i) {
          const int frame = rt.linkFrame(i);
          Eigen::MatrixXd J6(6, nv);
          frameJacobian(model, data, frame, J6);
          J = J6.bottomRows(3);
          const Matrix3 R = updateFramePlacement(model, data, frame).R;
          const Vector3 y =
              log(rt.targetOrientation(i) * R.transpose()) / dt;  // deadbeat, end timing
          H += rt.linkWeight(i) * J.transpose() * J;
          g -= rt.linkWeight(i) * J.transpose() * y;
        }
        for (int k = 0; k < nv; ++k)
          H(k, k) += k < model.baseDofs() ? options.baseRegularization : options.regularization;
        // The tree solver's problem (when the robot has no shared columns) is the same QP.
        const QpProblem assembled = rt.qpProblem().assembled();
        CHECK((assembled.H - H).cwiseAbs().maxCoeff() < 1e-12 * (1 + H.cwiseAbs().maxCoeff()));
        CHECK((assembled.g - g).cwiseAbs().maxCoeff() < 1e-9 * (1 + g.cwiseAbs().maxCoeff()));
      }
    };
    check.template operator()<ActiveSet>(false);
    check.template operator()<TreeOrDense<ActiveSet>>(true);
  }
}

TEST_CASE("The tree solver steps as the dense ActiveSet does, limits active", "[retargeter]") {
  // Guards the TreeOrDense backend end to end: the per-body problem the step builds (weights,
  // targets, mimic multipliers, the base's terms, the bounds) and TreeActiveSet's warm starts
  // over a stream, against the dense path on the same robot and stream. The targets are the
  // robot's own motion turned by up to 0.9 rad per link, so that joint position and velocity
  // limits are active on most ticks. A robot with two joints on one variable (mimic) keeps the
  // dense path.
  std::vector<Model> models = {humanoid(), humanoid(Base::Fixed)};
  for (const auto& r : test::sharedRobots()) models.push_back(loadUrdf(r.path.string(), r.base));
  double activeOnTree = 0.0, ticksOnTree = 0.0;
  for (const Model& model : models) {
    CAPTURE(model.name(), model.floatingBase());
    const LinkMap map = test::selfMap(model);
    DefaultRetargeter tree(model, map);
    Retargeter<LogMap, ActiveSet, JointPositionLimits, JointVelocityLimits> reference(model, map);
    REQUIRE(reference.qpPath() == QpPath::Dense);
    const test::SmoothMotion motion(model, 41);
    const auto frame = [&](double t) {
      HumanFrame f = test::selfFrame(model, motion, map, t);
      for (std::size_t i = 0; i < f.orientations.size(); ++i) {
        const double k = double(i);
        const Vector3 turn(0.9 * std::sin(1.3 * t + k), 0.7 * std::sin(0.9 * t + 2 * k),
                           0.8 * std::sin(1.1 * t + 3 * k));
        f.orientations[i] = Quaternion(exp(turn) * f.orientations[i].toRotationMatrix());
      }
      return f;
    };
    tree.initialize(frame(0.0));
    reference.initialize(frame(0.0));
    double worst = 0.0, active = 0.0;
    for (int k = 1; k <= 300; ++k) {
      const HumanFrame f = frame(0.01 * k);
      tree.setTargets(f);
      reference.setTargets(f);
      REQUIRE(tree.step(0.01) == Status::Ok);
      REQUIRE(reference.step(0.01) == Status::Ok);
      worst = std::max(
          {worst, (tree.jointPositions() - reference.jointPositions()).lpNorm<Eigen::Infinity>(),
           (tree.basePose().R - reference.basePose().R).lpNorm<Eigen::Infinity>(),
           (tree.basePose().p - reference.basePose().p).lpNorm<Eigen::Infinity>()});
      for (const BoundState b : tree.qpSolution().bounds)
        active += b == BoundState::Lower || b == BoundState::Upper;
    }
    std::printf(
        "tree solver vs dense, %-9s %s: %s, max difference %.1e, %.1f active bounds per tick\n",
        model.name().c_str(), model.floatingBase() ? "floating" : "fixed",
        tree.qpPath() == QpPath::Tree ? "tree" : "dense (shared columns)", worst, active / 300);
    CHECK(worst < 1e-8);
    if (tree.qpPath() == QpPath::Tree) activeOnTree += active, ticksOnTree += 300;
  }
  CHECK(activeOnTree / ticksOnTree > 1.0);  // the limits were exercised
}

TEST_CASE("An idle base translation is fixed at its optimum, 0", "[retargeter]") {
  // Guards the shortcut that fixes the base's linear velocity at 0 when nothing couples it (no
  // base position target, no rows): the step's ν must be the optimum of the problem with those
  // three variables free, solved by a fresh QP; with a position target they must stay free.
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  const test::SmoothMotion motion(model, 5);
  RetargeterOptions tracking;
  tracking.basePosition.enabled = true;
  tracking.basePosition.segment = 0;  // the root link (selfMap)
  for (const bool track : {false, true}) {
    CAPTURE(track);
    DefaultRetargeter rt(model, map, track ? tracking : RetargeterOptions{});
    rt.initialize(test::selfFrame(model, motion, map, 0.0));
    for (int k = 1; k <= 20; ++k) {
      rt.setTargets(test::selfFrame(model, motion, map, 0.05 * k));
      REQUIRE(rt.step(0.01) == Status::Ok);
      QpProblem free = rt.qpProblem().assembled();
      for (int i = 0; i < 3; ++i) {
        CHECK((free.lower[i] == free.upper[i]) == !track);
        free.lower[i] = -std::numeric_limits<double>::infinity();
        free.upper[i] = std::numeric_limits<double>::infinity();
      }
      ActiveSet qp(free.variables(), free.inequalities(), free.equalities());
      QpSolution solution(free.variables(), free.inequalities(), free.equalities());
      REQUIRE(qp.solve(free, solution) == QpStatus::Optimal);
      CHECK((solution.x - rt.velocity()).cwiseAbs().maxCoeff() <
            1e-10 * (1 + solution.x.cwiseAbs().maxCoeff()));
      if (!track) CHECK(rt.velocity().head<3>().isZero(0.0));
    }
  }
}

TEST_CASE("Floating base: the base follows its segment's position when asked", "[retargeter]") {
  // Guards the base-position term (its columns, sign and gain) and the initial placement.
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);  // segment 0 is the root link
  const test::SmoothMotion motion(model, 31);
  RetargeterOptions options;
  options.basePosition.enabled = true;
  options.basePosition.segment = 0;
  options.basePosition.scale = 0.5;  // a robot half the person's size
  options.basePosition.offset = Vector3(0.1, 0, 0);
  DefaultRetargeter rt(model, map, options);
  rt.initialize(test::selfFrame(model, motion, map, 0.0));
  double worst = 0;
  for (int k = 1; k <= 200; ++k) {
    const double t = 0.01 * k;
    REQUIRE(rt.setTargets(test::selfFrame(model, motion, map, t)) == Status::Ok);
    REQUIRE(rt.step(0.01) == Status::Ok);
    const Vector3 expected = 0.5 * motion.base(t).p + Vector3(0.1, 0, 0);
    worst = std::max(worst, (rt.basePose().p - expected).norm());
  }
  // Not exact: the base regulariser (1e-4 against weight 1) takes a 1e-4 share of each step's
  // correction, made up on the next tick.
  CHECK(worst < 1e-5);
  // Without the option the base does not translate at all (orientations say nothing of it).
  DefaultRetargeter still(model, map);
  still.initialize(test::selfFrame(model, motion, map, 0.0));
  still.setTargets(test::selfFrame(model, motion, map, 0.01));
  still.step(0.01);
  CHECK(still.basePose().p.norm() < 1e-12);
  // Frames without positions are rejected when the base must follow one.
  HumanFrame noPositions = test::selfFrame(model, motion, map, 0.02);
  noPositions.positions.clear();
  CHECK(rt.setTargets(noPositions) == Status::InvalidTarget);
}

TEST_CASE("A tick as data: tick(input) is setTargets then step, output() copies whole",
          "[retargeter]") {
  // Guards the input and output structs a host logs and replays: tick() must take the frame
  // and dt exactly as setTargets + step do (bit for bit), and output() must hold the same
  // joints, velocity, base and statuses as the accessors.
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  const test::SmoothMotion motion(model, 13);
  DefaultRetargeter a(model, map), b(model, map);
  a.initialize(test::selfFrame(model, motion, map, 0.0));
  b.initialize(test::selfFrame(model, motion, map, 0.0));
  std::vector<TickOutput> log;
  for (int k = 1; k <= 50; ++k) {
    const TickInput input{test::selfFrame(model, motion, map, 0.01 * k), 0.01};
    REQUIRE(a.tick(input) == Status::Ok);
    b.setTargets(input.frame);
    REQUIRE(b.step(input.dt) == Status::Ok);
    CHECK(a.output().joints == b.jointPositions());
    CHECK(a.output().velocity == b.velocity());
    CHECK(a.output().base.R == b.basePose().R);
    CHECK(a.output().base.p == b.basePose().p);
    CHECK(a.output().jointVelocities() == b.jointVelocities());
    log.push_back(a.output());
  }
  CHECK(log.back().joints == a.jointPositions());  // a copy, not a view
  CHECK(log.front().joints != log.back().joints);
  CHECK(a.tick({test::selfFrame(model, motion, map, 1.0), -1.0}) == Status::InvalidTimeStep);
  CHECK(a.output().status == Status::InvalidTimeStep);
  CHECK(a.output().velocity.isZero(0.0));
}

TEST_CASE("A constraint whose rows change after set-up holds the output", "[retargeter]") {
  // Guards the row layout: a foot added through constraint<FootContact>() after the QP was
  // sized would write beyond its rows. The step must refuse (InvalidConstraints, output held,
  // velocity zero) rather than write out of range, in every later step too.
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  const test::SmoothMotion motion(model, 3);
  Retargeter<LogMap, ActiveSet, JointPositionLimits, JointVelocityLimits, FootContact> rt(model,
                                                                                          map);
  rt.initialize(test::selfFrame(model, motion, map, 0.0));
  rt.setTargets(test::selfFrame(model, motion, map, 0.01));
  REQUIRE(rt.step(0.01) == Status::Ok);
  rt.constraint<FootContact>().addFoot("l_sole", 0.16, 0.08);
  const Eigen::VectorXd before = rt.jointPositions();
  for (int k = 2; k < 5; ++k) {
    rt.setTargets(test::selfFrame(model, motion, map, 0.01 * k));
    CHECK(rt.step(0.01) == Status::InvalidConstraints);
    CHECK(rt.jointPositions() == before);
    CHECK(rt.velocity().isZero(0.0));
  }
  CHECK(std::string(toString(Status::InvalidConstraints)).find("after set-up") !=
        std::string::npos);
}

// The shortest working examples of docs/design.md §4, compiled and run as written there.
namespace design_examples {
struct HalfAngle {  // |E| = θ/2: a softer pull far from the target
  static Vector3 error(const Matrix3& desired, const Matrix3& current) {
    return 0.5 * log(desired * current.transpose());
  }
};
static_assert(RotationError<HalfAngle>);

class KneeSpeed {  // |ṡ_knee| ≤ 2 rad/s
 public:
  static constexpr bool needsRows = false;
  static constexpr bool readsBodyPositions = false;
  explicit KneeSpeed(const Model& m) : column_(m.column(m.variableIndex("r_knee"))) {}
  int rows() const { return 0; }
  void apply(const ConstraintContext&, QpProblem& p, int) noexcept {
    tightenBounds(p, column_, -2.0, 2.0);
  }

 private:
  int column_;
};
static_assert(RetargetingConstraint<KneeSpeed>);
}  // namespace design_examples

TEST_CASE("The design page's error map and constraint work as written", "[retargeter]") {
  // Guards the docs' examples (a new error map, a new constraint): they compile against the
  // concepts, a retargeter takes them on the tree path, and each does what its comment says.
  using namespace design_examples;
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  const test::SmoothMotion motion(model, 9);
  Retargeter<HalfAngle, TreeOrDense<ActiveSet>, JointPositionLimits, JointVelocityLimits, KneeSpeed>
      rt(model, map);
  REQUIRE(rt.qpPath() == QpPath::Tree);
  rt.initialize(test::selfFrame(model, motion, map, 0.0));
  const int knee = model.variableIndex("r_knee");
  double fastest = 0.0;
  for (int k = 1; k <= 200; ++k) {
    rt.setTargets(test::selfFrame(model, motion, map, 0.05 * k));  // fast: 10× the stream
    REQUIRE(rt.step(0.005) == Status::Ok);
    fastest = std::max(fastest, std::abs(rt.jointVelocities()[knee]));
  }
  CHECK(fastest <= 2.0 + 1e-12);
  CHECK(fastest > 1.9);  // the bound was reached, so it is what held the knee
  // HalfAngle halves the log map's error: the error vector's norm is θ/2.
  const Matrix3 R = exp(Vector3(0.3, -0.2, 0.5));
  CHECK(std::abs(HalfAngle::error(R, Matrix3::Identity()).norm() -
                 0.5 * angleBetween(R, Matrix3::Identity())) < 1e-15);
}

TEST_CASE("JointPositionLimits::setLimits narrows within the model's limits", "[retargeter]") {
  // Guards the override's meaning: a narrowed range holds in every output of a stream that
  // pushes past it; a range beyond the model's is cut to the model's (which the output clamp
  // enforces anyway, so a "widening" that silently did nothing is now explicit); a range
  // wholly outside the model's is refused, naming the joint, instead of holding every tick.
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  const int elbow = model.variableIndex("r_elbow");
  const JointLimits& l = model.variable(elbow).limits;
  JointPositionLimits limits(model);
  limits.setLimits("r_elbow", l.lower - 1.0, l.upper + 1.0);
  CHECK(limits.lower()[elbow] == l.lower);
  CHECK(limits.upper()[elbow] == l.upper);
  CHECK_THROWS_WITH(limits.setLimits("r_elbow", l.upper + 1.0, l.upper + 2.0),
                    Catch::Contains("'r_elbow'") && Catch::Contains("outside the model's"));
  const double lo = l.lower + 0.3 * (l.upper - l.lower), hi = l.lower + 0.5 * (l.upper - l.lower);
  limits.setLimits("r_elbow", lo, hi);
  Retargeter<LogMap, TreeOrDense<ActiveSet>, JointPositionLimits, JointVelocityLimits> rt(
      model, map, {}, limits, JointVelocityLimits(model));
  const test::SmoothMotion motion(model, 21);
  rt.initialize(test::selfFrame(model, motion, map, 0.0));
  double below = 0.0, above = 0.0, reachedLow = 1.0, reachedHigh = 1.0;
  for (int k = 1; k <= 400; ++k) {
    rt.setTargets(test::selfFrame(model, motion, map, 0.02 * k));
    REQUIRE(rt.step(0.01) == Status::Ok);
    const double s = rt.jointPositions()[elbow];
    below = std::max(below, lo - s);
    above = std::max(above, s - hi);
    reachedLow = std::min(reachedLow, s - lo);
    reachedHigh = std::min(reachedHigh, hi - s);
  }
  CHECK(below <= 0.0);  // exactly within: project() removes the round-off
  CHECK(above <= 0.0);
  CHECK((reachedLow < 1e-9 || reachedHigh < 1e-9));  // the stream pressed on the narrowed range
}

TEST_CASE("A target quaternion and its negative are one target", "[retargeter]") {
  // Guards q versus −q where quaternions enter the tick: a suit may stream either sign (and
  // flip between samples); the targets, and so the step, must not see the difference.
  const Model model = humanoid();
  const LinkMap map = test::selfMap(model);
  const test::SmoothMotion motion(model, 17);
  DefaultRetargeter plus(model, map), minus(model, map);
  plus.initialize(test::selfFrame(model, motion, map, 0.0));
  minus.initialize(test::selfFrame(model, motion, map, 0.0));
  for (int k = 1; k <= 50; ++k) {
    const HumanFrame frame = test::selfFrame(model, motion, map, 0.01 * k);
    HumanFrame flipped = frame;
    for (std::size_t i = k % 2; i < flipped.orientations.size(); i += 2)
      flipped.orientations[i].coeffs() *= -1.0;  // every other segment, alternating per frame
    REQUIRE(plus.setTargets(frame) == Status::Ok);
    REQUIRE(minus.setTargets(flipped) == Status::Ok);
    for (int i = 0; i < plus.linkCount(); ++i)
      CHECK((plus.targetOrientation(i) - minus.targetOrientation(i)).cwiseAbs().maxCoeff() < 1e-15);
    REQUIRE(plus.step(0.01) == Status::Ok);
    REQUIRE(minus.step(0.01) == Status::Ok);
    CHECK((plus.jointPositions() - minus.jointPositions()).cwiseAbs().maxCoeff() < 1e-12);
  }
}
