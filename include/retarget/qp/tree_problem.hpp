#pragma once
// The retargeting step's QP when every constraint is a bound, stated on the kinematic tree
// instead of as a dense H (design.md §3: "exploit the tree"):
//
//   minimise  Σ_b (½ W_b ‖ω_b‖² − Y_bᵀ ω_b)  +  Σ_i (½ d_i x_i² + c_i x_i)
//   subject to  lower ≤ x ≤ upper,
//   where  ω_b = ω_parent(b) + a_b x_column(b),   ω_root = (x_r, x_r+1, x_r+2) or 0.
//
// ω_b is body b's angular velocity, a_b the world axis of the joint that moves it (its column of
// the angular Jacobian, scaled by a mimic multiplier), W_b ≥ 0 and Y_b the summed weights and
// weighted velocity targets of the links on body b, d > 0 a regulariser per variable and c a
// linear term. A body without a column (a prismatic joint: no angular part) turns with its
// parent; a variable that is neither a column nor the root's is coupled to nothing.
//
// It is the dense QP of problem.hpp with H = diag(d) + Σ_b W_b J_bᵀ J_b and g = c − Σ_b J_bᵀ Y_b
// (J_b: body b's angular Jacobian), which toDense() forms; TreeActiveSet solves it in O(bodies)
// per working set, where a dense Cholesky costs O(n³).

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/qp/problem.hpp"

namespace retarget {

struct TreeQpProblem {
  // Structure (fixed at set-up).
  std::vector<int> parent;  // per body; −1 for body 0 (the root) only, parent[b] < b otherwise
  std::vector<int> column;  // per body: the variable that turns its joint, or −1
  int rootColumn = -1;  // the first of the root's three angular velocities, or −1: ω_root = 0
  // Values (may change every solve).
  std::vector<Eigen::Vector3d> axis;  // a_b, per body (read where column[b] ≥ 0)
  Eigen::VectorXd weight;             // W_b ≥ 0, per body
  Eigen::Matrix3Xd target;            // Y_b, one column per body
  Eigen::VectorXd diagonal;           // d_i > 0, per variable
  Eigen::VectorXd linear;             // c_i, per variable
  Eigen::VectorXd lower, upper;       // bounds, per variable (±∞ allowed)

  TreeQpProblem() = default;
  TreeQpProblem(int bodies, int variables) { resize(bodies, variables); }

  /// Sizes every member (allocates): a chain of bodies with no columns, W = 0, Y = 0, d = 1,
  /// c = 0, unbounded.
  void resize(int bodies, int variables) {
    const double inf = std::numeric_limits<double>::infinity();
    parent.resize(static_cast<std::size_t>(bodies));
    for (int b = 0; b < bodies; ++b) parent[static_cast<std::size_t>(b)] = b - 1;
    column.assign(static_cast<std::size_t>(bodies), -1);
    rootColumn = -1;
    axis.assign(static_cast<std::size_t>(bodies), Eigen::Vector3d::Zero());
    weight.setZero(bodies);
    target.setZero(3, bodies);
    diagonal.setOnes(variables);
    linear.setZero(variables);
    lower.setConstant(variables, -inf);
    upper.setConstant(variables, inf);
  }

  int bodies() const { return static_cast<int>(parent.size()); }
  int variables() const { return static_cast<int>(diagonal.size()); }

  /// Empty when the structure is a valid tree, else what is wrong with it: sizes that disagree,
  /// a parent that does not precede its child, a column out of range or used twice.
  std::string structureError() const {
    const int nb = bodies(), n = variables();
    if (nb < 1) return "the tree has no bodies";
    if (static_cast<int>(column.size()) != nb || static_cast<int>(axis.size()) != nb ||
        weight.size() != nb || target.cols() != nb)
      return "parent, column, axis, weight and target must have one entry per body";
    if (linear.size() != n || lower.size() != n || upper.size() != n)
      return "diagonal, linear, lower and upper must have one entry per variable";
    if (parent[0] != -1) return "body 0 is the root: its parent must be -1";
    std::vector<char> used(static_cast<std::size_t>(n), 0);
    const auto take = [&](int i, const std::string& what) -> std::string {
      if (i < 0 || i >= n)
        return what + " is variable " + std::to_string(i) + ", not one of the " +
               std::to_string(n) + " variables";
      if (used[static_cast<std::size_t>(i)]) return what + " reuses variable " + std::to_string(i);
      used[static_cast<std::size_t>(i)] = 1;
      return {};
    };
    if (rootColumn >= 0)
      for (int k = 0; k < 3; ++k)
        if (std::string e = take(rootColumn + k, "the root's angular velocity"); !e.empty())
          return e;
    if (column[0] >= 0) return "body 0 (the root) has no joint: its column must be -1";
    for (int b = 1; b < nb; ++b) {
      const int p = parent[static_cast<std::size_t>(b)];
      if (p < 0 || p >= b)
        return "body " + std::to_string(b) + " has parent " + std::to_string(p) +
               ": parents must precede their children";
      const int c = column[static_cast<std::size_t>(b)];
      if (c >= 0)
        if (std::string e = take(c, "body " + std::to_string(b) + "'s joint"); !e.empty()) return e;
    }
    return {};
  }

  /// The same QP in the dense form of problem.hpp (for tests and dense solvers).
  QpProblem toDense() const {
    if (const std::string e = structureError(); !e.empty()) throw Error("TreeQpProblem: " + e);
    const int nb = bodies(), n = variables();
    QpProblem dense(n, 0, 0);
    dense.H = diagonal.asDiagonal();
    dense.g = linear;
    dense.lower = lower;
    dense.upper = upper;
    Eigen::MatrixXd J(3, n);
    for (int b = 0; b < nb; ++b) {
      J.setZero();
      if (rootColumn >= 0) J.middleCols<3>(rootColumn).setIdentity();
      for (int a = b; a > 0; a = parent[static_cast<std::size_t>(a)])
        if (const int c = column[static_cast<std::size_t>(a)]; c >= 0)
          J.col(c) += axis[static_cast<std::size_t>(a)];
      dense.H.noalias() += weight[b] * J.transpose() * J;
      dense.g.noalias() -= J.transpose() * target.col(b);
    }
    return dense;
  }
};

}  // namespace retarget
