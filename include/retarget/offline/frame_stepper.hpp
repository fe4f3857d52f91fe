#pragma once
// One frame of the offline loop: the retargeter stepped from the frame before to this one, in
// substeps whose targets are interpolated between the two (slerp for orientations), then, with
// `converge`, settled on the frame's own targets. Each step's wall time goes to the summary.

#include <chrono>
#include <cmath>

#include "retarget/offline/options.hpp"
#include "retarget/retargeting/human_frame.hpp"
#include "retarget/retargeting/retargeter.hpp"

namespace retarget {

class FrameStepper {
 public:
  /// `first`: a frame of the take, whose layout the interpolated frames copy.
  explicit FrameStepper(const HumanFrame& first) : between_(first) {}

  /// Steps `rt` from `previous` to `frame` in `substeps` steps (≥ 1); counts what it did in
  /// `sum` (steps not Ok, step times, settle iterations).
  template <class R>
  void step(R& rt, const HumanFrame& previous, const HumanFrame& frame, int substeps, bool converge,
            RetargetingSummary& sum) {
    const double interval = frame.time - previous.time;
    for (int j = 1; j <= substeps; ++j) {
      const HumanFrame* target = &frame;
      if (substeps > 1 && j < substeps) {
        interpolate(previous, frame, double(j) / substeps);
        target = &between_;
      }
      const auto start = std::chrono::steady_clock::now();
      rt.setTargets(*target);
      Status status = rt.step(interval / substeps);
      if (converge && j == substeps) {  // after the frame's own step(s)
        status = rt.settle(interval / substeps);
        sum.settleIterations += rt.settleIterations();
        sum.unsettled += rt.settleIterations() >= rt.options().settleIterations;
      }
      sum.stepMicros.push_back(
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start)
              .count());
      sum.notOk += status != Status::Ok;
    }
  }

  /// Substeps for a frame interval at `rate` steps per second (0: one per frame).
  static int substepsAt(double interval, double rate) {
    return rate > 0 ? std::max(1, int(std::lround(interval * rate))) : 1;
  }

 private:
  void interpolate(const HumanFrame& a, const HumanFrame& b, double t) {
    for (int i = 0; i < b.segmentCount(); ++i) {
      between_.orientations[i] = a.orientations[i].slerp(t, b.orientations[i]);
      between_.angularVelocities[i] = (1 - t) * a.angularVelocities[i] + t * b.angularVelocities[i];
      between_.positions[i] = (1 - t) * a.positions[i] + t * b.positions[i];
    }
  }

  HumanFrame between_;
};

}  // namespace retarget
