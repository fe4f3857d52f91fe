// Smoothing for the controller: the minimum-jerk filter and the gain schedule.
// What each filter test guards:
//  - the step response equals the analytic response of the continuous law
//    x''' = (60/T³)(r − x) − (36/T²)x' − (9/T)x'' (partial fractions over the roots of its
//    characteristic cubic, an independent computation), at any dt, mixed dts included — catches
//    a wrong discretisation, a wrong coefficient, a dt cache that is not refreshed;
//  - the documented settling figures (95 %, 1 %, overshoot) are the measured ones;
//  - spike rejection limits a jump to maxJump per update and counts it; NaN references are
//    ignored per joint; dt ≤ 0 changes nothing; the output never leaves the joint limits;
//  - update() allocates nothing.

#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>
#include <complex>
#include <cstdio>

#include <random>

#include "allocation_counter.hpp"
#include "retarget/filters/minimum_jerk.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/retargeting/gain_schedule.hpp"
#include "retarget/retargeting/retargeter.hpp"
#include "support.hpp"

using namespace retarget;

namespace {

/// Unit step response (position, velocity) of the continuous filter with horizon T, at t.
std::pair<double, double> analyticStep(double T, double t) {
  const double c0 = 60 / (T * T * T), c1 = 36 / (T * T), c2 = 9 / T;
  Eigen::Matrix3d companion;
  companion << 0, 1, 0, 0, 0, 1, -c0, -c1, -c2;
  const Eigen::Vector3cd p = Eigen::EigenSolver<Eigen::Matrix3d>(companion).eigenvalues();
  // Y(s) = c0 / (s q(s)) = 1/s + Σ_i r_i / (s − p_i), r_i = c0 / (p_i Π_{j≠i} (p_i − p_j)).
  std::complex<double> x = 1.0, v = 0.0;
  for (int i = 0; i < 3; ++i) {
    std::complex<double> d = p[i];
    for (int j = 0; j < 3; ++j)
      if (j != i) d *= p[i] - p[j];
    const std::complex<double> r = c0 / d, e = std::exp(p[i] * t);
    x += r * e;
    v += r * p[i] * e;
  }
  return {x.real(), v.real()};
}

}  // namespace

TEST_CASE("Minimum jerk: the step response is the analytic one, at any dt", "[filters]") {
  const double T = 0.3;
  for (const double dt : {0.001, 0.005, 0.0123}) {
    CAPTURE(dt);
    MinimumJerk filter(1, T);
    filter.reset(Eigen::VectorXd::Zero(1));
    double worst = 0, worstVelocity = 0;
    for (int k = 1; k * dt <= 3 * T; ++k) {
      REQUIRE(filter.update(Eigen::VectorXd::Ones(1), dt) == FilterStatus::Ok);
      const auto [x, v] = analyticStep(T, k * dt);
      worst = std::max(worst, std::abs(filter.position()[0] - x));
      worstVelocity = std::max(worstVelocity, std::abs(filter.velocity()[0] - v) * T);
    }
    CHECK(worst < 1e-12);
    CHECK(worstVelocity < 1e-11);
  }
  // Mixed step lengths: the exact discretisation holds for each.
  MinimumJerk filter(2, T);
  filter.reset(Eigen::Vector2d(0.0, 1.0));
  const Eigen::Vector2d target(2.0, -1.0);  // steps of +2 and −2
  double t = 0, worst = 0;
  for (int k = 0; k < 200; ++k) {
    const double dt = 0.001 + 0.004 * ((k * 7) % 5) / 4.0;
    filter.update(target, dt);
    t += dt;
    const double y = analyticStep(T, t).first;
    worst = std::max({worst, std::abs(filter.position()[0] - 2 * y),
                      std::abs(filter.position()[1] - (1 - 2 * y))});
  }
  CHECK(worst < 1e-12);
}

TEST_CASE("Minimum jerk: settling as documented", "[filters]") {
  // 95 % at 1.09 T, within 1 % from 1.77 T, overshoot 1.63 % (minimum_jerk.hpp).
  const double T = 1.0, h = 1e-4;
  double t95 = -1, t1 = 0, peak = 0;
  for (double t = h; t < 6; t += h) {
    const double y = analyticStep(T, t).first;
    if (t95 < 0 && y >= 0.95) t95 = t;
    if (std::abs(y - 1) > 0.01) t1 = t;
    peak = std::max(peak, y);
  }
  std::printf("minimum jerk, T = 1: 95 %% at %.3f, within 1 %% after %.3f, overshoot %.2f %%\n",
              t95, t1, 100 * (peak - 1));
  CHECK(t95 == Approx(1.09).margin(0.005));
  CHECK(t1 == Approx(1.77).margin(0.005));
  CHECK(100 * (peak - 1) == Approx(1.63).margin(0.005));
}

TEST_CASE("Minimum jerk: spikes limited and counted, NaN ignored, limits kept", "[filters]") {
  MinimumJerk filter(3, 0.2, 0.1);
  filter.setLimits(Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(1, 1, 0.5));
  filter.reset(Eigen::Vector3d(0, 0, 0.4));
  // Joint 0 jumps by 1.05 rad: limited to 0.1 per update, counted each time until reached.
  const Eigen::Vector3d jump(1.05, 0.0, 0.4);
  CHECK(filter.update(jump, 0.01) == FilterStatus::SpikeLimited);
  CHECK(filter.spikes() == 1);
  MinimumJerk reference(1, 0.2);  // the same filter fed the limited reference
  reference.reset(Eigen::VectorXd::Zero(1));
  reference.update(Eigen::VectorXd::Constant(1, 0.1), 0.01);
  CHECK(filter.position()[0] == Approx(reference.position()[0]).margin(1e-15));
  for (int k = 0; k < 20; ++k) filter.update(jump, 0.01);
  CHECK(filter.totalSpikes() == 10);  // 0.1, 0.2, ..., 1.0 limited; then within 0.1
  // NaN on one joint: that joint keeps its reference, the others move on.
  Eigen::Vector3d bad(std::nan(""), 0.05, 0.4);
  CHECK(filter.update(bad, 0.01) == FilterStatus::InvalidTarget);
  CHECK(filter.position().allFinite());
  // dt ≤ 0: nothing changes.
  const Eigen::VectorXd before = filter.position();
  CHECK(filter.update(jump, 0.0) == FilterStatus::InvalidTimeStep);
  CHECK(filter.update(jump, -1.0) == FilterStatus::InvalidTimeStep);
  CHECK(filter.position() == before);
  // A step onto the upper limit: the overshoot (1.63 %) never reaches the output.
  double highest = 0;
  for (int k = 0; k < 200; ++k) {
    filter.update(Eigen::Vector3d(0, 0, 0.5), 0.005);
    highest = std::max(highest, filter.position()[2]);
  }
  CHECK(highest == 0.5);
}

TEST_CASE("Minimum jerk: update allocates nothing", "[filters]") {
  MinimumJerk filter(40, 0.25, 0.2);
  const Eigen::VectorXd target = Eigen::VectorXd::LinSpaced(40, -1, 1);
  filter.update(target, 0.005);
  Eigen::VectorXd moving = target;  // sized before counting: a temporary per call would count
  test::AllocationCounter counter;
  for (int k = 0; k < 100; ++k) {
    moving.noalias() = target * std::sin(0.1 * k);
    filter.update(moving, k % 3 ? 0.005 : 0.004);
  }
  CHECK(counter.count() == 0);
}

// ------------------------------------------------------------------ gain schedule
// What it guards: the blend follows the minimum-jerk profile exactly and ends on the phase's
// values; a switch in the middle of a blend does not jump; a group blended to 0 stops driving
// its joints (the legs stay exactly where they are while their targets wander) and a group at 1
// drives them; bad set-up names the culprit; apply() allocates nothing.

namespace {

struct WeightLog {  // stands in for a Retargeter
  std::vector<double> weights = std::vector<double>(64, -1.0);
  bool setLinkWeight(int link, double w) noexcept {
    weights[static_cast<std::size_t>(link)] = w;
    return true;
  }
};

LinkMap humanoidSelfMap(const Model& model) {
  LinkMap map;
  for (int b = 0; b < model.bodyCount(); ++b) map.add(model.body(b).name, model.body(b).name);
  return map;
}

std::vector<std::string> legLinks(const LinkMap& map) {
  std::vector<std::string> legs;
  for (const MappedLink& l : map.links)
    if (l.robotLink.find("hip") != std::string::npos ||
        l.robotLink.find("leg") != std::string::npos ||
        l.robotLink.find("ankle") != std::string::npos ||
        l.robotLink.find("foot") != std::string::npos)
      legs.push_back(l.robotLink);
  return legs;
}

}  // namespace

TEST_CASE("Gain schedule: minimum-jerk blends between phases", "[filters]") {
  const Model model =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
  LinkMap map = humanoidSelfMap(model);
  map.links[0].weight = 2.0;  // the schedule scales the map's own weights
  GainSchedule schedule(map, 0.4);
  const std::vector<std::string> legs = legLinks(map);
  REQUIRE(legs.size() == 12);
  schedule.addGroup("legs", legs);
  schedule.addGroup("base", {map.links[0].robotLink});
  const int walking = schedule.addPhase("walking", {{"legs", 0.0}, {"base", 0.5}});
  WeightLog log;
  schedule.apply(log, 0.01);
  CHECK(log.weights[0] == 2.0);
  REQUIRE(schedule.switchTo(walking));
  const int leg =
      static_cast<int>(std::find_if(map.links.begin(), map.links.end(),
                                    [&](const MappedLink& l) { return l.robotLink == legs[0]; }) -
                       map.links.begin());
  double worst = 0;
  for (int k = 1; k <= 50; ++k) {  // 0.5 s: past the end of the blend
    schedule.apply(log, 0.01);
    const double tau = std::min(k * 0.01 / 0.4, 1.0);
    const double s = 10 * std::pow(tau, 3) - 15 * std::pow(tau, 4) + 6 * std::pow(tau, 5);
    worst = std::max({worst, std::abs(schedule.scale(leg) - (1 - s)),
                      std::abs(log.weights[0] - 2.0 * (1 - 0.5 * s))});
  }
  CHECK(worst < 1e-12);
  CHECK(schedule.scale(leg) == 0.0);
  CHECK(log.weights[0] == 1.0);
  CHECK(!schedule.blending());
  // Back to standing, then a switch half-way: no jump, and the new blend starts from there.
  schedule.switchTo(schedule.phaseIndex("initial"));
  for (int k = 0; k < 20; ++k) schedule.apply(log, 0.01);
  const double before = schedule.scale(leg);
  CHECK(before == Approx(0.5).margin(1e-12));  // τ = 0.5: the profile's midpoint
  schedule.switchTo(walking);
  schedule.apply(log, 0.001);
  CHECK(std::abs(schedule.scale(leg) - before) < 1e-6);
  // Set-up errors name the culprit.
  CHECK_THROWS_WITH(schedule.addGroup("arms", {"no_such_link"}), Catch::Contains("no_such_link"));
  CHECK_THROWS_WITH(schedule.addGroup("again", {legs[0]}), Catch::Contains("already in group"));
  CHECK_THROWS_WITH(schedule.addPhase("bad", {{"nope", 0.0}}), Catch::Contains("'nope'"));
  CHECK_THROWS_WITH(schedule.phaseIndex("running"), Catch::Contains("running"));
  // apply() allocates nothing.
  test::AllocationCounter counter;
  for (int k = 0; k < 100; ++k) {
    if (k % 30 == 0) schedule.switchTo(k % 60 ? walking : 0);
    schedule.apply(log, 0.01);
  }
  CHECK(counter.count() == 0);
}

TEST_CASE("Gain schedule: legs blended out are left to the walking controller", "[filters]") {
  const Model model =
      loadUrdf((test::sourceDir() / "models/retarget_humanoid.urdf").string(), Base::Floating);
  const LinkMap map = humanoidSelfMap(model);
  DefaultRetargeter rt(model, map);
  GainSchedule schedule(map, 0.2);
  schedule.addGroup("legs", legLinks(map));
  const int walking = schedule.addPhase("walking", {{"legs", 0.0}});
  // Targets: the robot's own posture, legs wandering about it.
  Data data(model);
  std::mt19937_64 rng(2);
  const Eigen::VectorXd s0 = 0.2 * Eigen::VectorXd::Ones(model.variableCount());
  forwardKinematics(model, data, Pose{}, s0);
  HumanFrame frame(static_cast<int>(map.segments.size()));
  for (std::size_t i = 0; i < map.links.size(); ++i)
    frame.orientations[map.links[i].segment] =
        Quaternion(data.oMb[model.frame(model.frameIndex(map.links[i].robotLink)).body].R);
  rt.initialize(frame);
  const std::vector<std::string> legs = legLinks(map);
  auto wander = [&] {
    HumanFrame f = frame;
    for (std::size_t i = 0; i < map.links.size(); ++i)
      if (std::find(legs.begin(), legs.end(), map.links[i].robotLink) != legs.end())
        f.orientations[map.links[i].segment] =
            Quaternion(exp(0.3 * randomUnitVector(rng)) *
                       f.orientations[map.links[i].segment].toRotationMatrix());
    return f;
  };
  auto legJointsMoved = [&](int ticks) {
    const Eigen::VectorXd before = rt.jointPositions();
    double moved = 0;
    for (int k = 0; k < ticks; ++k) {
      schedule.apply(rt, 0.01);
      rt.setTargets(wander());
      REQUIRE(rt.step(0.01) == Status::Ok);
    }
    for (int v = 0; v < model.variableCount(); ++v) {
      const std::string& name = model.variable(v).name;
      if (name.find("hip") != std::string::npos || name.find("knee") != std::string::npos ||
          name.find("ankle") != std::string::npos)
        moved = std::max(moved, std::abs(rt.jointPositions()[v] - before[v]));
    }
    return moved;
  };
  CHECK(legJointsMoved(20) > 0.05);  // standing: the legs follow their targets
  schedule.switchTo(walking);
  legJointsMoved(20);                    // the blend (0.2 s)
  CHECK(legJointsMoved(50) == 0.0);      // walking: not a single bit of leg motion
  CHECK(rt.trackingErrors()[0] < 1e-6);  // while the rest still tracks
}
