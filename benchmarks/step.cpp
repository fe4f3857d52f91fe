// step/<robot>[/<variant>]: one retargeting tick (targets set, QP built and solved, state
// integrated) on the links a whole-body retargeting maps, at 200 Hz. The "human" is the robot's
// own motion through a seeded sum of sinusoids whose swing exceeds the joint limits by a fifth,
// so that limits are active on a share of the ticks and the active set changes as a suit
// stream's does. Variants: the error map (skewvee, quaternion; default log), the backend
// (dls: damped least squares, clamped; dense: ActiveSet on the dense H instead of the tree
// solver the default takes for bounds-only problems), and balance (FootContact and
// CenterOfMassSupport with both feet in stance, the base turning and swaying in place instead of
// travelling).

#include <random>
#include <utility>
#include <vector>

#include "retarget/constraints/center_of_mass_support.hpp"
#include "retarget/constraints/foot_contact.hpp"
#include "retarget/constraints/sole_free_axis.hpp"
#include "retarget/model/urdf.hpp"
#include "retarget/qp/damped_least_squares.hpp"
#include "retarget/retargeting/retargeter.hpp"
#include "support.hpp"

namespace retarget::bench {
namespace {

constexpr double kDt = 0.005;  // 200 Hz

/// The robot's own motion seen through its mapped links (segment i = link i), frame by frame
/// at 200 Hz, computed on demand outside the timed region: an unbounded smooth stream. (A
/// precomputed clip replayed in a loop jumped from its last frame back to its first once per
/// pass, a target jump no suit sends: those ticks cost 15–50 µs and were 0.15 % of the ticks.)
class TargetStream {
 public:
  TargetStream(const Model& model, const LinkMap& map, bool inPlace = false)
      : model_(model),
        inPlace_(inPlace),
        now_(model),
        next_(model),
        frame_(static_cast<int>(map.segments.size())) {
    std::mt19937_64 rng(42);
    const int n = model.variableCount();
    for (Eigen::VectorXd* v : {&center_, &amplitude_, &frequency_, &phase_, &s_}) v->resize(n);
    for (int i = 0; i < n; ++i) {
      const JointLimits& l = model.variable(i).limits;
      const double lo = std::max(l.lower, -2.0), hi = std::min(l.upper, 2.0);
      center_[i] = 0.5 * (lo + hi);
      amplitude_[i] = 0.6 * (hi - lo);  // ±0.6 of the range about its middle: beyond the limits
      frequency_[i] = uniformIn(rng, 0.1, 0.4);
      phase_[i] = uniformIn(rng, 0.0, 2 * kPi);
    }
    for (const MappedLink& link : map.links)  // resolved once: frame() runs every tick
      links_.push_back({link.segment, model.frameIndex(link.robotLink)});
  }

  /// Frame k (time k · kDt).
  const HumanFrame& frame(std::size_t k) {
    const double t = double(k) * kDt;
    kinematicsAt(t, now_);
    kinematicsAt(t + 1e-6, next_);
    for (const auto& [segment, frameIndex] : links_) {
      const Frame& f = model_.frame(frameIndex);
      const Matrix3 R = now_.oMb[f.body].R * f.body_M_frame.R;
      const Matrix3 Rn = next_.oMb[f.body].R * f.body_M_frame.R;
      frame_.orientations[segment] = Quaternion(R);
      frame_.angularVelocities[segment] = log(Rn * R.transpose()) / 1e-6;
    }
    return frame_;
  }

 private:
  void kinematicsAt(double t, Data& data) {
    for (Eigen::Index i = 0; i < s_.size(); ++i)
      s_[i] = center_[i] + amplitude_[i] * std::sin(2 * kPi * frequency_[i] * t + phase_[i]);
    const Pose base =
        inPlace_ ? Pose{exp(Vector3(0.1 * std::sin(0.7 * t), 0.05 * std::sin(0.5 * t),
                                    0.3 * std::sin(0.4 * t))),
                        Vector3(0, 0, 1)}
                 : Pose{exp(Vector3(0.2 * std::sin(0.7 * t), 0.1 * std::sin(0.5 * t), 0.8 * t)),
                        Vector3(0.3 * t, 0, 1)};
    forwardKinematics(model_, data, base, s_);
  }

  const Model& model_;
  std::vector<std::pair<int, int>> links_;  // (segment, robot frame) of each mapped link
  bool inPlace_;
  Data now_, next_;
  HumanFrame frame_;
  Eigen::VectorXd center_, amplitude_, frequency_, phase_, s_;
};

template <class ErrorMap, class Backend>
void stepBenchmark(benchmark::State& state, const Robot& robot, const RetargeterOptions& options) {
  const Model model = loadUrdf(robot.urdf.string(), robot.base);
  LinkMap map;
  for (const std::string& link : robot.mappedLinks) map.add(link, link);
  TargetStream stream(model, map);
  Retargeter<ErrorMap, Backend, JointPositionLimits, JointVelocityLimits> rt(model, map, options);
  rt.initialize(stream.frame(0));
  std::size_t tick = 0;
  const HumanFrame* next = nullptr;
  double activeBounds = 0, iterations = 0, ticks = 0, failures = 0, restarts = 0;
  timePerCall(
      state, [&] { next = &stream.frame(++tick); },
      [&] {
        rt.setTargets(*next);
        const Status status = rt.step(kDt);
        benchmark::DoNotOptimize(rt.jointPositions().data());
        failures += status != Status::Ok;
      });
  // Counters over the next 2000 ticks (10 s), outside the timed loop.
  for (int k = 0; k < 2000; ++k) {
    rt.setTargets(stream.frame(++tick));
    rt.step(kDt);
    // Bounds the QP found active (not the variables the retargeter fixed: an idle base
    // translation, lower == upper == 0).
    for (const BoundState b : rt.qpSolution().bounds)
      activeBounds += b == BoundState::Lower || b == BoundState::Upper;
    iterations += rt.qpSolution().iterations;
    if constexpr (requires { rt.backend().starts(); })
      restarts += rt.backend().starts() - 1;
    else if constexpr (requires { rt.backend().dense().starts(); })
      if (rt.qpPath() == QpPath::Dense) restarts += rt.backend().dense().starts() - 1;
    ticks += 1;
  }
  state.counters["nv"] = model.nv();
  state.counters["links"] = rt.linkCount();
  state.counters["active_bounds"] = activeBounds / ticks;
  state.counters["qp_iterations"] = iterations / ticks;
  state.counters["not_ok"] = failures;
  state.counters["qp_restarts"] = restarts / ticks;  // extra factorisations per tick
  state.counters["tree"] = rt.qpPath() == QpPath::Tree;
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
  if (robot == "humanoid" || robot == "humanoid_pitch_ankles")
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
  TargetStream stream(model, map, /*inPlace=*/true);
  FootContact contact(model);
  CenterOfMassSupport support(model);
  for (const Sole& s : solesOf(robot.name)) {  // the free axis as the offline loop finds it
    const SoleFreeAxis free = soleFreeAxis(model, s.frame, s.length);
    contact.setFreeAxis(contact.addFoot(s.frame, s.length, s.width, s.offset), free);
    support.setFreeAxis(support.addFoot(s.frame, s.length, s.width, s.offset), free);
  }
  Retargeter<LogMap, ActiveSet, JointPositionLimits, JointVelocityLimits, FootContact,
             CenterOfMassSupport>
      rt(model, map, {}, JointPositionLimits(model), JointVelocityLimits(model), contact, support);
  rt.initialize(stream.frame(0));
  std::size_t tick = 0;
  const HumanFrame* next = nullptr;
  double relaxed = 0, iterations = 0, ticks = 0;
  timePerCall(
      state, [&] { next = &stream.frame(++tick); },
      [&] {
        rt.setTargets(*next);
        rt.step(kDt);
        benchmark::DoNotOptimize(rt.jointPositions().data());
      });
  for (int k = 0; k < 2000; ++k) {
    rt.setTargets(stream.frame(++tick));
    relaxed += rt.step(kDt) == Status::ConstraintsInfeasible;
    iterations += rt.qpSolution().iterations;
    ticks += 1;
  }
  state.counters["nv"] = model.nv();
  state.counters["rows"] = rt.qpProblem().dense.inequalities();
  state.counters["equalities"] = rt.qpProblem().dense.equalities();
  state.counters["qp_iterations"] = iterations / ticks;
  state.counters["relaxed"] = relaxed / ticks;  // share of ticks with rows relaxed
}

template <class ErrorMap, class Backend>
void add(const std::string& name, const Robot& robot, RetargeterOptions options = {}) {
  benchmark::RegisterBenchmark(name.c_str(),
                               [robot, options](benchmark::State& st) {
                                 stepBenchmark<ErrorMap, Backend>(st, robot, options);
                               })
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
}

const bool registered = [] {
  for (const Robot& robot : robots()) {
    using Exact = TreeOrDense<ActiveSet>;
    add<LogMap, Exact>("step/" + robot.name, robot);
    if (robot.name == "icub" || robot.name == "humanoid") {
      add<SkewVee, Exact>("step/" + robot.name + "/skewvee", robot);
      add<QuaternionError, Exact>("step/" + robot.name + "/quaternion", robot);
      add<LogMap, DampedLeastSquares>("step/" + robot.name + "/dls", robot);
      add<LogMap, ActiveSet>("step/" + robot.name + "/dense", robot);
    }
    if (!solesOf(robot.name).empty())
      benchmark::RegisterBenchmark(("step/" + robot.name + "/balance").c_str(),
                                   [robot](benchmark::State& st) { balanceBenchmark(st, robot); })
          ->UseManualTime()
          ->Unit(benchmark::kMicrosecond);
  }
  // The humanoid with pitch-only ankles: soles that rest on an edge (balance only).
  const Robot pitchOnly{"humanoid_pitch_ankles",
                        test::sourceDir() / "models/retarget_humanoid_pitch_ankles.urdf",
                        Base::Floating, mappedLinksOf("humanoid")};
  add<LogMap, TreeOrDense<ActiveSet>>("step/" + pitchOnly.name, pitchOnly);
  benchmark::RegisterBenchmark(
      ("step/" + pitchOnly.name + "/balance").c_str(),
      [pitchOnly](benchmark::State& st) { balanceBenchmark(st, pitchOnly); })
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
  return true;
}();

}  // namespace
}  // namespace retarget::bench
