// step/<robot>[/<variant>]: one retargeting tick (targets set, QP built and solved, state
// integrated) on the links a whole-body retargeting maps, at 200 Hz. The "human" is the robot's
// own motion through a seeded sum of sinusoids whose swing exceeds the joint limits by a fifth,
// so that limits are active on a share of the ticks and the active set changes as a suit
// stream's does. Variants: the error map (skewvee, quaternion; default log), the backend
// (dls: damped least squares, clamped), and balance (FootContact and CenterOfMassSupport with
// both feet in stance, the base turning and swaying in place instead of travelling).

#include <random>

#include "retarget/constraints/center_of_mass_support.hpp"
#include "retarget/constraints/foot_contact.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/qp/damped_least_squares.hpp"
#include "retarget/retargeting/retargeter.hpp"
#include "support.hpp"

namespace retarget::bench {
namespace {

constexpr double kDt = 0.005;  // 200 Hz

/// Frames of the robot's own motion seen through its mapped links (segment i = link i).
std::vector<HumanFrame> targetStream(const Model& model, const LinkMap& map, int frames,
                                     bool inPlace = false) {
  std::mt19937_64 rng(42);
  const int n = model.variableCount();
  Eigen::VectorXd center(n), amplitude(n), frequency(n), phase(n);
  for (int i = 0; i < n; ++i) {
    const JointLimits& l = model.variable(i).limits;
    const double lo = std::max(l.lower, -2.0), hi = std::min(l.upper, 2.0);
    center[i] = 0.5 * (lo + hi);
    amplitude[i] = 0.6 * (hi - lo);  // ±0.6 of the range about its middle: beyond the limits
    frequency[i] = uniformIn(rng, 0.1, 0.4);
    phase[i] = uniformIn(rng, 0.0, 2 * kPi);
  }
  auto joints = [&](double t) {
    Eigen::VectorXd s(n);
    for (int i = 0; i < n; ++i)
      s[i] = center[i] + amplitude[i] * std::sin(2 * kPi * frequency[i] * t + phase[i]);
    return s;
  };
  auto base = [&](double t) {
    if (inPlace)
      return Pose{
          exp(Vector3(0.1 * std::sin(0.7 * t), 0.05 * std::sin(0.5 * t), 0.3 * std::sin(0.4 * t))),
          Vector3(0, 0, 1)};
    return Pose{exp(Vector3(0.2 * std::sin(0.7 * t), 0.1 * std::sin(0.5 * t), 0.8 * t)),
                Vector3(0.3 * t, 0, 1)};
  };
  std::vector<HumanFrame> stream;
  Data now(model), next(model);
  for (int k = 0; k < frames; ++k) {
    const double t = k * kDt;
    forwardKinematics(model, now, base(t), joints(t));
    forwardKinematics(model, next, base(t + 1e-6), joints(t + 1e-6));
    HumanFrame frame(static_cast<int>(map.segments.size()));
    for (const MappedLink& link : map.links) {
      const Frame& f = model.frame(model.frameIndex(link.robotLink));
      const Matrix3 R = now.oMb[f.body].R * f.body_M_frame.R;
      const Matrix3 Rn = next.oMb[f.body].R * f.body_M_frame.R;
      frame.orientations[link.segment] = Quaternion(R);
      frame.angularVelocities[link.segment] = log(Rn * R.transpose()) / 1e-6;
    }
    stream.push_back(frame);
  }
  return stream;
}

template <class ErrorMap, class Backend>
void stepBenchmark(benchmark::State& state, const Robot& robot) {
  const Model model = loadUrdf(robot.urdf.string(), robot.base);
  LinkMap map;
  for (const std::string& link : robot.mappedLinks) map.add(link, link);
  const std::vector<HumanFrame> stream = targetStream(model, map, 2000);
  Retargeter<ErrorMap, Backend, JointPositionLimits, JointVelocityLimits> rt(model, map);
  rt.initialize(stream.front());
  std::size_t tick = 0;
  double activeBounds = 0, iterations = 0, ticks = 0, failures = 0, restarts = 0;
  timePerCall(state, [&] {
    rt.setTargets(stream[tick++ % stream.size()]);
    const Status status = rt.step(kDt);
    benchmark::DoNotOptimize(rt.jointPositions().data());
    failures += status != Status::Ok;
  });
  // Counters from a second pass over the stream (outside the timed loop).
  for (const HumanFrame& frame : stream) {
    rt.setTargets(frame);
    rt.step(kDt);
    for (const BoundState b : rt.qpSolution().bounds) activeBounds += b != BoundState::Free;
    iterations += rt.qpSolution().iterations;
    if constexpr (requires { rt.backend().starts(); }) restarts += rt.backend().starts() - 1;
    ticks += 1;
  }
  state.counters["nv"] = model.nv();
  state.counters["links"] = rt.linkCount();
  state.counters["active_bounds"] = activeBounds / ticks;
  state.counters["qp_iterations"] = iterations / ticks;
  state.counters["not_ok"] = failures;
  state.counters["qp_restarts"] = restarts / ticks;  // extra factorisations per tick
}

/// The soles of the robots whose balance is benchmarked (as in their configs/).
struct Sole {
  const char* frame;
  double length, width;
  Vector3 offset;
};
std::vector<Sole> solesOf(const std::string& robot) {
  if (robot == "icub")
    return {{"l_sole", 0.12, 0.06, Vector3::Zero()}, {"r_sole", 0.12, 0.06, Vector3::Zero()}};
  if (robot == "humanoid")
    return {{"l_sole", 0.16, 0.08, Vector3::Zero()}, {"r_sole", 0.16, 0.08, Vector3::Zero()}};
  if (robot == "atlas")
    return {{"l_foot", 0.24, 0.12, Vector3(0.0426, 0.0017, -0.07645)},
            {"r_foot", 0.24, 0.12, Vector3(0.0426, -0.0017, -0.07645)}};
  return {};
}

void balanceBenchmark(benchmark::State& state, const Robot& robot) {
  const Model model = loadUrdf(robot.urdf.string(), robot.base);
  LinkMap map;
  for (const std::string& link : robot.mappedLinks) map.add(link, link);
  const std::vector<HumanFrame> stream = targetStream(model, map, 2000, /*inPlace=*/true);
  FootContact contact(model);
  CenterOfMassSupport support(model);
  for (const Sole& s : solesOf(robot.name)) {
    contact.addFoot(s.frame, s.length, s.width, s.offset);
    support.addFoot(s.frame, s.length, s.width, s.offset);
  }
  Retargeter<LogMap, ActiveSet, JointPositionLimits, JointVelocityLimits, FootContact,
             CenterOfMassSupport>
      rt(model, map, {}, JointPositionLimits(model), JointVelocityLimits(model), contact, support);
  rt.initialize(stream.front());
  std::size_t tick = 0;
  double relaxed = 0, iterations = 0, ticks = 0;
  timePerCall(state, [&] {
    rt.setTargets(stream[tick++ % stream.size()]);
    rt.step(kDt);
    benchmark::DoNotOptimize(rt.jointPositions().data());
  });
  for (const HumanFrame& frame : stream) {
    rt.setTargets(frame);
    relaxed += rt.step(kDt) == Status::ConstraintsInfeasible;
    iterations += rt.qpSolution().iterations;
    ticks += 1;
  }
  state.counters["nv"] = model.nv();
  state.counters["rows"] = rt.qpProblem().inequalities();
  state.counters["equalities"] = rt.qpProblem().equalities();
  state.counters["qp_iterations"] = iterations / ticks;
  state.counters["relaxed"] = relaxed / ticks;  // share of ticks with rows relaxed
}

template <class ErrorMap, class Backend>
void add(const std::string& name, const Robot& robot) {
  benchmark::RegisterBenchmark(
      name.c_str(), [robot](benchmark::State& st) { stepBenchmark<ErrorMap, Backend>(st, robot); })
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
}

const bool registered = [] {
  for (const Robot& robot : robots()) {
    add<LogMap, ActiveSet>("step/" + robot.name, robot);
    if (robot.name == "icub" || robot.name == "humanoid") {
      add<SkewVee, ActiveSet>("step/" + robot.name + "/skewvee", robot);
      add<QuaternionError, ActiveSet>("step/" + robot.name + "/quaternion", robot);
      add<LogMap, DampedLeastSquares>("step/" + robot.name + "/dls", robot);
    }
    if (!solesOf(robot.name).empty())
      benchmark::RegisterBenchmark(("step/" + robot.name + "/balance").c_str(),
                                   [robot](benchmark::State& st) { balanceBenchmark(st, robot); })
          ->UseManualTime()
          ->Unit(benchmark::kMicrosecond);
  }
  return true;
}();

}  // namespace
}  // namespace retarget::bench
