#pragma once
// Smooth random robot motions and the "human" frames they produce when the robot is its own
// human (every moving link a segment, H_R_R = I): the ground truth of the self-retargeting
// tests. Orientations come from forward kinematics; angular velocities from central
// differences on SO(3) (step 1e-6 s, error ~1e-10 rad/s), independent of the Jacobians the
// retargeter uses.

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/lie/random.hpp"
#include "retarget/retargeting/human_frame.hpp"
#include "retarget/retargeting/link_map.hpp"

namespace retarget::test {

/// s_i(t) = c_i + a_i Σ_k sin(2π f_k t + φ_k) / 3, inside the limits with a margin, and slow
/// enough for the velocity limits; the floating base turns and moves the same way. Prismatic
/// joints stay put: a link's orientation does not see them, so no orientation map can.
class SmoothMotion {
 public:
  SmoothMotion(const Model& model, std::uint64_t seed, double maxSpeed = 1.5) : model_(&model) {
    std::mt19937_64 rng(seed);
    const int n = model.variableCount();
    center_.resize(n);
    amplitude_.resize(n);
    for (int i = 0; i < n; ++i) {
      const Variable& v = model.variable(i);
      const double lo = std::isfinite(v.limits.lower) ? v.limits.lower : -kPi;
      const double hi = std::isfinite(v.limits.upper) ? v.limits.upper : kPi;
      const double range = std::max(hi - lo, 0.0);
      center_[i] = 0.5 * (lo + hi) + uniformIn(rng, -0.15, 0.15) * range;
      const double margin = std::min(center_[i] - lo, hi - center_[i]);
      double a = std::min({0.8 * margin, 1.0, maxSpeed / (2 * kPi * kMaxFrequency)});
      if (std::isfinite(v.limits.velocity))
        a = std::min(a, 0.5 * v.limits.velocity / (2 * kPi * kMaxFrequency));
      amplitude_[i] = v.type == JointType::Prismatic ? 0.0 : std::max(a, 0.0);
    }
    for (int k = 0; k < 3 * (n + 6); ++k) {
      frequency_.push_back(uniformIn(rng, 0.1, kMaxFrequency));
      phase_.push_back(uniformIn(rng, 0.0, 2 * kPi));
    }
  }

  Eigen::VectorXd joints(double t) const {
    Eigen::VectorXd s(center_.size());
    for (int i = 0; i < s.size(); ++i) s[i] = center_[i] + amplitude_[i] * wave(i, t);
    return s;
  }

  Pose base(double t) const {
    if (!model_->floatingBase()) return {};
    const int n = static_cast<int>(center_.size());
    Vector3 rotation, position;
    for (int k = 0; k < 3; ++k) {
      rotation[k] = 0.6 * wave(n + k, t);
      position[k] = 0.3 * wave(n + 3 + k, t);
    }
    return {exp(rotation), position + Vector3(0, 0, 1)};
  }

 private:
  static constexpr double kMaxFrequency = 0.5;  // Hz
  double wave(int i, double t) const {
    double w = 0;
    for (int k = 0; k < 3; ++k)
      w += std::sin(2 * kPi * frequency_[3 * i + k] * t + phase_[3 * i + k]);
    return w / 3;
  }

  const Model* model_;
  Eigen::VectorXd center_, amplitude_;
  std::vector<double> frequency_, phase_;
};

/// Every body of the model (the root included when the base floats) as a segment named after
/// its link, mapped onto that link with H_R_R = I.
inline LinkMap selfMap(const Model& model) {
  LinkMap map;
  for (int b = model.floatingBase() ? 0 : 1; b < model.bodyCount(); ++b)
    map.add(model.body(b).name, model.body(b).name);
  return map;
}

/// The frame the robot itself produces at time t, laid out as selfMap's segments.
inline HumanFrame selfFrame(const Model& model, const SmoothMotion& motion, const LinkMap& map,
                            double t) {
  Data now(model), before(model), after(model);
  const double h = 1e-6;
  forwardKinematics(model, now, motion.base(t), motion.joints(t));
  forwardKinematics(model, before, motion.base(t - h), motion.joints(t - h));
  forwardKinematics(model, after, motion.base(t + h), motion.joints(t + h));
  HumanFrame frame(static_cast<int>(map.segments.size()));
  frame.time = t;
  for (const MappedLink& link : map.links) {
    const Frame& f = model.frame(model.frameIndex(link.robotLink));
    const Matrix3 R = now.oMb[f.body].R * f.body_M_frame.R;
    const Matrix3 Rb = before.oMb[f.body].R * f.body_M_frame.R;
    const Matrix3 Ra = after.oMb[f.body].R * f.body_M_frame.R;
    frame.orientations[link.segment] = Quaternion(R);
    frame.angularVelocities[link.segment] = log(Ra * Rb.transpose()) / (2 * h);
    frame.positions[link.segment] = now.oMb[f.body].act(f.body_M_frame.p);
  }
  return frame;
}

}  // namespace retarget::test
