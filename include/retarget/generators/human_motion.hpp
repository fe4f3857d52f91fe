#pragma once
// A procedural human motion on the project's own human model (generators/human.hpp), so that
// the demo, the examples and the benchmarks have a person to retarget with nothing else
// installed: standing, the pelvis swaying in heading, the torso twisting, the head looking
// around, the right arm raised sideways and waving, the left arm swinging, the knees bending.
// Every joint stays inside the model's range of motion. Frames carry the 23 MVN segments
// (mvnSegmentNames() order) with world orientations, angular velocities (exact, from the
// joint rates through the angular Jacobian) and positions.

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "retarget/generators/human.hpp"
#include "retarget/io/motion.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/kinematics/jacobian.hpp"
#include "retarget/model/build_model.hpp"
#include "retarget/retargeting/human_frame.hpp"

namespace retarget {

class ProceduralHumanMotion {
 public:
  explicit ProceduralHumanMotion(const HumanParameters& parameters = {})
      : model_(buildModel(humanDescription(parameters), Base::Floating)),
        data_(model_),
        height_(parameters.height) {
    for (const std::string& name : mvnSegmentNames()) frames_.push_back(model_.frameIndex(name));
    // Each animated joint: s = fraction(t) × (the limit on the side named).
    auto add = [&](const std::string& joint, bool upperSide, double bias, double swing,
                   double hertz, double phase) {
      const int v = model_.variableIndex(joint);
      const JointLimits& l = model_.variable(v).limits;
      moves_.push_back({v, upperSide ? l.upper : l.lower, bias, swing, 2 * kPi * hertz, phase});
    };
    add("jT9T8_rotz", true, 0.0, 0.5, 0.25, 0.0);             // torso twist
    add("jL5S1_roty", true, 0.1, 0.1, 0.3, 1.0);              // slight bow
    add("jC1Head_rotz", true, 0.0, 0.6, 0.15, 0.5);           // look around
    add("jRightShoulder_rotx", false, 0.3, 0.2, 0.2, -1.57);  // raise the right arm sideways
    add("jRightElbow_roty", false, 0.45, 0.25, 1.1, 0.0);     // and wave
    add("jRightWrist_rotx", true, 0.0, 0.4, 1.1, 0.7);
    add("jLeftShoulder_roty", false, 0.0, 0.3, 0.4, 0.0);  // swing the left arm
    add("jLeftElbow_roty", false, 0.3, 0.15, 0.4, 0.8);
    for (const std::string side : {"Right", "Left"}) {  // bend the knees
      add("j" + side + "Hip_roty", false, 0.2, 0.2, 0.25, 3.14);
      add("j" + side + "Knee_roty", true, 0.2, 0.2, 0.25, 3.14);
      add("j" + side + "Ankle_roty", false, 0.2, 0.2, 0.25, 3.14);
    }
  }

  const Model& model() const { return model_; }
  int segmentCount() const { return static_cast<int>(frames_.size()); }

  /// Joint coordinates and their rates at time t.
  void joints(double t, Eigen::VectorXd& s, Eigen::VectorXd& rate) const {
    s.setZero(model_.variableCount());
    rate.setZero(model_.variableCount());
    for (const Move& m : moves_) {
      const double wave = std::sin(m.omega * t + m.phase);
      s[m.variable] = m.limit * (m.bias + m.swing * wave);
      rate[m.variable] = m.limit * m.swing * m.omega * std::cos(m.omega * t + m.phase);
    }
  }

  /// Pelvis pose: heading sways ±0.3 rad at 0.1 Hz; height dips with the knees.
  Pose pelvis(double t) const {
    const double heading = 0.3 * std::sin(2 * kPi * 0.1 * t);
    const double dip = 0.02 * height_ * (1 + std::sin(2 * kPi * 0.25 * t + 3.14 - kPi / 2));
    return {axisAngle(Vector3::UnitZ(), heading), Vector3(0, 0, 0.53 * height_ - dip)};
  }

  /// The frame at time t (allocates on first use of `out` only).
  void frame(double t, HumanFrame& out) {
    Eigen::VectorXd s, rate;
    joints(t, s, rate);
    Eigen::VectorXd nu = Eigen::VectorXd::Zero(model_.nv());
    nu[5] = 0.3 * 2 * kPi * 0.1 * std::cos(2 * kPi * 0.1 * t);  // ω_B about z
    nu.tail(model_.variableCount()) = rate;
    sample(t, pelvis(t), s, nu, out);
  }

  /// The calibration pose (MVN's N-pose): standing still, arms along the body, facing +x, every
  /// segment frame parallel to the world — the zero posture of the model.
  HumanFrame calibrationFrame() {
    HumanFrame out;
    sample(0.0, Pose{Matrix3::Identity(), Vector3(0, 0, 0.53 * height_)},
           Eigen::VectorXd::Zero(model_.variableCount()), Eigen::VectorXd::Zero(model_.nv()), out);
    return out;
  }

  HumanFrame frame(double t) {
    HumanFrame out;
    frame(t, out);
    return out;
  }

  /// A recording of `seconds` at `rate` Hz, with the N-pose as calibration frame "npose".
  Motion record(double seconds, double rate) {
    Motion m;
    m.source = "<procedural human>";
    m.format = "procedural";
    m.frameRate = rate;
    m.segments = mvnSegmentNames();
    m.calibrationFrames.emplace_back("npose", calibrationFrame());
    const int frames = static_cast<int>(seconds * rate) + 1;
    for (int k = 0; k < frames; ++k) m.frames.push_back(frame(k / rate));
    return m;
  }

 private:
  void sample(double t, const Pose& base, const Eigen::VectorXd& s, const Eigen::VectorXd& nu,
              HumanFrame& out) {
    forwardKinematics(model_, data_, base, s);
    const int n = segmentCount();
    out.time = t;
    out.orientations.resize(static_cast<std::size_t>(n));
    out.angularVelocities.resize(static_cast<std::size_t>(n));
    out.positions.resize(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      const Pose& oMf = updateFramePlacement(model_, data_, frames_[i]);
      out.orientations[i] = Quaternion(oMf.R);
      Vector3 omega = Vector3::Zero();
      visitAngularSupport(model_, data_, model_.frame(frames_[i]).body,
                          [&](int column, const Vector3& axis) { omega += axis * nu[column]; });
      out.angularVelocities[i] = omega;
      out.positions[i] = oMf.p;
    }
  }

  struct Move {
    int variable;
    double limit, bias, swing, omega, phase;
  };
  Model model_;
  Data data_;
  double height_;
  std::vector<int> frames_;
  std::vector<Move> moves_;
};

}  // namespace retarget
