#pragma once
// Retargeting a whole recording offline: the loop the `retarget` command runs, as a library
// call, so that tools and tests share it. The mapping file's overrides (joint limits, a common
// velocity limit, regularisation) are applied, the first frame initialises, then every frame
// is stepped (optionally in substeps at a higher rate, targets interpolated by slerp) and
// handed to `onFrame(frame, basePose, jointPositions)`, or to
// `onFrame(frame, basePose, jointPositions, linkErrors)` (rad per mapped link) if it takes four.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <type_traits>
#include <vector>

#include "retarget/io/mapping.hpp"
#include "retarget/io/motion.hpp"
#include "retarget/retargeting/retargeter.hpp"

namespace retarget {

struct RetargetingSummary {
  std::vector<double> errorSum, errorMax;  // per mapped link, rad (sum over frames, max)
  std::vector<long> limitContacts;         // per joint: frames spent on a limit
  std::vector<double> stepMicros;          // wall time of each setTargets + step
  long frames = 0, notOk = 0;              // frames written; steps whose status was not Ok
  double meanError(int link) const { return frames ? errorSum[link] / double(frames) : 0.0; }
  double meanOverLinks() const {
    double m = 0;
    for (std::size_t i = 0; i < errorSum.size(); ++i) m += meanError(int(i));
    return errorSum.empty() ? 0.0 : m / double(errorSum.size());
  }
};

template <class ErrorMap, class OnFrame>
RetargetingSummary retargetMotion(const Model& model, const MappingFile& file, const LinkMap& map,
                                  const Motion& motion, double rate, OnFrame&& onFrame) {
  if (motion.frames.empty()) throw Error(motion.source + ": the motion has no frame");
  RetargeterOptions options;
  if (file.regularization) options.regularization = *file.regularization;
  Retargeter<ErrorMap, ActiveSet, JointPositionLimits, JointVelocityLimits> rt(model, map, options);
  if (file.jointVelocityLimit)
    rt.template constraint<JointVelocityLimits>().setAll(*file.jointVelocityLimit);
  for (const auto& [joint, o] : file.joints) {
    const int v = model.findVariable(joint);
    if (v < 0)
      throw Error(file.source + ":" + std::to_string(o.line) + ": robot '" + model.name() +
                  "' has no independent joint '" + joint + "'");
    const JointLimits& l = model.variable(v).limits;
    if (o.lower || o.upper)
      rt.template constraint<JointPositionLimits>().setLimits(joint, o.lower.value_or(l.lower),
                                                              o.upper.value_or(l.upper));
    if (o.velocity) rt.template constraint<JointVelocityLimits>().setLimit(joint, *o.velocity);
  }
  rt.initialize(motion.frames.front());

  RetargetingSummary sum;
  const int links = rt.linkCount();
  sum.errorSum.assign(links, 0.0);
  sum.errorMax.assign(links, 0.0);
  sum.limitContacts.assign(model.variableCount(), 0);
  sum.stepMicros.reserve(motion.frames.size());
  HumanFrame between = motion.frames.front();
  for (std::size_t k = 0; k < motion.frames.size(); ++k) {
    const HumanFrame& frame = motion.frames[k];
    if (k > 0) {
      const HumanFrame& previous = motion.frames[k - 1];
      const double interval = frame.time - previous.time;
      const int substeps = rate > 0 ? std::max(1, int(std::lround(interval * rate))) : 1;
      for (int j = 1; j <= substeps; ++j) {
        const HumanFrame* target = &frame;
        if (substeps > 1 && j < substeps) {
          const double a = double(j) / substeps;
          for (int i = 0; i < frame.segmentCount(); ++i) {
            between.orientations[i] = previous.orientations[i].slerp(a, frame.orientations[i]);
            between.angularVelocities[i] =
                (1 - a) * previous.angularVelocities[i] + a * frame.angularVelocities[i];
            between.positions[i] = (1 - a) * previous.positions[i] + a * frame.positions[i];
          }
          target = &between;
        }
        const auto start = std::chrono::steady_clock::now();
        rt.setTargets(*target);
        const Status status = rt.step(interval / substeps);
        sum.stepMicros.push_back(
            std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
                .count());
        sum.notOk += status != Status::Ok;
      }
    }
    const Eigen::VectorXd& error = rt.trackingErrors();
    for (int i = 0; i < links; ++i) {
      sum.errorSum[i] += error[i];
      sum.errorMax[i] = std::max(sum.errorMax[i], error[i]);
    }
    const Eigen::VectorXd& s = rt.jointPositions();
    for (int v = 0; v < model.variableCount(); ++v) {
      const JointLimits& l = model.variable(v).limits;
      const double margin = 1e-9 * (1 + std::abs(s[v]));
      sum.limitContacts[v] += s[v] <= l.lower + margin || s[v] >= l.upper - margin;
    }
    if constexpr (std::is_invocable_v<OnFrame&, const HumanFrame&, const Pose&,
                                      const Eigen::VectorXd&, const Eigen::VectorXd&>)
      onFrame(frame, rt.basePose(), s, error);
    else
      onFrame(frame, rt.basePose(), s);
    ++sum.frames;
  }
  return sum;
}

}  // namespace retarget
