#pragma once
// The Retargeter's options, checked once when it is built.

#include <cmath>
#include <cstdint>
#include <string>

#include "retarget/core/error.hpp"
#include "retarget/lie/so3.hpp"
#include "retarget/retargeting/link_map.hpp"

namespace retarget {

/// When the targets set before a step hold (retargeting/retargeter.hpp, the header comment).
enum class TargetTiming : std::uint8_t { EndOfStep, StartOfStep };

/// Optional tracking of a human segment's position by the floating base:
/// p*_B = scale · p_H + offset, with its own weight and gain.
struct BasePositionTracking {
  bool enabled = false;
  int segment = -1;                  // index in HumanFrame::positions
  double scale = 1.0;                // robot / human size ratio (e.g. leg lengths)
  Vector3 offset = Vector3::Zero();  // world, metres, added after scaling
  double weight = 1.0;
  double gain = kDeadbeatGain;
};

struct RetargeterOptions {
  double regularization = 1e-4;  // λ in ‖Λν‖² = λ Σ ṡ² (joints); > 0 keeps the QP's H SPD
  double baseRegularization = 1e-4;  // the same for the six base velocities
  double feedForward = 1.0;          // c scale on ω* (0: feedback only)
  // rad/s: a target angular velocity longer than this is scaled down to it (a glitching suit
  // must not throw the feed-forward; human segments peak near 30 rad/s)
  double maxAngularVelocity = 100.0;
  TargetTiming timing = TargetTiming::EndOfStep;
  int substeps = 1;  // QP solves per step(dt), each over dt / substeps with the same targets
  bool alignHeading = true;                // initialize(): turn the robot to the human's heading
  int initializationIterations = 300;      // initialize(): at most this many static steps
  double initializationTolerance = 1e-11;  // ... until max |Δs| (rad or m) falls below this
  double initializationErrorCap = 0.3;     // rad: cap on each link's error while initialising
  int settleIterations = 1000;             // settle(): at most this many iterations
  double settleTolerance = 1e-9;           // ... until max |Δs| (rad or m) falls below this
  BasePositionTracking basePosition;
};

namespace detail {

/// Throws naming `where` and the option at fault; `segments`: the link map's segment count,
/// `floatingBase`: the model's.
inline void checkOptions(const RetargeterOptions& o, const std::string& where, int segments,
                         bool floatingBase) {
  auto positiveFinite = [&](double v, const std::string& name) {
    if (!(v > 0.0) || !std::isfinite(v))
      throw Error(where + ": option '" + name + "' must be finite and > 0, got " +
                  std::to_string(v));
  };
  positiveFinite(o.regularization, "regularization");
  positiveFinite(o.baseRegularization, "baseRegularization");
  if (!std::isfinite(o.feedForward)) throw Error(where + ": option 'feedForward' must be finite");
  if (!(o.maxAngularVelocity > 0.0))  // +∞ allowed: no cap
    throw Error(where + ": option 'maxAngularVelocity' must be > 0");
  if (o.substeps < 1) throw Error(where + ": option 'substeps' must be ≥ 1");
  if (o.initializationIterations < 1)
    throw Error(where + ": option 'initializationIterations' must be ≥ 1");
  if (o.settleIterations < 1) throw Error(where + ": option 'settleIterations' must be ≥ 1");
  if (!(o.settleTolerance >= 0.0)) throw Error(where + ": option 'settleTolerance' must be ≥ 0");
  const BasePositionTracking& bp = o.basePosition;
  if (bp.enabled) {
    if (!floatingBase) throw Error(where + ": base position tracking needs a floating base");
    if (bp.segment < 0 || bp.segment >= segments)
      throw Error(where + ": basePosition.segment " + std::to_string(bp.segment) +
                  " is not a segment of the map");
    positiveFinite(bp.scale, "basePosition.scale");
    positiveFinite(bp.weight, "basePosition.weight");
    if (!bp.offset.allFinite()) throw Error(where + ": basePosition.offset must be finite");
    if (!(bp.gain > 0.0)) throw Error(where + ": basePosition.gain must be > 0");
  }
}

}  // namespace detail
}  // namespace retarget
