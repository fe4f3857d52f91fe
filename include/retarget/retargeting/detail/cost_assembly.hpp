#pragma once
// Cost assembly of the Retargeter: the least-squares cost Σ w_i ‖J_i ν − y_i‖² + ‖Λ ν‖² of one
// step, with y_i = K_i E_i + c ω*_i, either as the dense QP's H and g or per body for the tree
// solver (qp/tree_problem.hpp). Uses the tree's structure (docs/design.md, "The step"): the
// angular Jacobian column of joint a is its world axis a_a for every link below it, so
//   H_ab = W_b (a_a · a_b)  for a an ancestor of b (or a = b),   g_a = −a_a · Y_a,
// where W_b and Y_b sum w_i and w_i y_i over the mapped links in the subtree of body b. One
// backward pass builds W and Y; H then costs one dot product per (joint, ancestor) pair,
// instead of one per pair of columns of every link. noexcept and allocation-free after setUp.

#include <Eigen/Core>
#include <algorithm>
#include <limits>
#include <vector>

#include "retarget/lie/rotation_error.hpp"
#include "retarget/model/data.hpp"
#include "retarget/model/model.hpp"
#include "retarget/qp/tree_problem.hpp"
#include "retarget/retargeting/detail/target_intake.hpp"
#include "retarget/retargeting/options.hpp"

namespace retarget::detail {

/// How a step weighs its errors: the public step uses every link, the full errors and the
/// options' feed-forward; initialisation and settling pass their own (no state left behind).
struct StepShaping {
  double feedForward = 1.0;  // c scale on ω*
  // rad: each link's error capped at this norm (a trust region while initialising)
  double errorCap = std::numeric_limits<double>::infinity();
  int maxDepth = std::numeric_limits<int>::max();  // links with more mapped ancestors left out
};

/// What one step's cost reads: the posture's kinematics, the targets, the options.
struct CostInputs {
  const Model& model;
  const Data& data;
  const TargetIntake& targets;
  const RetargeterOptions& options;
  const Pose& base;
  double dt;
  const StepShaping& shaping;
};

template <RotationError ErrorMap>
class CostAssembly {
 public:
  void setUp(const Model& model) {
    subtreeWeight_.setZero(model.bodyCount());
    subtreeTarget_.setZero(3, model.bodyCount());
    // The (joint, ancestor joint) pairs of build(), flattened once: a walk up the parent links
    // per joint and tick was a chain of dependent loads.
    for (int b = 1; b < model.bodyCount(); ++b) {
      const Body& body = model.body(b);
      if (body.type == JointType::Prismatic) continue;
      CostJoint joint{b, model.column(body.variable), static_cast<int>(ancestors_.size()), 0};
      for (int a = body.parent; a > 0; a = model.body(a).parent)
        if (model.body(a).type != JointType::Prismatic)
          ancestors_.push_back({a, model.column(model.body(a).variable)});
      joint.ancestorsEnd = static_cast<int>(ancestors_.size());
      joints_.push_back(joint);
    }
    // What build() may skip: clearing H (no column shared by two joints) and scaling the axes
    // (every multiplier 1); mimic joints do both.
    std::vector<char> taken(static_cast<std::size_t>(model.nv()), 0);
    writesOnce_ = unitMultipliers_ = true;
    for (const CostJoint& joint : joints_) {
      char& t = taken[static_cast<std::size_t>(joint.column)];
      if (t) writesOnce_ = false;
      t = 1;
      if (model.body(joint.body).multiplier != 1.0) unitMultipliers_ = false;
    }
    scaledAxis_.assign(static_cast<std::size_t>(model.bodyCount()), Vector3::Zero());
  }

  /// No two revolute joints share a column (no mimic joints): the tree solver applies.
  bool columnsDistinct() const { return writesOnce_; }

  /// H = Σ w Jᵀ J + Λ², g = −Σ w Jᵀ y, on H and g sized nv.
  void buildDense(const CostInputs& in, Eigen::MatrixXd& H, Eigen::VectorXd& g) noexcept {
    const Model& model = in.model;
    // Without a column shared by two joints (mimic), every entry of H's pattern is written once
    // below and the rest stays zero from set-up: no clearing of all n² entries each tick.
    if (!writesOnce_) H.setZero();
    g.setZero();
    addLinkTargets(in, subtreeWeight_, subtreeTarget_);
    for (int b = model.bodyCount() - 1; b > 0; --b) {
      const int parent = model.body(b).parent;
      subtreeWeight_[parent] += subtreeWeight_[b];
      subtreeTarget_.col(parent) += subtreeTarget_.col(b);
    }
    // The joints' axes, scaled by their mimic multipliers where any differs from 1.
    if (!unitMultipliers_)
      for (const CostJoint& joint : joints_)
        scaledAxis_[joint.body] = model.body(joint.body).multiplier * in.data.axis[joint.body];
    const std::vector<Vector3>& axes = unitMultipliers_ ? in.data.axis : scaledAxis_;
    const int base = model.baseDofs();
    H.diagonal().head(base).setConstant(in.options.baseRegularization);
    H.diagonal().tail(model.variableCount()).setConstant(in.options.regularization);
    if (writesOnce_)
      addJointCost</*assign=*/true>(model.floatingBase(), axes, H, g);
    else
      addJointCost</*assign=*/false>(model.floatingBase(), axes, H, g);
    if (model.floatingBase())
      for (int k = 0; k < 3; ++k) {
        H(3 + k, 3 + k) += subtreeWeight_[0];
        g[3 + k] -= subtreeTarget_(k, 0);
      }
    const BasePositionTracking& bp = in.options.basePosition;
    if (bp.enabled && in.targets.haveBasePositionTarget()) {
      const Vector3 y = baseVelocityAsked(in);
      for (int k = 0; k < 3; ++k) {
        H(k, k) += bp.weight;
        g[k] -= bp.weight * y[k];
      }
    }
  }

  /// The same cost stated per body, for the tree solver (tree_problem.hpp).
  void buildTree(const CostInputs& in, TreeQpProblem& tree) noexcept {
    const Model& model = in.model;
    addLinkTargets(in, tree.weight, tree.target);
    for (const CostJoint& joint : joints_) {
      const int b = joint.body;
      tree.axis[b] =
          unitMultipliers_ ? in.data.axis[b] : model.body(b).multiplier * in.data.axis[b];
    }
    if (!model.floatingBase()) return;
    const BasePositionTracking& bp = in.options.basePosition;
    for (int k = 0; k < 3; ++k) {
      tree.diagonal[k] = in.options.baseRegularization;
      tree.linear[k] = 0.0;
    }
    if (bp.enabled && in.targets.haveBasePositionTarget()) {
      const Vector3 y = baseVelocityAsked(in);
      for (int k = 0; k < 3; ++k) {
        tree.diagonal[k] += bp.weight;
        tree.linear[k] = -bp.weight * y[k];
      }
    }
  }

  /// 1 − K dt, the feed-forward's share with end-of-step targets: exactly 0 at the deadbeat cap
  /// K = 1/dt, where (1/dt)·dt may round to 1 − ε and leave ε ω* in y; with a huge dt that ε,
  /// integrated over dt, would be a huge rotation of the base.
  static double feedForwardShare(double K, double maxGain, double dt) noexcept {
    return K >= maxGain ? 0.0 : 1.0 - K * dt;
  }

 private:
  struct CostJoint {  // a revolute joint's body and column, and its range in ancestors_
    int body, column, ancestorsBegin, ancestorsEnd;
  };
  struct CostAncestor {  // a revolute joint above it
    int body, column;
  };

  /// y of the base position term, the velocity it asks of the base's translation (ṗ_B = v_B,
  /// world-aligned, the first three columns of ν): K (p* − p) + c ṗ*, as a link's y.
  static Vector3 baseVelocityAsked(const CostInputs& in) noexcept {
    const double maxGain = 1.0 / in.dt;
    const double K = std::min(in.options.basePosition.gain, maxGain);
    const bool end = in.options.timing == TargetTiming::EndOfStep;
    const double c = in.shaping.feedForward * (end ? feedForwardShare(K, maxGain, in.dt) : 1.0);
    return K * (in.targets.basePositionTarget() - in.base.p) + c * in.targets.baseVelocityTarget();
  }

  /// W_b = Σ w_i and Y_b = Σ w_i y_i, y_i = K_i E_i + c ω*_i, over the links on each body b
  /// (the velocity each link asks of its body). Flattened: left to itself, GCC inlined the error
  /// map here but called its 3×3 product out of line, once per link, and the step ran 8–13 %
  /// slower than with the product inlined (CHANGELOG.md, 2026-12-17).
  [[gnu::flatten]] static void addLinkTargets(const CostInputs& in, Eigen::VectorXd& W,
                                              Eigen::Matrix3Xd& Y) noexcept {
    W.setZero();
    Y.setZero();
    const double maxGain = 1.0 / in.dt;
    const bool end = in.options.timing == TargetTiming::EndOfStep;
    const StepShaping& shaping = in.shaping;
    for (int i = 0; i < in.targets.linkCount(); ++i) {
      const ResolvedLink& link = in.targets.link(i);
      if (link.weight == 0.0 || link.depth > shaping.maxDepth) continue;
      Vector3 E = ErrorMap::error(in.targets.target(i), in.data.oMb[link.body].R);
      if (shaping.errorCap < std::numeric_limits<double>::infinity()) {  // initialisation only
        const double norm = E.norm();
        if (norm > shaping.errorCap) E *= shaping.errorCap / norm;
      }
      const double K = std::min(link.gain, maxGain);
      const double c = shaping.feedForward * (end ? feedForwardShare(K, maxGain, in.dt) : 1.0);
      W[link.body] += link.weight;
      Y.col(link.body) += link.weight * (K * E + c * in.targets.angularVelocity(i));
    }
  }

  /// The joints' part of build(), on H with its diagonal set. `assign`: each off-diagonal
  /// entry is written once (writesOnce_), so it is set, not added to, including a zero for a
  /// joint with no weighted link below it (W = 0).
  template <bool assign>
  void addJointCost(bool floating, const std::vector<Vector3>& axes, Eigen::MatrixXd& H,
                    Eigen::VectorXd& g) noexcept {
    const auto put = [](double& entry, double value) {
      if constexpr (assign)
        entry = value;
      else
        entry += value;
    };
    for (const CostJoint& joint : joints_) {
      const int b = joint.body;
      const double W = subtreeWeight_[b];
      const int cb = joint.column;
      const Vector3& ab = axes[b];
      g[cb] -= ab.dot(subtreeTarget_.col(b));
      H(cb, cb) += W * ab.squaredNorm();
      for (int k = joint.ancestorsBegin; k < joint.ancestorsEnd; ++k) {
        const CostAncestor& ancestor = ancestors_[k];
        const double h = W * ab.dot(axes[ancestor.body]);
        put(H(ancestor.column, cb), h);
        put(H(cb, ancestor.column), h);
      }
      if (floating)  // the base's angular columns are e_k for every link
        for (int k = 0; k < 3; ++k) {
          put(H(3 + k, cb), W * ab[k]);
          put(H(cb, 3 + k), W * ab[k]);
        }
    }
  }

  std::vector<CostJoint> joints_;
  std::vector<CostAncestor> ancestors_;
  std::vector<Vector3> scaledAxis_;  // multiplier · world axis of each revolute joint's body
  bool writesOnce_ = true;           // no two revolute joints share a column
  bool unitMultipliers_ = true;      // every revolute joint's multiplier is 1: scaledAxis_ unused
  Eigen::VectorXd subtreeWeight_;    // W_b: Σ w_i over the mapped links below body b
  Eigen::Matrix3Xd subtreeTarget_;   // Y_b: Σ w_i y_i over the same links
};

}  // namespace retarget::detail
