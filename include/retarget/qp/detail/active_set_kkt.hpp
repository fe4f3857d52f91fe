#pragma once
// The equality-constrained solve of ActiveSet (qp/active_set.hpp) on its working set, in
// range-space form with iterative refinement, the stationarity residual and the bound
// multipliers read from it, and the solution written out (or a defined output on failure).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

#include "retarget/qp/detail/active_set_factors.hpp"
#include "retarget/qp/problem.hpp"

namespace retarget::detail {

class ActiveSetKkt : public ActiveSetFactors {
 protected:
  /// A sum is finite exactly when every term is finite (NaN and ±∞ propagate), short of
  /// overflow, which is reported too; one vectorised pass per matrix instead of a test per entry.
  /// The solution has the reserved sizes (writeSolution then allocates nothing).
  bool sized(const QpSolution& s) const {
    return s.x.size() == n_ && s.boundMultipliers.size() == n_ &&
           s.inequalityMultipliers.size() == m_ && s.equalityMultipliers.size() == p_ &&
           static_cast<int>(s.bounds.size()) == n_ && static_cast<int>(s.activeRows.size()) == m_;
  }

  static bool finiteSum(const Eigen::MatrixXd& m) { return std::isfinite(m.sum()); }
  static bool finiteSum(const Eigen::VectorXd& v) { return std::isfinite(v.sum()); }

  /// Everything but H, checked before solving. H (the largest input, n² entries) is checked
  /// only when the solve fails or its result is not finite: every solve forms H x over all of H
  /// (the stationarity residual) with a finite x, and a NaN or ±∞ entry anywhere in H makes that
  /// product non-finite (∞ · 0 is NaN too), so a finite result and residual prove H finite.
  bool inputsFinite(const QpProblem& p) const {
    return finiteSum(p.g) && !p.lower.hasNaN() && !p.upper.hasNaN() &&
           (p.lower.array() < std::numeric_limits<double>::infinity()).all() &&
           (p.upper.array() > -std::numeric_limits<double>::infinity()).all() && finiteSum(p.A) &&
           finiteSum(p.b) && finiteSum(p.C) && finiteSum(p.d);
  }

  /// Bounds only (no active row), x optimal on the free set F: frees the fixed variable i and
  /// moves x to the optimum on F' = F ∪ {i} without re-solving. The residual r = H x + g is zero
  /// on F, so the move Δ solves H_F'F' Δ = −r_i e_i; with i appended last to L (d = L(i, i)),
  /// Δ = L⁻ᵀ (−r_i / d) e_i, one back substitution. The fixed variables' residuals and
  /// multipliers follow from H_BF' Δ. A re-solve would form H x_B, two triangular solves and
  /// H x: this is about half of it. The round-off the move leaves is checked once at the end
  /// of the solve (`iterate`), as after any incremental step; residual_ stays current on the
  /// fixed variables only.
  bool pruneBound(const QpProblem& p, int i) {
    const double ri = residual_[i];
    if (!freeVariable(p, i)) return false;
    const int last = nF_ - 1;
    dx_.head(last).setZero();
    dx_[last] = -ri * invDiagonal_[last];
    solveLowerTransposed(dx_.head(nF_));
    for (int k = 0; k < nF_; ++k) x_[freeIdx_[k]] += dx_[k];
    for (int j = 0; j < n_; ++j) {
      if (state_[j] == BoundState::Free) continue;
      const double* h = p.H.col(j).data();  // symmetric: H(f, j) for the free rows f
      double change = 0.0;
      for (int k = 0; k < nF_; ++k) change += h[freeIdx_[k]] * dx_[k];
      residual_[j] += change;
      boundMultipliers_[j] = boundMultiplierFromResidual(j);
    }
    residualCurrent_ = false;  // stale on F'
    incrementalPrunes_ = true;
    return true;
  }

  /// Solves H_FF x + A_EFᵀ λ = a, A_EF x = c with the current factors (range-space form):
  /// v = L⁻¹a, s = Qᵀv − R⁻ᵀc, λ = R⁻¹s, x = L⁻ᵀ(v − Q s). Through Q, not W (λ = R⁻¹R⁻ᵀ(Wᵀv − c),
  /// x = L⁻ᵀ(v − Wλ), the same in exact arithmetic): the error then grows with cond(W), not
  /// its square, and the first solve is mostly accurate enough to need no refinement. Reads a
  /// (rhsA_) and c (rhsC_), writes x (dx_) and λ (dl_).
  void solveKkt() {
    v_.head(nF_) = rhsA_.head(nF_);
    solveLower(v_.head(nF_));
    if (q_ == 0) {  // bounds only (the usual retargeting tick): x = L⁻ᵀ L⁻¹ a
      dx_.head(nF_) = v_.head(nF_);
      solveLowerTransposed(dx_.head(nF_));
      return;
    }
    tmp_.head(q_) = rhsC_.head(q_);
    R_.topLeftCorner(q_, q_).transpose().triangularView<Eigen::Lower>().solveInPlace(tmp_.head(q_));
    dl_.head(q_).noalias() = Q_.topLeftCorner(nF_, q_).transpose() * v_.head(nF_);
    dl_.head(q_) -= tmp_.head(q_);
    dx_.head(nF_) = v_.head(nF_);
    dx_.head(nF_).noalias() -= Q_.topLeftCorner(nF_, q_) * dl_.head(q_);
    upperR().solveInPlace(dl_.head(q_));
    solveLowerTransposed(dx_.head(nF_));
  }

  /// x_F and λ_E that solve the equality-constrained problem on the working set, with two
  /// rounds of iterative refinement: the range-space solve loses accuracy as cond(H) grows
  /// (1e-9 at cond 1e8), the refined one is accurate to round-off in the KKT residual.
  void solveEqualityProblem(const QpProblem& p) {
    residualCurrent_ = false;
    // Right-hand sides with the fixed variables moved over: a = −(g + H x_B)_F,
    // c = b_E − A_E x_B, where x_B is x with its free entries zeroed. H x_B is a sum of the
    // fixed variables' columns (contiguous), a fraction of a full product.
    for (int k = 0; k < nF_; ++k) x_[freeIdx_[k]] = 0.0;
    residual_.setZero();
    for (int i = 0; i < n_; ++i)
      if (state_[i] != BoundState::Free && x_[i] != 0.0) residual_.noalias() += x_[i] * p.H.col(i);
    for (int k = 0; k < nF_; ++k) {
      const int f = freeIdx_[k];
      baseA_[k] = -(p.g[f] + residual_[f]);
    }
    activeRowValues(p);
    for (int e = 0; e < q_; ++e) baseC_[e] = rowRhs(p, e) - activeValues_[e];
    rhsA_.head(nF_) = baseA_.head(nF_);
    rhsC_.head(q_) = baseC_.head(q_);
    solveKkt();
    for (int k = 0; k < nF_; ++k) x_[freeIdx_[k]] = dx_[k];
    lambda_.head(q_) = dl_.head(q_);
    // Refine while the KKT residual is above round-off (on well-conditioned problems, the
    // usual case in the retargeter, the first check ends it).
    // (lpNorm<Infinity> is 0 on an empty block, where maxCoeff is undefined.)
    const double floor = 1e-14 * (1.0 + baseA_.head(nF_).lpNorm<Eigen::Infinity>() +
                                  baseC_.head(q_).lpNorm<Eigen::Infinity>());
    for (int round = 0; round < 2; ++round) {
      stationarityResidual(p);
      double worst = 0.0;
      for (int k = 0; k < nF_; ++k) {
        rhsA_[k] = -residual_[freeIdx_[k]];
        worst = std::max(worst, std::abs(rhsA_[k]));
      }
      activeRowValues(p);
      for (int e = 0; e < q_; ++e) {
        rhsC_[e] = rowRhs(p, e) - activeValues_[e];
        worst = std::max(worst, std::abs(rhsC_[e]));
      }
      if (worst <= floor) {
        residualCurrent_ = true;  // residual_ is that of the final (x, λ)
        return;
      }
      solveKkt();
      for (int k = 0; k < nF_; ++k) x_[freeIdx_[k]] += dx_[k];
      lambda_.head(q_) += dl_.head(q_);
    }
  }

  /// After the incremental steps: true when the KKT residual of (x, λ) on the working set is at
  /// round-off (relative to |H x| and |g|), which spares the re-solve of the final working set
  /// (a third of a step's QP) on the usual well-conditioned problem. Leaves residual_ current.
  bool kktResidualAtRoundOff(const QpProblem& p) {
    double scale = 1.0 + stationarityResidual(p) + p.g.lpNorm<Eigen::Infinity>();
    double worst = 0.0;
    for (int k = 0; k < nF_; ++k) worst = std::max(worst, std::abs(residual_[freeIdx_[k]]));
    activeRowValues(p);
    for (int e = 0; e < q_; ++e) {
      scale = std::max(scale, 1.0 + std::abs(rowRhs(p, e)));
      worst = std::max(worst, std::abs(rowRhs(p, e) - activeValues_[e]));
    }
    residualCurrent_ = worst <= 1e-14 * scale;
    return residualCurrent_;
  }

  /// residual_ = H x + g + A_Eᵀ λ (the stationarity residual before the bound multipliers);
  /// returns |H x|∞, the scale of its round-off.
  double stationarityResidual(const QpProblem& p) {
    residual_.noalias() = p.H * x_;
    const double hx = residual_.lpNorm<Eigen::Infinity>();
    residual_ += p.g;
    // The equality rows' term as one product by columns of C (column-major), the multipliers
    // scattered to C's rows (a row not in the working set has none); the few active
    // inequality rows one by one.
    if (p_ > 0) {
      equalityValues_.setZero();
      for (int e = 0; e < q_; ++e)
        if (rowOf_[e] < p_) equalityValues_[rowOf_[e]] = lambda_[e];
      residual_.noalias() += p.C.transpose() * equalityValues_;
    }
    for (int e = 0; e < q_; ++e)
      if (const int r = rowOf_[e]; r >= p_)
        residual_.noalias() += lambda_[e] * p.A.row(r - p_).transpose();
    return hx;
  }

  /// activeValues_[e] = (row e of the working set) · x, the equality rows from one product by
  /// columns of C, the active inequality rows one by one.
  void activeRowValues(const QpProblem& p) {
    if (p_ > 0) equalityValues_.noalias() = p.C * x_;
    for (int e = 0; e < q_; ++e) {
      const int r = rowOf_[e];
      activeValues_[e] = r < p_ ? equalityValues_[r] : p.A.row(r - p_).dot(x_);
    }
  }

  double rowRhs(const QpProblem& p, int e) const {
    const int r = rowOf_[e];
    return r < p_ ? p.d[r] : p.b[r - p_];
  }

  /// The bound multipliers z_i = −σ_i (H x + g + A_Eᵀ λ)_i of the fixed variables.
  void computeBoundMultipliers(const QpProblem& p) {
    if (!residualCurrent_) stationarityResidual(p);
    for (int i = 0; i < n_; ++i)
      boundMultipliers_[i] = state_[i] == BoundState::Free ? 0.0 : boundMultiplierFromResidual(i);
  }
  /// z_i of a fixed variable from the current residual: −σ_i r_i for an active bound, −r_i for a
  /// variable fixed by lower == upper.
  double boundMultiplierFromResidual(int i) const {
    return state_[i] == BoundState::Fixed ? -residual_[i] : -boundSign(i) * residual_[i];
  }

  // ---------------------------------------------------------------- output
  void writeSolution(const QpProblem& p, QpSolution& s, bool clamp) {
    s.x = x_;
    if (clamp) s.x = s.x.cwiseMax(p.lower).cwiseMin(p.upper);
    s.inequalityMultipliers.setZero();
    s.equalityMultipliers.setZero();
    for (int e = 0; e < q_; ++e) {
      const int r = rowOf_[e];
      if (r < p_)
        s.equalityMultipliers[r] = lambda_[e];
      else
        s.inequalityMultipliers[r - p_] = lambda_[e];
    }
    // The bound multipliers −(H x + g + Aᵀλ + Cᵀμ) on fixed variables, 0 on free ones
    // (stationarity, exactly);
    // the last residual is that, when it was formed at this x and λ.
    const bool residualHolds = residualCurrent_ && !clamp;
    for (int i = 0; i < n_; ++i) {
      s.bounds[i] = state_[i];
      if (state_[i] == BoundState::Free) {
        s.boundMultipliers[i] = 0.0;
        continue;
      }
      if (residualHolds) {
        s.boundMultipliers[i] = -residual_[i];
        continue;
      }
      double g = p.g[i] + p.H.col(i).dot(s.x);  // symmetric: the contiguous column
      for (int e = 0; e < q_; ++e) g += rowCoefficient(p, e, i) * lambda_[e];
      s.boundMultipliers[i] = -g;
    }
    for (int j = 0; j < m_; ++j) s.activeRows[j] = inE_[j];
  }

  bool hessianFinite(const QpProblem& p) const { return finiteSum(p.H); }
  /// x and the last stationarity residual (H x + g + A_Eᵀ λ, formed by every solve) are finite.
  bool resultFinite() const { return std::isfinite(x_.sum()) && std::isfinite(residual_.sum()); }

  QpStatus fail(const QpProblem& p, QpSolution& s, QpStatus status) {
    // A non-finite H, not checked before solving, is what any failure reports first.
    if (status != QpStatus::NonFiniteInput && !hessianFinite(p)) status = QpStatus::NonFiniteInput;
    // A defined output for every failure: zero, clamped into the bounds where they are sane.
    s.x.setZero();
    if (status != QpStatus::InvalidBounds && status != QpStatus::NonFiniteInput)
      s.x = s.x.cwiseMax(p.lower).cwiseMin(p.upper);
    s.inequalityMultipliers.setZero();
    s.equalityMultipliers.setZero();
    s.boundMultipliers.setZero();
    std::fill(s.bounds.begin(), s.bounds.end(), BoundState::Free);
    std::fill(s.activeRows.begin(), s.activeRows.end(), 0);
    haveWarm_ = false;
    return status;
  }
};

}  // namespace retarget::detail
