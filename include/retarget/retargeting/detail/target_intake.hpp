#pragma once
// Target intake of the Retargeter: the link map resolved against the model, and each tick's
// human data turned into the targets of the mapped links' bodies (orientation R*, angular
// velocity ω*), with the world turn, the fixed base's turning taken out, the heading alignment
// and the angular-velocity cap. Set-up throws; the tick (setTarget, setTargets) is noexcept
// and allocates nothing.

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/lie/so3.hpp"
#include "retarget/model/model.hpp"
#include "retarget/retargeting/human_frame.hpp"
#include "retarget/retargeting/link_map.hpp"
#include "retarget/retargeting/options.hpp"
#include "retarget/retargeting/status.hpp"

namespace retarget::detail {

/// A mapped link resolved against the model.
struct ResolvedLink {
  int frame = 0, body = 0, segment = 0;
  Matrix3 body_R_frame;
  // H_R_R · body_R_frameᵀ: human segment → the robot link's body, so that every tick compares
  // body orientations (the angle and the world-frame error are the same as the link's) and
  // saves a 3 × 3 product per link.
  Quaternion H_q_B;
  double weight = 1.0, gain = kDeadbeatGain;
  int depth = 0;  // number of mapped links on bodies strictly above this link's body
};

class TargetIntake {
 public:
  /// Resolves `map` against `model`; throws naming `where` and the entry at fault.
  void setUp(const Model& model, const LinkMap& map, const std::string& where) {
    floatingBase_ = model.floatingBase();
    headingLink_ = map.headingLink;
    turnSegment_ = map.turnSegment;
    turnReferenceYaw_ = map.turnReferenceYaw;
    if (map.links.empty()) throw Error(where + ": the link map has no links");
    const int segments = static_cast<int>(map.segments.size());
    for (std::size_t i = 0; i < map.links.size(); ++i) {
      const MappedLink& m = map.links[i];
      const std::string entry =
          where + ": link map entry " + std::to_string(i) + " (robot link '" + m.robotLink + "')";
      const int frame = model.findFrame(m.robotLink);
      if (frame < 0) throw Error(entry + ": the robot has no such link");
      if (m.segment < 0 || m.segment >= segments)
        throw Error(entry + ": segment index " + std::to_string(m.segment) + " is not one of the " +
                    std::to_string(segments) + " segments of the map");
      if (!isRotation(m.H_R_R)) throw Error(entry + ": H_R_R is not a rotation matrix");
      if (!(m.weight >= 0.0) || !std::isfinite(m.weight))
        throw Error(entry + ": weight must be finite and ≥ 0");
      if (!(m.gain > 0.0)) throw Error(entry + ": gain must be > 0 (use kDeadbeatGain for 1/dt)");
      for (std::size_t j = 0; j < i; ++j)
        if (map.links[j].robotLink == m.robotLink)
          throw Error(entry + ": the link is already mapped by entry " + std::to_string(j));
      const Frame& f = model.frame(frame);
      names_.push_back("segment '" + map.segments[m.segment] + "' of robot link '" + m.robotLink +
                       "'");
      links_.push_back({frame, f.body, m.segment, f.body_M_frame.R,
                        (Quaternion(m.H_R_R).normalized() *
                         Quaternion(f.body_M_frame.R).normalized().conjugate())
                            .normalized(),
                        m.weight, m.gain});
    }
    std::vector<char> mapped(static_cast<std::size_t>(model.bodyCount()), 0);
    for (const ResolvedLink& l : links_) mapped[l.body] = 1;
    for (ResolvedLink& l : links_) {
      for (int b = model.body(l.body).parent; b >= 0; b = model.body(b).parent)
        l.depth += mapped[b];
      maxDepth_ = std::max(maxDepth_, l.depth);
    }
    if (!isRotation(map.robotWorld_R_humanWorld))
      throw Error(where + ": the link map's robotWorld_R_humanWorld is not a rotation matrix");
    world_R_human_ = orthonormalize(map.robotWorld_R_humanWorld);
    setLeft(world_R_human_);
    if (map.headingLink < -1 || map.headingLink >= linkCount())
      throw Error(where + ": headingLink " + std::to_string(map.headingLink) +
                  " is not a link map entry");
    const std::size_t n = links_.size();
    rawR_.assign(n, Matrix3::Identity());
    targetR_ = rawR_;
    omegaRaw_.assign(n, Vector3::Zero());
    omegaStar_ = omegaRaw_;
    valid_.assign(n, 0);
    invalid_ = static_cast<int>(n);  // nothing set yet
  }

  /// See Retargeter::setTarget.
  Status setTarget(int link, const Matrix3& I_R_H, const Vector3& I_omega_H,
                   double maxAngularVelocity) noexcept {
    if (link < 0 || link >= linkCount()) return Status::InvalidTarget;
    const bool valid = I_omega_H.allFinite() && isRotation(I_R_H);
    return store(link, valid, valid ? Quaternion(I_R_H).normalized() : Quaternion::Identity(),
                 I_omega_H, maxAngularVelocity);
  }

  Status setTarget(int link, const Quaternion& I_q_H, const Vector3& I_omega_H,
                   double maxAngularVelocity) noexcept {
    if (link < 0 || link >= linkCount()) return Status::InvalidTarget;
    // The norm once, for the check (isUnitQuaternion's test) and the normalisation.
    const double norm = I_q_H.norm();
    const bool valid = std::isfinite(norm) &&
                       std::abs(norm - 1.0) <= kStreamedQuaternionTolerance &&
                       I_omega_H.allFinite();
    const Quaternion q = valid ? Quaternion(I_q_H.coeffs() * (1.0 / norm)) : Quaternion::Identity();
    return store(link, valid, q, I_omega_H, maxAngularVelocity);
  }

  /// See Retargeter::setTargets.
  Status setTargets(const HumanFrame& frame, const RetargeterOptions& options) noexcept {
    Status status = Status::Ok;
    const int segments = frame.segmentCount();
    const bool haveVelocities = !frame.angularVelocities.empty();
    updateTurn(frame);
    for (int i = 0; i < linkCount(); ++i) {
      const int seg = links_[i].segment;
      Status s = Status::InvalidTarget;
      if (seg < segments &&
          (!haveVelocities || seg < static_cast<int>(frame.angularVelocities.size())))
        s = setTarget(i, frame.orientations[seg],
                      haveVelocities ? frame.angularVelocities[seg] : Vector3::Zero().eval(),
                      options.maxAngularVelocity);
      else
        store(i, false, Quaternion::Identity(), Vector3::Zero(), options.maxAngularVelocity);
      if (s != Status::Ok) status = s;
    }
    const BasePositionTracking& bp = options.basePosition;
    if (bp.enabled) {
      if (bp.segment < static_cast<int>(frame.positions.size()) &&
          frame.positions[bp.segment].allFinite())
        setBasePositionTarget(bp.scale * (world_R_human_ * frame.positions[bp.segment]) + bp.offset,
                              Vector3::Zero());
      else
        status = Status::InvalidTarget;
    }
    return status;
  }

  void setBasePositionTarget(const Vector3& position, const Vector3& velocity) noexcept {
    if (!position.allFinite() || !velocity.allFinite()) return;
    basePositionTarget_ = position;
    baseVelocityTarget_ = velocity;
    haveBasePositionTarget_ = true;
  }
  void moveBasePositionTarget(const Vector3& by) noexcept { basePositionTarget_ += by; }
  void setBaseVelocityTarget(const Vector3& velocity) noexcept { baseVelocityTarget_ = velocity; }

  /// The targets held still: every ω* zero (initialisation).
  void clearAngularVelocities() noexcept {
    for (Vector3& w : omegaStar_) w.setZero();
  }

  /// Fixed base: the heading rotation applied to every target from now on.
  void setHeading(const Matrix3& heading) noexcept {
    heading_ = heading;
    headingIsIdentity_ = false;
    for (std::size_t i = 0; i < links_.size(); ++i) {
      targetR_[i] = heading_ * rawR_[i];
      omegaStar_[i] = heading_ * omegaRaw_[i];
    }
  }

  /// The link whose target gives the heading: the map's, or the one on the root body; −1: none.
  int headingLink() const {
    if (headingLink_ >= 0) return headingLink_;
    for (int i = 0; i < linkCount(); ++i)
      if (links_[i].body == 0) return i;
    return -1;
  }

  std::string firstInvalidTarget() const {
    for (int i = 0; i < linkCount(); ++i)
      if (!valid_[i]) return names_[i];
    return "base position segment";
  }

  int linkCount() const { return static_cast<int>(links_.size()); }
  const ResolvedLink& link(int i) const { return links_[static_cast<std::size_t>(i)]; }
  ResolvedLink& link(int i) { return links_[static_cast<std::size_t>(i)]; }
  int maxDepth() const { return maxDepth_; }
  bool allValid() const { return invalid_ == 0; }
  /// Of the link's body: heading · (world turn · I_R_H · H_R_B), and before the heading.
  const Matrix3& target(int i) const { return targetR_[static_cast<std::size_t>(i)]; }
  const Matrix3& unalignedTarget(int i) const { return rawR_[static_cast<std::size_t>(i)]; }
  const Vector3& angularVelocity(int i) const { return omegaStar_[static_cast<std::size_t>(i)]; }
  const Matrix3& heading() const { return heading_; }
  bool haveBasePositionTarget() const { return haveBasePositionTarget_; }
  const Vector3& basePositionTarget() const { return basePositionTarget_; }
  const Vector3& baseVelocityTarget() const { return baseVelocityTarget_; }

 private:
  Status store(int link, bool valid, const Quaternion& I_q_H, const Vector3& I_omega_H,
               double maxSpeed) noexcept {
    const std::size_t i = static_cast<std::size_t>(link);
    if (valid != static_cast<bool>(valid_[i])) invalid_ += valid ? -1 : 1;
    valid_[i] = valid;
    if (!valid) return Status::InvalidTarget;
    // I_R*_R = I_R_H · H_R_R, with the human's world turned into the robot's; ω* = I_ω_H (a
    // constant right factor keeps world ω), turned the same way.
    // A fixed base also takes the person's turning out (LinkMap::turnSegment). left_ folds
    // turn · world_R_human (one product per frame, not per link). The three factors are
    // composed as quaternions (two products of 16 multiplications, one conversion), not matrices.
    // (left_ is the identity for a floating base fed from a z-up world, as Xsens MVN's is.)
    rawR_[i] = ((leftIsIdentity_ ? I_q_H : leftQ_ * I_q_H) * links_[i].H_q_B).toRotationMatrix();
    const double speed2 = I_omega_H.squaredNorm();
    const double scale = speed2 > maxSpeed * maxSpeed ? maxSpeed / std::sqrt(speed2) : 1.0;
    // turn · (W ω − ω_turn) = left ω − ω_turn: the turn is about z, which it keeps.
    omegaRaw_[i] = left_ * (scale * I_omega_H) - turnRate_;
    if (headingIsIdentity_) {
      targetR_[i] = rawR_[i];
      omegaStar_[i] = omegaRaw_[i];
    } else {
      targetR_[i] = heading_ * rawR_[i];
      omegaStar_[i] = heading_ * omegaRaw_[i];
    }
    return Status::Ok;
  }

  /// Fixed base with a turn segment: the yaw that holds that segment's heading at the reference,
  /// and the segment's rate of turning (both in the robot's world). Unchanged when the segment
  /// is missing, invalid or points straight up or down.
  void updateTurn(const HumanFrame& frame) noexcept {
    const int seg = turnSegment_;
    if (floatingBase_ || seg < 0 || seg >= frame.segmentCount()) return;
    const Quaternion& q = frame.orientations[seg];
    const double norm = q.norm();
    if (!std::isfinite(norm) || std::abs(norm - 1.0) > kStreamedQuaternionTolerance) return;
    const Vector3 x = world_R_human_ * (Quaternion(q.coeffs() / norm) * Vector3::UnitX());
    if (std::hypot(x.x(), x.y()) < 1e-3) return;
    const Matrix3 turn = axisAngle(Vector3::UnitZ(), turnReferenceYaw_ - std::atan2(x.y(), x.x()));
    setLeft(turn * world_R_human_);
    turnRate_.setZero();
    if (seg < static_cast<int>(frame.angularVelocities.size()) &&
        frame.angularVelocities[seg].allFinite())
      turnRate_.z() = (world_R_human_ * frame.angularVelocities[seg]).z();
  }

  /// left_ and its quaternion (what store() composes with), always set together.
  void setLeft(const Matrix3& left) noexcept {
    left_ = left;
    leftQ_ = Quaternion(left).normalized();
    leftIsIdentity_ = left == Matrix3::Identity();
  }

  bool floatingBase_ = true;
  int headingLink_ = -1, turnSegment_ = -1;  // the map's
  double turnReferenceYaw_ = 0.0;
  std::vector<std::string> names_;  // per link, for error messages
  std::vector<ResolvedLink> links_;
  int maxDepth_ = 0;
  Matrix3 heading_ = Matrix3::Identity();
  bool headingIsIdentity_ = true;
  Matrix3 world_R_human_ = Matrix3::Identity();  // LinkMap::robotWorld_R_humanWorld
  Matrix3 left_ =
      Matrix3::Identity();  // fixed base: the person's turning, undone, · world_R_human_
  Quaternion leftQ_ = Quaternion::Identity();  // left_
  bool leftIsIdentity_ = true;                 // left_ == I exactly: no product
  Vector3 turnRate_ = Vector3::Zero();
  std::vector<Matrix3> rawR_, targetR_;  // of the links' bodies: I_R_H · H_R_B; heading_ · that
  std::vector<Vector3> omegaRaw_, omegaStar_;
  std::vector<char> valid_;
  int invalid_ = 0;
  Vector3 basePositionTarget_ = Vector3::Zero(), baseVelocityTarget_ = Vector3::Zero();
  bool haveBasePositionTarget_ = false;
};

}  // namespace retarget::detail
