#pragma once
// MinimumJerk: the controller-side smoothing of joint references (design.md §2.5), with spike
// rejection.
//
// Each joint follows its reference through the receding-horizon minimum-jerk law: at every
// instant, the jerk is the initial jerk of the minimum-jerk (quintic) motion that would take
// the joint from its position x, velocity v and acceleration a to the reference r at rest in
// the horizon T (Hogan 1984; Flash & Hogan 1985):
//
//   x''' = (60/T³)(r − x) − (36/T²) x' − (9/T) x''.
//
// A linear third-order system, so the filter is exact at any dt: the reference is held over
// the step and the state is advanced by the exact zero-order-hold discretisation
// z ← Φ z + Γ r, [Φ Γ; 0 1] = exp([A B; 0 0] dt). Its poles (s = −3.64/T and −2.68/T ± 3.05i/T)
// give a step response that reaches 95 % of the step at 1.09 T and stays within 1 % after
// 1.77 T, with a 1.63 % overshoot; the test checks the filter against this analytic response.
//
// Spike rejection: a reference that jumps by more than `maxJump` (rad) from the previous one is
// limited to that jump, and counted (spikes()): a glitch then moves the output by a smoothed
// maxJump instead of a smoothed glitch. Non-finite references are ignored joint by joint (the
// previous reference is kept) and reported. The reported position is clamped into the joint
// limits (the filter's overshoot must not command a joint past them); the internal state is
// not, so the clamp never disturbs the dynamics.
//
// update() is noexcept and allocates nothing.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "retarget/core/error.hpp"
#include "retarget/model/model.hpp"

namespace retarget {

enum class FilterStatus : std::uint8_t {
  Ok,
  SpikeLimited,     // some reference jumped by more than maxJump: limited (spikes() says how many)
  InvalidTarget,    // some reference was not finite: that joint kept its previous reference
  InvalidTimeStep,  // dt not finite or ≤ 0: nothing changed
};

inline const char* toString(FilterStatus status) {
  switch (status) {
    case FilterStatus::Ok:
      return "ok";
    case FilterStatus::SpikeLimited:
      return "spike limited";
    case FilterStatus::InvalidTarget:
      return "invalid reference";
    case FilterStatus::InvalidTimeStep:
      return "invalid time step";
  }
  return "unknown";
}

namespace detail {

/// exp(M) for a small matrix: scaling and squaring with a Taylor series (‖M‖ ≤ 1/4 after
/// scaling, 16 terms: round-off level). Fixed size, no allocation.
template <int N>
Eigen::Matrix<double, N, N> expSmall(const Eigen::Matrix<double, N, N>& M) {
  const double norm = M.cwiseAbs().rowwise().sum().maxCoeff();
  int squarings = 0;
  if (norm > 0.25) squarings = static_cast<int>(std::ceil(std::log2(norm / 0.25)));
  const Eigen::Matrix<double, N, N> S = M / std::ldexp(1.0, squarings);
  Eigen::Matrix<double, N, N> term = Eigen::Matrix<double, N, N>::Identity();
  Eigen::Matrix<double, N, N> sum = term;
  for (int k = 1; k <= 16; ++k) {
    term = term * S / k;
    sum += term;
  }
  for (int i = 0; i < squarings; ++i) sum = sum * sum;
  return sum;
}

}  // namespace detail

class MinimumJerk {
 public:
  /// `size` joints, horizon T (s, > 0), largest accepted jump of the reference per update
  /// (rad; ∞: no spike rejection). No limits until setLimits().
  MinimumJerk(int size, double horizon, double maxJump = std::numeric_limits<double>::infinity())
      : horizon_(horizon), maxJump_(maxJump) {
    if (size < 0) throw Error("MinimumJerk: size must be ≥ 0");
    if (!(horizon > 0.0) || !std::isfinite(horizon))
      throw Error("MinimumJerk: the horizon must be finite and > 0 s, got " +
                  std::to_string(horizon));
    if (!(maxJump > 0.0)) throw Error("MinimumJerk: maxJump must be > 0 (∞: no spike rejection)");
    const double inf = std::numeric_limits<double>::infinity();
    x_.setZero(size);
    v_.setZero(size);
    a_.setZero(size);
    input_.setZero(size);
    output_.setZero(size);
    lower_.setConstant(size, -inf);
    upper_.setConstant(size, inf);
  }

  /// One entry per independent joint of `model`, clamped into its limits.
  MinimumJerk(const Model& model, double horizon,
              double maxJump = std::numeric_limits<double>::infinity())
      : MinimumJerk(model.variableCount(), horizon, maxJump) {
    for (int i = 0; i < model.variableCount(); ++i) {
      lower_[i] = model.variable(i).limits.lower;
      upper_[i] = model.variable(i).limits.upper;
    }
  }

  void setLimits(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) {
    if (lower.size() != size() || upper.size() != size() || (lower.array() > upper.array()).any())
      throw Error("MinimumJerk::setLimits: need " + std::to_string(size()) +
                  " lower ≤ upper values");
    lower_ = lower;
    upper_ = upper;
  }

  /// At rest at `position` (set-up; the first valid update() does this by itself).
  void reset(const Eigen::VectorXd& position) {
    if (position.size() != size() || !position.allFinite())
      throw Error("MinimumJerk::reset: need " + std::to_string(size()) + " finite values");
    x_ = position;
    input_ = position;
    v_.setZero();
    a_.setZero();
    output_ = x_.cwiseMax(lower_).cwiseMin(upper_);
    started_ = true;
  }

  /// Advances the filter by dt towards `reference` (held over the step). Returns the status;
  /// position() is the smoothed reference for the controller.
  FilterStatus update(const Eigen::VectorXd& reference, double dt) noexcept {
    if (!(dt > 0.0) || !std::isfinite(dt)) return FilterStatus::InvalidTimeStep;
    if (reference.size() != size()) return FilterStatus::InvalidTarget;
    FilterStatus status = FilterStatus::Ok;
    spikes_ = 0;
    if (!started_) {  // at rest on the first finite reference
      if (!reference.allFinite()) return FilterStatus::InvalidTarget;
      x_ = reference;
      input_ = reference;
      started_ = true;
    }
    if (dt != dt_) discretize(dt);
    for (int i = 0; i < size(); ++i) {
      double r = reference[i];
      if (!std::isfinite(r)) {
        r = input_[i];
        status = FilterStatus::InvalidTarget;
      } else if (std::abs(r - input_[i]) > maxJump_) {
        r = input_[i] + std::copysign(maxJump_, r - input_[i]);
        ++spikes_;
      }
      input_[i] = r;
      const Eigen::Vector3d z(x_[i], v_[i], a_[i]);
      const Eigen::Vector3d next = phi_ * z + gamma_ * r;
      x_[i] = next[0];
      v_[i] = next[1];
      a_[i] = next[2];
      output_[i] = std::min(std::max(x_[i], lower_[i]), upper_[i]);
    }
    totalSpikes_ += spikes_;
    if (status == FilterStatus::Ok && spikes_ > 0) status = FilterStatus::SpikeLimited;
    return status;
  }

  const Eigen::VectorXd& position() const { return output_; }  // within the limits
  const Eigen::VectorXd& velocity() const { return v_; }
  const Eigen::VectorXd& acceleration() const { return a_; }
  int spikes() const { return spikes_; }             // joints limited by the last update
  long totalSpikes() const { return totalSpikes_; }  // since construction
  double horizon() const { return horizon_; }
  double maxJump() const { return maxJump_; }
  int size() const { return static_cast<int>(x_.size()); }

 private:
  void discretize(double dt) noexcept {
    const double T = horizon_;
    Eigen::Matrix4d M = Eigen::Matrix4d::Zero();  // [A B; 0 0] dt
    M(0, 1) = 1.0;
    M(1, 2) = 1.0;
    M(2, 0) = -60.0 / (T * T * T);
    M(2, 1) = -36.0 / (T * T);
    M(2, 2) = -9.0 / T;
    M(2, 3) = 60.0 / (T * T * T);
    const Eigen::Matrix4d E = detail::expSmall<4>(M * dt);
    phi_ = E.topLeftCorner<3, 3>();
    gamma_ = E.topRightCorner<3, 1>();
    dt_ = dt;
  }

  double horizon_, maxJump_;
  Eigen::VectorXd x_, v_, a_, input_, output_, lower_, upper_;
  Eigen::Matrix3d phi_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d gamma_ = Eigen::Vector3d::Zero();
  double dt_ = -1.0;
  bool started_ = false;
  int spikes_ = 0;
  long totalSpikes_ = 0;
};

}  // namespace retarget
