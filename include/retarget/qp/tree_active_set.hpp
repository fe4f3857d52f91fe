#pragma once
// TreeActiveSet: an exact solver for TreeQpProblem (bounds only), O(bodies) per working set.
//
// The free subproblem — the bounds of the working set held as equalities — is solved by
// dynamic programming over the tree, leaves first, in the 3-D space of angular velocities, as
// Featherstone's articulated-body recursion eliminates joints: below body b, with the joints
// of its subtree at their optimum for a given ω_b, the cost is a quadratic ½ ω_bᵀ M_b ω_b −
// m_bᵀ ω_b. Eliminating b's joint (free, axis a, regulariser d, linear term c) gives
//   u = M_b a,  s = aᵀ u + d,  β = aᵀ m_b − c,  x = (β − uᵀ ω_parent) / s,
//   M_b − u uᵀ / s  and  m_b − u β / s   added to the parent's M and m,
// and a joint held at x̄ passes M_b on and m_b − x̄ u. The root solves its 3 × 3 system (or has
// ω = 0), and one pass down recovers every x and ω. That is the Cholesky factorisation of H in
// leaves-first order (no fill-in), done on 3 × 3 blocks without ever forming H: about 60 flops
// per body. The gradient H x + g comes from one pass up (r_b = Σ over b's subtree of W ω − Y).
//
// The bounds are handled by a primal active-set method (Nocedal & Wright, Algorithm 16.3): from
// a feasible x on a working set of fixed variables, solve the subproblem; if its optimum leaves
// the box, step to the first bound it crosses and fix that variable; else, if a fixed variable's
// multiplier has the wrong sign, free the worst one; else x is optimal. x stays feasible at every
// iteration, so even an iteration limit returns a point within the bounds. After such a change
// of one variable only the eliminations on the path from its body to the root are redone.
//
// Warm start: the previous solution's active bounds, and every bound the previous x is now past
// (bounds that move with the state, as joint limits stated as velocity bounds do), start the
// working set; on the retargeter's ticks it is usually the optimal one, so a solve is one
// subproblem and one gradient.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "retarget/qp/detail/warm_start.hpp"
#include "retarget/qp/problem.hpp"
#include "retarget/qp/tree_problem.hpp"

namespace retarget {

struct TreeActiveSetOptions {
  int maxIterations = 0;                // 0: 4 · n + 20 working-set changes
  double feasibilityTolerance = 1e-11;  // bound violation accepted, × (1 + |bound|)
  double dualTolerance = 1e-12;         // wrong-sign multiplier accepted, × the gradient's scale
  bool warmStart = true;
};

class TreeActiveSet {
 public:
  using Options = TreeActiveSetOptions;

  TreeActiveSet() = default;
  /// Sizes every buffer for problems with this structure (allocates; throws Error when the
  /// structure is not a tree).
  explicit TreeActiveSet(const TreeQpProblem& structure, Options options = {}) : options(options) {
    reserve(structure);
  }

  /// Takes the problem's structure and sizes every buffer (allocates). Throws Error naming what
  /// is wrong when the structure is not a tree.
  void reserve(const TreeQpProblem& structure) {
    if (const std::string e = structure.structureError(); !e.empty())
      throw Error("TreeActiveSet: " + e);
    adopt(structure);
  }

  /// Forgets the previous active set: the next solve starts cold.
  void resetWarmStart() { haveWarm_ = false; }

  /// Solves p, allocating nothing. A problem of another structure than reserved, or a solution
  /// of another size, is refused (QpStatus::InvalidProblem; the solution's x zeroed where its
  /// size allows): sizing is set-up work (reserve). The solution's multipliers follow problem.hpp.
  QpStatus solve(const TreeQpProblem& p, QpSolution& s) noexcept {
    const QpStatus status = solveImpl(p, s);
    s.status = status;
    s.iterations = iterations_;
    return status;
  }

  Options options;

 private:
  // What the pass down needs of a joint's elimination: u = M a, 1/s and β.
  struct Node {
    double u[3];
    double invS, beta;
  };

  /// The reserved structure, and every value array of its size: what solve() may rely on.
  bool sameStructure(const TreeQpProblem& p) const {
    return p.variables() == n_ && p.bodies() == nb_ && p.rootColumn == rootColumn_ &&
           p.parent == parent_ && p.column == column_ && static_cast<int>(p.axis.size()) == nb_ &&
           p.weight.size() == nb_ && p.target.cols() == nb_ && p.linear.size() == n_ &&
           p.lower.size() == n_ && p.upper.size() == n_;
  }

  void adopt(const TreeQpProblem& p) {
    n_ = p.variables();
    nb_ = p.bodies();
    parent_ = p.parent;
    column_ = p.column;
    rootColumn_ = p.rootColumn;
    std::vector<char> inTree(static_cast<std::size_t>(n_), 0);
    for (int b = 1; b < nb_; ++b)
      if (column_[b] >= 0) inTree[column_[b]] = 1;
    if (rootColumn_ >= 0)
      for (int k = 0; k < 3; ++k) inTree[rootColumn_ + k] = 1;
    decoupled_.clear();
    for (int i = 0; i < n_; ++i)
      if (!inTree[i]) decoupled_.push_back(i);
    node_.assign(static_cast<std::size_t>(nb_), Node{});
    accumulated_.setZero(9, nb_);
    contribution_.setZero(9, nb_);
    bodyOf_.assign(static_cast<std::size_t>(n_), -1);
    for (int b = 1; b < nb_; ++b)
      if (column_[b] >= 0) bodyOf_[column_[b]] = b;
    std::vector<int> height(static_cast<std::size_t>(nb_), 0), depth(height);
    for (int b = nb_ - 1; b > 0; --b)
      height[parent_[b]] = std::max(height[parent_[b]], height[b] + 1);
    for (int b = 1; b < nb_; ++b) depth[b] = depth[parent_[b]] + 1;
    upOrder_.clear();
    downOrder_.clear();
    for (int b = 1; b < nb_; ++b) upOrder_.push_back(b), downOrder_.push_back(b);
    std::stable_sort(upOrder_.begin(), upOrder_.end(),
                     [&](int a, int b) { return height[a] < height[b]; });
    std::stable_sort(downOrder_.begin(), downOrder_.end(),
                     [&](int a, int b) { return depth[a] < depth[b]; });
    omega_.assign(static_cast<std::size_t>(nb_), Eigen::Vector3d::Zero());
    r_.assign(static_cast<std::size_t>(nb_), Eigen::Vector3d::Zero());
    x_.setZero(n_);
    candidate_.setZero(n_);
    gradient_.setZero(n_);
    state_.assign(static_cast<std::size_t>(n_), BoundState::Free);
    warmState_ = state_;
    haveWarm_ = false;
  }

  QpStatus solveImpl(const TreeQpProblem& p, QpSolution& s) noexcept {
    iterations_ = 0;
    if (!sameStructure(p) || s.x.size() != n_ || s.boundMultipliers.size() != n_ ||
        static_cast<int>(s.bounds.size()) != n_) {
      s.x.setZero();  // whatever its size: nothing is resized here
      haveWarm_ = false;
      return QpStatus::InvalidProblem;
    }
    if (const QpStatus input = inputStatus(p); input != QpStatus::Optimal) return fail(p, s, input);
    const int maxIterations = options.maxIterations > 0 ? options.maxIterations : 4 * n_ + 20;
    startWorkingSet(p, options.warmStart && haveWarm_);
    QpStatus status = QpStatus::IterationLimit;
    int changed = -1;  // the variable whose state the last iteration changed
    for (;;) {
      const bool solved = changed < 0 ? solveSubproblem(p) : resolveAfterChange(p, changed);
      if (!solved) return fail(p, s, QpStatus::NotPositiveDefinite);
      // Ratio test: the first bound the segment from x to the subproblem's optimum crosses.
      double step = 1.0;
      int blocking = -1;
      BoundState side = BoundState::Free;
      for (int i = 0; i < n_; ++i) {
        if (state_[i] != BoundState::Free) continue;
        const double target = candidate_[i], from = x_[i];
        if (target < p.lower[i] - options.feasibilityTolerance * (1.0 + std::abs(p.lower[i]))) {
          const double t = (p.lower[i] - from) / (target - from);
          if (t < step) step = t, blocking = i, side = BoundState::Lower;
        } else if (target >
                   p.upper[i] + options.feasibilityTolerance * (1.0 + std::abs(p.upper[i]))) {
          const double t = (p.upper[i] - from) / (target - from);
          if (t < step) step = t, blocking = i, side = BoundState::Upper;
        }
      }
      if (blocking >= 0) {
        if (iterations_ == maxIterations) break;
        ++iterations_;
        step = std::max(step, 0.0);
        for (int i = 0; i < n_; ++i)
          if (state_[i] == BoundState::Free) x_[i] += step * (candidate_[i] - x_[i]);
        x_[blocking] = side == BoundState::Lower ? p.lower[blocking] : p.upper[blocking];
        state_[blocking] = side;
        changed = blocking;
        // A variable freed on round-off that the next subproblem at once pushes back out: its
        // multiplier was noise; it stays fixed for the rest of this solve.
        if (blocking == lastFreed_ && step == 0.0) keepFixed_ = blocking;
        lastFreed_ = -1;
        continue;
      }
      for (int i = 0; i < n_; ++i)  // within the tolerance of the box: onto it
        if (state_[i] == BoundState::Free)
          x_[i] = std::min(std::max(candidate_[i], p.lower[i]), p.upper[i]);
      const double scale = computeGradient(p);
      // The fixed variable whose multiplier z = −(H x + g)_i has the wrong sign the most.
      const double tolerance = options.dualTolerance * scale;
      double worst = tolerance;
      int release = -1;
      for (int i = 0; i < n_; ++i) {
        const double wrong = state_[i] == BoundState::Lower   ? -gradient_[i]
                             : state_[i] == BoundState::Upper ? gradient_[i]
                                                              : 0.0;
        if (wrong > worst && i != keepFixed_) worst = wrong, release = i;
      }
      if (release < 0) {
        status = QpStatus::Optimal;
        break;
      }
      if (iterations_ == maxIterations) break;
      ++iterations_;
      state_[release] = BoundState::Free;
      lastFreed_ = release;
      changed = release;
    }
    if (status != QpStatus::Optimal) computeGradient(p);  // multipliers of the point returned
    if (!std::isfinite(x_.sum()) || !std::isfinite(gradient_.sum()))
      return fail(p, s, QpStatus::NonFiniteInput);
    s.x = x_;
    for (int i = 0; i < n_; ++i) {
      s.bounds[i] = state_[i];
      s.boundMultipliers[i] = state_[i] == BoundState::Free ? 0.0 : -gradient_[i];
    }
    s.inequalityMultipliers.setZero();
    s.equalityMultipliers.setZero();
    if (status == QpStatus::Optimal) {
      warmState_ = state_;
      haveWarm_ = true;
    } else {
      haveWarm_ = false;
    }
    return status;
  }

  /// Optimal for finite data, W ≥ 0 and d > 0 (so H is positive definite), lower ≤ upper; else
  /// the status that reports what is wrong.
  QpStatus inputStatus(const TreeQpProblem& p) const {
    // One pass per array kind: a sum is finite exactly when every term is (NaN and ±∞
    // propagate, short of overflow, which is reported too); the sign and order tests are
    // counted, not branched on.
    double sum = 0.0;
    int negativeWeights = 0;
    for (int b = 0; b < nb_; ++b) {
      const double w = p.weight[b];
      sum += w + p.target(0, b) + p.target(1, b) + p.target(2, b);
      negativeWeights += !(w >= 0.0);
    }
    for (int b = 1; b < nb_; ++b) sum += p.axis[b][0] + p.axis[b][1] + p.axis[b][2];
    const double inf = std::numeric_limits<double>::infinity();
    int badBounds = 0, crossed = 0, nonPositive = 0;
    for (int i = 0; i < n_; ++i) {
      const double lower = p.lower[i], upper = p.upper[i], d = p.diagonal[i];
      sum += d + p.linear[i];
      nonPositive += !(d > 0.0);
      badBounds += (lower != lower) + (upper != upper) + (lower == inf) + (upper == -inf);
      crossed += lower > upper;
    }
    if (!std::isfinite(sum) || badBounds > 0) return QpStatus::NonFiniteInput;
    if (negativeWeights > 0 || nonPositive > 0) return QpStatus::NotPositiveDefinite;
    if (crossed > 0) return QpStatus::InvalidBounds;
    return QpStatus::Optimal;
  }

  /// x and the working set to start from: feasible, with every fixed variable on its bound.
  void startWorkingSet(const TreeQpProblem& p, bool warm) {
    lastFreed_ = keepFixed_ = -1;
    for (int i = 0; i < n_; ++i) {
      const BoundState st = detail::startState(p.lower[i], p.upper[i], warm, warmState_[i], x_[i]);
      state_[i] = st;
      if (!warm) x_[i] = 0.0;
      x_[i] = st == BoundState::Upper  ? p.upper[i]
              : st == BoundState::Free ? std::min(std::max(x_[i], p.lower[i]), p.upper[i])
                                       : p.lower[i];
    }
  }

  /// candidate_ = the minimiser with the working set's variables held at x_ (and omega_ the
  /// bodies' angular velocities there). False when a pivot is not positive (not reached with
  /// W ≥ 0, d > 0, short of overflow).
  ///
  /// Each body's elimination waits on its children's (about 50 cycles of dependent multiplies,
  /// adds and a division per link of a chain), so the bodies are taken by height, leaves first:
  /// the bodies of one height are independent, and consecutive in the instruction stream, where
  /// the processor overlaps them. Taken along each chain in turn, a tree of arms and legs ran at
  /// that latency per body, the other chains waiting.
  bool solveSubproblem(const TreeQpProblem& p) {
    accumulated_.setZero();
    for (const int b : upOrder_) {
      double P[9];
      if (!eliminate(p, b, P)) return false;
      double* up = accumulated_.col(parent_[b]).data();
      double* kept = contribution_.col(b).data();
      for (int k = 0; k < 9; ++k) up[k] += P[k], kept[k] = P[k];
    }
    return solveRoot(p) && (passDown(p), true);
  }

  /// The same after variable i alone changed state (held ↔ free) since the last solve: only the
  /// eliminations on the path from its body to the root change, each passing the difference of
  /// its contribution on to its parent; then the root and the pass down. (The differences add
  /// round-off of the size of the contributions per change; a solve starts from a full pass.)
  bool resolveAfterChange(const TreeQpProblem& p, int i) {
    if (bodyOf_[i] > 0)
      for (int b = bodyOf_[i]; b > 0; b = parent_[b]) {
        double P[9];
        if (!eliminate(p, b, P)) return false;
        double* up = accumulated_.col(parent_[b]).data();
        double* kept = contribution_.col(b).data();
        for (int k = 0; k < 9; ++k) up[k] += P[k] - kept[k], kept[k] = P[k];
      }
    return solveRoot(p) && (passDown(p), true);
  }

  /// Body b's joint eliminated from its quadratic (W_b I plus its children's, accumulated_):
  /// node_[b] for the pass down, and out = (P, q), b's quadratic seen from its parent. Inlined
  /// (an attribute other compilers ignore): called out of line, `out` went through memory.
  [[gnu::always_inline]] bool eliminate(const TreeQpProblem& p, int b, double* out) {
    const double w = p.weight[b];
    const double* in = accumulated_.col(b).data();
    double M[6], m[3];
    M[0] = in[0] + w, M[1] = in[1], M[2] = in[2], M[3] = in[3] + w, M[4] = in[4];
    M[5] = in[5] + w;
    for (int k = 0; k < 3; ++k) m[k] = in[6 + k] + p.target(k, b);
    const int c = column_[b];
    if (c < 0) {
      std::copy(M, M + 6, out);
      std::copy(m, m + 3, out + 6);
      return true;
    }
    Node& n = node_[b];
    const double a0 = p.axis[b][0], a1 = p.axis[b][1], a2 = p.axis[b][2];
    const double u0 = M[0] * a0 + M[1] * a1 + M[2] * a2;
    const double u1 = M[1] * a0 + M[3] * a1 + M[4] * a2;
    const double u2 = M[2] * a0 + M[4] * a1 + M[5] * a2;
    n.u[0] = u0, n.u[1] = u1, n.u[2] = u2;
    if (state_[c] == BoundState::Free) {
      const double pivot = a0 * u0 + a1 * u1 + a2 * u2 + p.diagonal[c];
      if (!(pivot > 0.0)) return false;
      const double invS = 1.0 / pivot;
      const double beta = a0 * m[0] + a1 * m[1] + a2 * m[2] - p.linear[c];
      n.invS = invS;
      n.beta = beta;
      const double v0 = u0 * invS, v1 = u1 * invS, v2 = u2 * invS;
      out[0] = M[0] - u0 * v0, out[1] = M[1] - u0 * v1, out[2] = M[2] - u0 * v2;
      out[3] = M[3] - u1 * v1, out[4] = M[4] - u1 * v2, out[5] = M[5] - u2 * v2;
      out[6] = m[0] - v0 * beta, out[7] = m[1] - v1 * beta, out[8] = m[2] - v2 * beta;
    } else {
      const double held = x_[c];
      std::copy(M, M + 6, out);
      out[6] = m[0] - held * u0, out[7] = m[1] - held * u1, out[8] = m[2] - held * u2;
    }
    return true;
  }

  /// From the root's ω down: each free joint's x and every body's ω; the decoupled variables.
  void passDown(const TreeQpProblem& p) {
    for (const int b : downOrder_) {  // by depth: siblings' chains interleaved
      const Eigen::Vector3d above = omega_[parent_[b]];
      const int c = column_[b];
      if (c < 0) {
        omega_[b] = above;
        continue;
      }
      const Node& n = node_[b];
      double x = x_[c];
      if (state_[c] == BoundState::Free) {
        x = (n.beta - (n.u[0] * above[0] + n.u[1] * above[1] + n.u[2] * above[2])) * n.invS;
        candidate_[c] = x;
      }
      omega_[b] = above + x * p.axis[b];
    }
    for (const int i : decoupled_)
      candidate_[i] = state_[i] == BoundState::Free ? -p.linear[i] / p.diagonal[i] : x_[i];
  }

  /// The root's angular velocity: (M_0 + D) ω = m_0 − c over its free components, the others
  /// held; ω = 0 for a root without variables.
  bool solveRoot(const TreeQpProblem& p) {
    Eigen::Vector3d& omega = omega_[0];
    if (rootColumn_ < 0) {
      omega.setZero();
      return true;
    }
    // The root's quadratic: its children's, and its own links'.
    const double* in = accumulated_.col(0).data();
    const double w = p.weight[0];
    const double M[6] = {in[0] + w, in[1], in[2], in[3] + w, in[4], in[5] + w};
    const double m[3] = {in[6] + p.target(0, 0), in[7] + p.target(1, 0), in[8] + p.target(2, 0)};
    const int r = rootColumn_;
    double A[3][3] = {{M[0] + p.diagonal[r], M[1], M[2]},
                      {M[1], M[3] + p.diagonal[r + 1], M[4]},
                      {M[2], M[4], M[5] + p.diagonal[r + 2]}};
    double rhs[3] = {m[0] - p.linear[r], m[1] - p.linear[r + 1], m[2] - p.linear[r + 2]};
    int free[3], count = 0;
    for (int k = 0; k < 3; ++k) {
      if (state_[r + k] == BoundState::Free) {
        free[count++] = k;
        continue;
      }
      omega[k] = x_[r + k];
      for (int j = 0; j < 3; ++j) rhs[j] -= A[j][k] * omega[k];
    }
    // Cholesky of the free block, in place (at most 3 × 3).
    double L[3][3] = {}, y[3];
    for (int j = 0; j < count; ++j) {
      double d = A[free[j]][free[j]];
      for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
      if (!(d > 0.0)) return false;
      L[j][j] = std::sqrt(d);
      for (int i = j + 1; i < count; ++i) {
        double v = A[free[i]][free[j]];
        for (int k = 0; k < j; ++k) v -= L[i][k] * L[j][k];
        L[i][j] = v / L[j][j];
      }
    }
    for (int i = 0; i < count; ++i) {
      double v = rhs[free[i]];
      for (int k = 0; k < i; ++k) v -= L[i][k] * y[k];
      y[i] = v / L[i][i];
    }
    for (int i = count - 1; i >= 0; --i) {
      double v = y[i];
      for (int k = i + 1; k < count; ++k) v -= L[k][i] * y[k];
      y[i] = v / L[i][i];
      omega[free[i]] = y[i];
      candidate_[r + free[i]] = y[i];
    }
    return true;
  }

  /// gradient_ = H x + g at x_ (omega_ must hold x_'s angular velocities, as after a subproblem
  /// whose optimum x_ took): r_b = Σ over b's subtree of (W ω − Y), then a_bᵀ r_b + d x + c.
  /// Returns the gradient's scale for the dual tolerance: 1 + the sizes of its terms.
  double computeGradient(const TreeQpProblem& p) {
    double weighted = 0.0;  // Σ W ‖ω‖₁, for the scale
    for (int b = 0; b < nb_; ++b) {
      r_[b] = p.weight[b] * omega_[b] - p.target.col(b);
      weighted += p.weight[b] * omega_[b].cwiseAbs().sum();
    }
    Eigen::Vector3d carry = Eigen::Vector3d::Zero();  // body b + 1's sum, when b is its parent
    for (int b = nb_ - 1; b > 0; --b) {
      const Eigen::Vector3d sum = r_[b] + carry;
      if (const int c = column_[b]; c >= 0)
        gradient_[c] = p.axis[b].dot(sum) + p.diagonal[c] * x_[c] + p.linear[c];
      if (parent_[b] == b - 1) {
        carry = sum;
      } else {
        r_[parent_[b]] += sum;
        carry.setZero();
      }
    }
    const Eigen::Vector3d root = r_[0] + carry;
    if (rootColumn_ >= 0)
      for (int k = 0; k < 3; ++k) {
        const int i = rootColumn_ + k;
        gradient_[i] = root[k] + p.diagonal[i] * x_[i] + p.linear[i];
      }
    for (const int i : decoupled_) gradient_[i] = p.diagonal[i] * x_[i] + p.linear[i];
    // The scale: the terms' sizes summed (1-norms).
    return 1.0 + weighted + p.target.cwiseAbs().sum() + p.linear.cwiseAbs().sum() +
           (p.diagonal.array() * x_.array()).abs().sum();
  }

  QpStatus fail(const TreeQpProblem& p, QpSolution& s, QpStatus status) {
    // A defined output for every failure: zero, clamped into the bounds where they are sane.
    s.x.setZero();
    if (status != QpStatus::InvalidBounds && status != QpStatus::NonFiniteInput &&
        p.lower.size() == s.x.size() && p.upper.size() == s.x.size())
      s.x = s.x.cwiseMax(p.lower).cwiseMin(p.upper);
    s.inequalityMultipliers.setZero();
    s.equalityMultipliers.setZero();
    s.boundMultipliers.setZero();
    std::fill(s.bounds.begin(), s.bounds.end(), BoundState::Free);
    haveWarm_ = false;
    return status;
  }

  int n_ = 0, nb_ = 0, rootColumn_ = -1;
  std::vector<int> parent_, column_, decoupled_;
  std::vector<Node> node_;
  // Per body, what its children add to its quadratic: M (symmetric: xx, xy, xz, yy, yz, zz) in
  // rows 0–5, m in rows 6–8.
  Eigen::Matrix<double, 9, Eigen::Dynamic> accumulated_;
  Eigen::Matrix<double, 9, Eigen::Dynamic> contribution_;  // P and q of each body, to its parent
  std::vector<int> bodyOf_;                 // per variable: the body its joint moves, or −1
  std::vector<int> upOrder_, downOrder_;    // the moving bodies by height, and by depth
  std::vector<Eigen::Vector3d> omega_, r_;  // per body: ω, and W ω − Y (summed up the tree)
  Eigen::VectorXd x_, candidate_, gradient_;
  std::vector<BoundState> state_, warmState_;
  bool haveWarm_ = false;
  int iterations_ = 0, lastFreed_ = -1, keepFixed_ = -1;
};

}  // namespace retarget
