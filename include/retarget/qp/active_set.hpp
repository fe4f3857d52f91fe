#pragma once
// ActiveSet: a dual active-set QP solver in the manner of Goldfarb & Idnani (1983), written for
// the retargeting step's problems (15–75 variables, mostly bounds, a few general rows, nearly
// the same problem every tick). What it does differently from the textbook method:
//
//  - Bounds are native. An active bound fixes its variable: it leaves the free set, whose
//    Cholesky factor L (H_FF = L Lᵀ) loses a row and column by a rank-one update; a freed
//    variable is appended to L by one forward substitution. No dense row is ever formed for a
//    bound, so a bounds-only problem costs one Cholesky of the free part plus O(n²) per change.
//  - General active rows are kept in range-space form on the free variables: W = L⁻¹ A_EFᵀ
//    with its thin QR, W = Q R, so multipliers come from R (conditioning not squared).
//  - Warm start: the previous solution's active set is applied first (fixed variables, active
//    rows), and so is every bound the previous x now violates (bounds that move with the state,
//    as joint limits stated as velocity bounds do: a joint reaching its limit starts on it,
//    which a factor update would otherwise add, and a wrong guess is pruned like any other);
//    the equality-constrained problem on it is solved with one Cholesky of H_FF only,
//    and if its multipliers are dual feasible the dual iterations continue from there —
//    usually with nothing left to do. Otherwise the most negative multiplier's constraint is
//    dropped by a factor update and the problem re-solved on the same factors, until all are
//    non-negative (bounded; past the bound the solve starts cold).
//
// Each iteration picks the most violated constraint and moves primal and dual variables along
// the direction that keeps the working set active (GI's step): a full step adds the constraint,
// a partial step drops the blocking one. Linear dependence (redundant or parallel rows) shows
// as a zero primal direction and is resolved by dual steps. Iterations are bounded.
//
// Infeasible problems (status Infeasible): x is the solution of the bounds-only problem, so it
// always satisfies the bounds (the joint limits in the retargeter) and the general rows may be
// violated. Iteration limit: x is clamped into the bounds.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "retarget/qp/backend.hpp"
#include "retarget/qp/detail/active_set_factors.hpp"
#include "retarget/qp/detail/active_set_kkt.hpp"
#include "retarget/qp/detail/warm_start.hpp"

namespace retarget {

// The layers: the factors and their updates (detail/active_set_factors.hpp), the equality solve
// and the output (detail/active_set_kkt.hpp), and here the dual iterations over them.
class ActiveSet : private detail::ActiveSetKkt {
 public:
  static constexpr bool enforcesInequalities = true;

  using Options = ActiveSetOptions;

  ActiveSet() = default;
  explicit ActiveSet(int variables, int inequalities = 0, int equalities = 0,
                     Options options = {}) {
    this->options = options;
    reserve(variables, inequalities, equalities);
  }

  using ActiveSetFactors::options;
  using ActiveSetFactors::reserve;

  /// Forgets the previous active set: the next solve starts cold.
  void resetWarmStart() { haveWarm_ = false; }

  /// Factorisations from scratch in the last solve: 1 when the warm start held (or a cold
  /// solve), 2–3 when the previous active set had to be pruned or dropped.
  int starts() const { return starts_; }
  /// Constraints of the warm working set dropped (by factor updates) in the last solve.
  int prunes() const { return prunes_; }

  /// How far the last solve's range-space basis is from orthonormal: max |QᵀQ − I| over its
  /// active rows (W = Q R on the free variables). Round-off (about 1e-15) while Gram–Schmidt
  /// and the updates keep Q orthogonal; the equality solve's error grows with it, which
  /// iterative refinement then hides from the KKT residual. A check for tests (nF q²), not
  /// part of a solve.
  double basisOrthogonalityLoss() const {
    double worst = 0.0;
    for (int a = 0; a < q_; ++a)
      for (int b = 0; b <= a; ++b) {
        const double dot = Q_.col(a).head(nF_).dot(Q_.col(b).head(nF_));
        worst = std::max(worst, std::abs(dot - (a == b ? 1.0 : 0.0)));
      }
    return worst;
  }

  QpStatus solve(const QpProblem& problem, QpSolution& solution) noexcept {
    const QpStatus status = solveImpl(problem, solution);
    solution.status = status;
    solution.iterations = iterations_;
    return status;
  }

 private:
  // ---------------------------------------------------------------- set-up and entry
  QpStatus solveImpl(const QpProblem& p, QpSolution& s) noexcept {
    iterations_ = 0;
    starts_ = 0;
    prunes_ = 0;
    // Sizing is set-up work (reserve), which allocates: a problem or a solution of other sizes
    // than reserved is refused, untouched, rather than resized inside a noexcept solve.
    if (p.variables() != n_ || p.inequalities() != m_ || p.equalities() != p_ || p.H.rows() != n_ ||
        p.H.cols() != n_ || p.g.size() != n_ || p.lower.size() != n_ || p.upper.size() != n_ ||
        p.A.rows() != m_ || p.A.cols() != n_ || p.b.size() != m_ || p.C.rows() != p_ ||
        p.C.cols() != n_ || p.d.size() != p_ || !sized(s)) {
      haveWarm_ = false;
      return QpStatus::InvalidProblem;
    }
    if (!inputsFinite(p)) return fail(p, s, QpStatus::NonFiniteInput);
    for (int i = 0; i < n_; ++i)
      if (p.lower[i] > p.upper[i]) return fail(p, s, QpStatus::InvalidBounds);
    // The rows' norms scale a violation (the most violated row): formed for a row the first
    // time it is violated (rowInverseNorm), as most ticks violate none.
    invNorm_.setConstant(-1.0);
    maxIterations_ = options.maxIterations > 0 ? options.maxIterations : 10 * (n_ + m_ + p_) + 100;

    bool started = false;
    if (options.warmStart && haveWarm_) {  // start() prunes the warm set to dual feasibility
      const StartResult r = start(p, /*warm=*/true, /*ignoreRows=*/false);
      if (r == StartResult::NotPositiveDefinite) return fail(p, s, QpStatus::NotPositiveDefinite);
      started = r == StartResult::DualFeasible;
    }
    if (!started) {
      const StartResult r = start(p, /*warm=*/false, /*ignoreRows=*/false);
      if (r == StartResult::NotPositiveDefinite) return fail(p, s, QpStatus::NotPositiveDefinite);
    }
    QpStatus status = iterate(p, /*ignoreRows=*/false);
    if (status == QpStatus::Infeasible) {
      // Fall back to the bounds alone, which are always consistent here (lower ≤ upper).
      start(p, /*warm=*/false, /*ignoreRows=*/true);
      const QpStatus boundsOnly = iterate(p, /*ignoreRows=*/true);
      if (boundsOnly == QpStatus::NotPositiveDefinite) return fail(p, s, boundsOnly);
      if (!resultFinite() && !hessianFinite(p)) return fail(p, s, QpStatus::NonFiniteInput);
      writeSolution(p, s, /*clamp=*/boundsOnly != QpStatus::Optimal);
      haveWarm_ = false;
      return QpStatus::Infeasible;
    }
    if (status == QpStatus::NotPositiveDefinite) return fail(p, s, status);
    if (!resultFinite() && !hessianFinite(p)) return fail(p, s, QpStatus::NonFiniteInput);
    writeSolution(p, s, /*clamp=*/status != QpStatus::Optimal);
    if (status == QpStatus::Optimal) {
      warmState_ = state_;
      for (int j = 0; j < m_; ++j) warmRow_[j] = inE_[j];
      haveWarm_ = true;
    } else {
      haveWarm_ = false;
    }
    return status;
  }

  enum class StartResult { DualFeasible, DualInfeasible, NotPositiveDefinite };

  /// Chooses the initial working set (cold: only variables with lower == upper fixed and the
  /// equality rows; warm: also the previous active bounds and rows), factors H_FF and solves the
  /// equality-constrained problem on it.
  StartResult start(const QpProblem& p, bool warm, bool ignoreRows) {
    ++starts_;
    incrementalPrunes_ = false;
    nF_ = 0;
    for (int i = n_ - 1; i >= 0; --i) {  // decreasing: leaves first (see factorFree)
      const BoundState st = detail::startState(p.lower[i], p.upper[i], warm, warmState_[i], x_[i]);
      state_[i] = st;
      if (st == BoundState::Free) {
        pos_[i] = nF_;
        freeIdx_[nF_++] = i;
      } else {
        pos_[i] = -1;
        x_[i] = st == BoundState::Upper ? p.upper[i] : p.lower[i];
      }
    }
    if (!factorFree(p)) return StartResult::NotPositiveDefinite;
    q_ = 0;
    std::fill(inE_.begin(), inE_.end(), 0);
    if (!ignoreRows) {
      for (int k = 0; k < p_; ++k) tryAppendRow(p, k);
      if (warm)
        for (int j = 0; j < m_; ++j)
          if (warmRow_[j]) tryAppendRow(p, p_ + j);
    }
    solveEqualityProblem(p);
    computeBoundMultipliers(p);
    if (!warm) return StartResult::DualFeasible;
    // Prune the warm working set to a dual-feasible one: drop the most negative multiplier
    // through a factor update (a freed variable is one forward substitution, a removed row a
    // few rotations, and the QR of W follows by rotations) and re-solve on the same factors,
    // until none is negative. Each round is O(n²), where refactoring from scratch would be O(n³).
    const int maxRounds = q_ + n_;
    for (int round = 0; round <= maxRounds; ++round) {
      const double tol = -1e-12 * (1.0 + lambdaScale());
      double worst = tol;
      int row = -1, variable = -1;
      for (int e = 0; e < q_; ++e)
        if (rowOf_[e] >= p_ && lambda_[e] < worst) {
          worst = lambda_[e];
          row = e;
          variable = -1;
        }
      for (int i = 0; i < n_; ++i)
        if ((state_[i] == BoundState::Lower || state_[i] == BoundState::Upper) &&
            boundMultipliers_[i] < worst) {
          worst = boundMultipliers_[i];
          variable = i;
          row = -1;
        }
      if (row < 0 && variable < 0) break;
      if (round == maxRounds) return StartResult::DualInfeasible;
      ++prunes_;
      if (row < 0 && q_ == 0) {  // bounds only: the usual retargeting tick
        if (!pruneBound(p, variable)) return StartResult::NotPositiveDefinite;
        continue;
      }
      if (row >= 0)
        removeRow(row);
      else if (!freeVariable(p, variable))
        return StartResult::NotPositiveDefinite;
      solveEqualityProblem(p);
      computeBoundMultipliers(p);
    }
    for (int e = 0; e < q_; ++e)
      if (rowOf_[e] >= p_ && lambda_[e] < 0.0) {
        lambda_[e] = 0.0;
        residualCurrent_ = false;  // the residual was that of the unclamped λ
      }
    for (int i = 0; i < n_; ++i)
      if (state_[i] == BoundState::Lower || state_[i] == BoundState::Upper)
        boundMultipliers_[i] = std::max(boundMultipliers_[i], 0.0);
    return StartResult::DualFeasible;
  }

  double lambdaScale() const {
    double s = 0.0;
    for (int e = 0; e < q_; ++e) s = std::max(s, std::abs(lambda_[e]));
    for (int i = 0; i < n_; ++i)
      if (state_[i] != BoundState::Free) s = std::max(s, std::abs(boundMultipliers_[i]));
    return s;
  }

  // ---------------------------------------------------------------- the dual iterations
  /// Entered right after `start`, whose equality solve is already refined: a warm start that
  /// needs no iteration then costs one factorisation and one refined solve, not two.
  QpStatus iterate(const QpProblem& p, bool ignoreRows) {
    bool refined = !incrementalPrunes_;  // pruned bounds: check their round-off at the end
    while (true) {
      // Most violated constraint, scaled: bounds of free variables, then inactive rows.
      int candidate = -1;  // variable index, or n_ + row
      double sigma = 0.0, worst = 0.0;
      for (int k = 0; k < nF_; ++k) {
        const int i = freeIdx_[k];
        const double above = x_[i] - p.upper[i], below = p.lower[i] - x_[i];
        if (above > options.feasibilityTolerance * (1.0 + std::abs(p.upper[i])) && above > worst) {
          worst = above;
          candidate = i;
          sigma = 1.0;
        } else if (below > options.feasibilityTolerance * (1.0 + std::abs(p.lower[i])) &&
                   below > worst) {
          worst = below;
          candidate = i;
          sigma = -1.0;
        }
      }
      if (!ignoreRows && m_ > 0) {
        // A x as one product by columns (A is column-major): a row's dot product would stride.
        rowValues_.noalias() = p.A * x_;
        for (int j = 0; j < m_; ++j) {
          if (inE_[j]) continue;
          const double violation = rowValues_[j] - p.b[j];
          if (!(violation > options.feasibilityTolerance * (1.0 + std::abs(p.b[j])))) continue;
          const double scaled = violation * rowInverseNorm(p, j);
          if (scaled > worst) {
            worst = scaled;
            candidate = n_ + j;
            sigma = 1.0;
          }
        }
      }
      if (candidate < 0) {
        // When the KKT residual shows round-off the incremental steps accumulated (large on
        // ill-conditioned H), re-solve on the final working set from the factors, then check
        // once more.
        if (!refined) {
          if (!kktResidualAtRoundOff(p)) solveEqualityProblem(p);
          refined = true;
          continue;
        }
        if (!ignoreRows && !equalitiesHold(p)) return QpStatus::Infeasible;
        return QpStatus::Optimal;
      }
      const StepResult step = addConstraint(p, candidate, sigma, /*mayRefine=*/!refined);
      if (step == StepResult::NeedsRefinement) {
        solveEqualityProblem(p);
        refined = true;
        continue;
      }
      refined = false;
      if (step == StepResult::Infeasible) return QpStatus::Infeasible;
      if (step == StepResult::IterationLimit) return QpStatus::IterationLimit;
      if (step == StepResult::NotPositiveDefinite) return QpStatus::NotPositiveDefinite;
    }
  }

  /// 1 / ‖row j of A‖ (0 for a zero row), formed once per solve.
  double rowInverseNorm(const QpProblem& p, int j) {
    if (invNorm_[j] < 0.0) {
      double sum = 0.0;
      for (int i = 0; i < n_; ++i) sum += p.A(j, i) * p.A(j, i);
      const double norm = std::sqrt(sum);
      invNorm_[j] = norm > 0.0 ? 1.0 / norm : 0.0;
    }
    return invNorm_[j];
  }

  bool equalitiesHold(const QpProblem& p) const {
    for (int k = 0; k < p_; ++k)
      if (std::abs(p.C.row(k).dot(x_) - p.d[k]) > 1e-9 * (1.0 + std::abs(p.d[k]))) return false;
    return true;
  }

  enum class StepResult { Added, Infeasible, NeedsRefinement, IterationLimit, NotPositiveDefinite };

  /// GI's step for one violated constraint: repeated partial steps (dropping blocking
  /// constraints) until a full step makes it active. A constraint that looks impossible to add
  /// before any step was taken is first re-checked on a refined solution (`mayRefine`): at a
  /// degenerate vertex of an ill-conditioned problem, round-off alone can make a constraint
  /// through that vertex look violated.
  StepResult addConstraint(const QpProblem& p, int candidate, double sigma, bool mayRefine) {
    const bool isRow = candidate >= n_;
    const int row = candidate - n_;
    double multiplier = 0.0;  // the candidate's own multiplier, grown by each step
    while (true) {
      if (++iterations_ > maxIterations_) return StepResult::IterationLimit;
      // v = L⁻¹ n_F for the candidate's normal restricted to the free variables.
      if (isRow) {
        for (int k = 0; k < nF_; ++k) v_[k] = p.A(row, freeIdx_[k]);
      } else {
        v_.head(nF_).setZero();
        v_[pos_[candidate]] = sigma;
      }
      solveLower(v_.head(nF_));
      // u = Qᵀ v, w = v − Q u (the part not explained by active rows), z_F = −L⁻ᵀ w, r = −R⁻¹ u.
      u_.head(q_).noalias() = Q_.topLeftCorner(nF_, q_).transpose() * v_.head(nF_);
      w_.head(nF_) = v_.head(nF_);
      w_.head(nF_).noalias() -= Q_.topLeftCorner(nF_, q_) * u_.head(q_);
      const double wNorm2 = w_.head(nF_).squaredNorm();
      const bool dependent = wNorm2 <= square(options.dependencyTolerance) *
                                           std::max(v_.head(nF_).squaredNorm(), 1e-300);
      if (dependent) {
        z_.head(nF_).setZero();
      } else {
        z_.head(nF_) = -w_.head(nF_);
        solveLowerTransposed(z_.head(nF_));
      }
      r_.head(q_) = -u_.head(q_);
      upperR().solveInPlace(r_.head(q_));
      // Dual direction of the fixed bounds' multipliers: ρ_i = −σ_i (H_iF z_F + (A_Eᵀ r)_i + n_i).
      double scale = 1.0;
      for (int e = 0; e < q_; ++e) scale = std::max(scale, std::abs(r_[e]));
      for (int i = 0; i < n_; ++i) {
        if (state_[i] != BoundState::Lower && state_[i] != BoundState::Upper) continue;
        double g = isRow ? p.A(row, i) : 0.0;
        for (int k = 0; k < nF_; ++k) g += p.H(freeIdx_[k], i) * z_[k];  // symmetric: contiguous
        for (int e = 0; e < q_; ++e) g += rowCoefficient(p, e, i) * r_[e];
        rho_[i] = -boundSign(i) * g;
        scale = std::max(scale, std::abs(rho_[i]));
      }
      // Step lengths: t1 keeps the active multipliers non-negative, t2 satisfies the candidate.
      const double inf = std::numeric_limits<double>::infinity();
      const double tiny = 1e-13 * scale;
      double t1 = inf;
      int blockRow = -1, blockVar = -1;
      for (int e = 0; e < q_; ++e)
        if (rowOf_[e] >= p_ && r_[e] < -tiny) {
          const double t = lambda_[e] / -r_[e];
          if (t < t1) {
            t1 = t;
            blockRow = e;
            blockVar = -1;
          }
        }
      for (int i = 0; i < n_; ++i)
        if ((state_[i] == BoundState::Lower || state_[i] == BoundState::Upper) && rho_[i] < -tiny) {
          const double t = boundMultipliers_[i] / -rho_[i];
          if (t < t1) {
            t1 = t;
            blockVar = i;
            blockRow = -1;
          }
        }
      const double violation =
          isRow ? p.A.row(row).dot(x_) - p.b[row]
                : sigma * (x_[candidate] - (sigma > 0 ? p.upper[candidate] : p.lower[candidate]));
      const double t2 = dependent ? inf : std::max(violation, 0.0) / wNorm2;  // nᵀz = −‖w‖²
      if (t1 == inf && t2 == inf)
        return mayRefine && multiplier == 0.0 ? StepResult::NeedsRefinement
                                              : StepResult::Infeasible;
      const bool full = t2 <= t1;
      // Neither a full step nor a blocking constraint: t2 is NaN, which only non-finite data
      // (H is not checked before solving) produces; a numerical failure, reported as such.
      if (!full && blockRow < 0 && blockVar < 0) return StepResult::NotPositiveDefinite;
      const double t = full ? t2 : t1;
      // Move.
      residualCurrent_ = false;
      for (int k = 0; k < nF_; ++k) x_[freeIdx_[k]] += t * z_[k];
      for (int e = 0; e < q_; ++e) lambda_[e] += t * r_[e];
      for (int i = 0; i < n_; ++i)
        if (state_[i] == BoundState::Lower || state_[i] == BoundState::Upper)
          boundMultipliers_[i] += t * rho_[i];
      multiplier += t;
      if (full) {
        if (isRow) {
          appendRow(p, p_ + row, multiplier);
        } else {
          x_[candidate] = sigma > 0 ? p.upper[candidate] : p.lower[candidate];
          if (!fixVariable(sigma > 0 ? BoundState::Upper : BoundState::Lower, candidate))
            return StepResult::NotPositiveDefinite;
          boundMultipliers_[candidate] = multiplier;
        }
        return StepResult::Added;
      }
      // Partial step: the blocking constraint's multiplier reached zero; drop it and retry.
      if (blockRow >= 0)
        removeRow(blockRow);
      else if (!freeVariable(p, blockVar))
        return StepResult::NotPositiveDefinite;
      mayRefine = false;
    }
  }
};
static_assert(QpBackend<ActiveSet>);

}  // namespace retarget
