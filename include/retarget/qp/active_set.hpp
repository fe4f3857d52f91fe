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

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "retarget/qp/backend.hpp"
#include "retarget/qp/detail/warm_start.hpp"

namespace retarget {

struct ActiveSetOptions {
  int maxIterations = 0;                // 0: 10 · (n + rows) + 100
  double feasibilityTolerance = 1e-11;  // constraint violation accepted, × (1 + |rhs|)
  double dependencyTolerance = 1e-12;   // relative size of a direction treated as zero
  bool warmStart = true;
};

class ActiveSet {
 public:
  static constexpr bool enforcesInequalities = true;

  using Options = ActiveSetOptions;

  ActiveSet() = default;
  explicit ActiveSet(int variables, int inequalities = 0, int equalities = 0, Options options = {})
      : options(options) {
    reserve(variables, inequalities, equalities);
  }

  /// Sizes every buffer (allocates); solve() then allocates nothing for problems of this size.
  /// (A problem of another size makes solve() re-reserve, which allocates.)
  void reserve(int variables, int inequalities, int equalities) {
    n_ = variables;
    m_ = inequalities;
    p_ = equalities;
    const int q = p_ + std::min(m_, n_) + 1;
    L_.setZero(n_, n_);
    W_.setZero(n_, q);
    Q_.setZero(n_, q);
    R_.setZero(q, q);
    x_.setZero(n_);
    nu_.setZero(n_);
    v_.setZero(n_);
    w_.setZero(n_);
    z_.setZero(n_);
    rho_.setZero(n_);
    tmp_.setZero(std::max(n_, q));
    u_.setZero(q);
    dl_.setZero(q);
    rhsC_.setZero(q);
    baseC_.setZero(q);
    dx_.setZero(n_);
    rhsA_.setZero(n_);
    baseA_.setZero(n_);
    residual_.setZero(n_);
    r_.setZero(q);
    lambda_.setZero(q);
    rowOf_.assign(static_cast<std::size_t>(q), 0);
    freeIdx_.assign(static_cast<std::size_t>(n_), 0);
    nonzero_.assign(static_cast<std::size_t>(n_), 0);
    pos_.assign(static_cast<std::size_t>(n_), -1);
    state_.assign(static_cast<std::size_t>(n_), BoundState::Free);
    inE_.assign(static_cast<std::size_t>(m_), 0);
    invNorm_.setZero(m_);
    invDiagonal_.setZero(n_);
    warmState_.assign(static_cast<std::size_t>(n_), BoundState::Free);
    warmRow_.assign(static_cast<std::size_t>(m_), 0);
    haveWarm_ = false;
  }

  /// Forgets the previous active set: the next solve starts cold.
  void resetWarmStart() { haveWarm_ = false; }

  /// Factorisations from scratch in the last solve: 1 when the warm start held (or a cold
  /// solve), 2–3 when the previous active set had to be pruned or dropped.
  int starts() const { return starts_; }
  /// Constraints of the warm working set dropped (by factor updates) in the last solve.
  int prunes() const { return prunes_; }

  QpStatus solve(const QpProblem& problem, QpSolution& solution) noexcept {
    const QpStatus status = solveImpl(problem, solution);
    solution.status = status;
    solution.iterations = iterations_;
    return status;
  }

  Options options;

 private:
  // View of the factor R (W = Q R); L (H_FF = L Lᵀ) has its own solves below.
  auto upperR() { return R_.topLeftCorner(q_, q_).triangularView<Eigen::Upper>(); }

  // ---------------------------------------------------------------- set-up and entry
  QpStatus solveImpl(const QpProblem& p, QpSolution& s) noexcept {
    iterations_ = 0;
    starts_ = 0;
    prunes_ = 0;
    // A problem of another size than reserved re-reserves: that allocates, as set-up work does.
    if (p.variables() != n_ || p.inequalities() != m_ || p.equalities() != p_)
      reserve(p.variables(), p.inequalities(), p.equalities());
    if (!inputsFinite(p)) return fail(p, s, QpStatus::NonFiniteInput);
    for (int i = 0; i < n_; ++i)
      if (p.lower[i] > p.upper[i]) return fail(p, s, QpStatus::InvalidBounds);
    for (int j = 0; j < m_; ++j) {
      const double norm = p.A.row(j).norm();
      invNorm_[j] = norm > 0.0 ? 1.0 / norm : 0.0;
    }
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

  /// A sum is finite exactly when every term is finite (NaN and ±∞ propagate), short of
  /// overflow, which is reported too; one vectorised pass per matrix instead of a test per entry.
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
    // through a factor update (a freed variable is one forward substitution, a removed row a QR
    // rebuild) and re-solve on the same factors, until none is negative. Each round is O(n²),
    // where refactoring from scratch would be O(n³).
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
        if ((state_[i] == BoundState::Lower || state_[i] == BoundState::Upper) && nu_[i] < worst) {
          worst = nu_[i];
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
        nu_[i] = std::max(nu_[i], 0.0);
    return StartResult::DualFeasible;
  }

  double lambdaScale() const {
    double s = 0.0;
    for (int e = 0; e < q_; ++e) s = std::max(s, std::abs(lambda_[e]));
    for (int i = 0; i < n_; ++i)
      if (state_[i] != BoundState::Free) s = std::max(s, std::abs(nu_[i]));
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
      if (!ignoreRows)
        for (int j = 0; j < m_; ++j) {
          if (inE_[j]) continue;
          const double violation = p.A.row(j).dot(x_) - p.b[j];
          const double scaled = violation * invNorm_[j];
          if (violation > options.feasibilityTolerance * (1.0 + std::abs(p.b[j])) &&
              scaled > worst) {
            worst = scaled;
            candidate = n_ + j;
            sigma = 1.0;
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
      // Dual direction of the fixed bounds: ρ_i = −σ_i (H_iF z_F + (A_Eᵀ r)_i + n_i).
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
          const double t = nu_[i] / -rho_[i];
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
        if (state_[i] == BoundState::Lower || state_[i] == BoundState::Upper) nu_[i] += t * rho_[i];
      multiplier += t;
      if (full) {
        if (isRow) {
          appendRow(p, p_ + row, multiplier);
        } else {
          x_[candidate] = sigma > 0 ? p.upper[candidate] : p.lower[candidate];
          if (!fixVariable(p, candidate, sigma > 0 ? BoundState::Upper : BoundState::Lower))
            return StepResult::NotPositiveDefinite;
          nu_[candidate] = multiplier;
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

  // ---------------------------------------------------------------- linear algebra
  static double square(double a) { return a * a; }

  // Triangular solves with L (nF_ × nF_, column-major), by columns: Eigen's general
  // triangular solver works in panels of 8 with a matrix-vector product per panel, which at the
  // sizes here (20–40) cost more than the arithmetic (17 % of a retargeting step, measured).
  // By columns, the forward solve is an axpy and the transposed one a dot product, both on
  // contiguous memory.
  /// x ← L⁻¹ x (x has the size of the free set, or fewer leading entries).
  template <class Vector>
  void solveLower(Vector&& x) const noexcept {
    const int n = static_cast<int>(x.size());
    double* xs = x.data();
    for (int j = 0; j < n; ++j) {
      const double xj = xs[j] * invDiagonal_[j];
      xs[j] = xj;
      if (xj == 0.0) continue;
      const double* column = L_.col(j).data();
      for (int i = j + 1; i < n; ++i) xs[i] -= xj * column[i];
    }
  }
  /// x ← L⁻ᵀ x, by rows of L: x_j is final once the rows below it are applied, and row j then
  /// updates every x_i, i < j, independently. The column form (one dot product per x_j) waits
  /// on each dot product's horizontal sum in turn, measured twice as slow as the forward solve.
  /// Two rows per pass: rows j − 1 and j of a column of L are adjacent in memory, and each x_i
  /// is loaded and stored once for both.
  template <class Vector>
  void solveLowerTransposed(Vector&& x) const noexcept {
    const int n = static_cast<int>(x.size());
    const Eigen::Index stride = L_.outerStride();
    double* xs = x.data();
    int j = n - 1;
    for (; j >= 1; j -= 2) {
      const double* row =
          L_.data() + j;  // L(j, i) = row[i · stride], L(j − 1, i) = row[i · stride − 1]
      const double xj = xs[j] * invDiagonal_[j];
      xs[j] = xj;
      const double xp = (xs[j - 1] - row[(j - 1) * stride] * xj) * invDiagonal_[j - 1];
      xs[j - 1] = xp;
      if (xj == 0.0 && xp == 0.0) continue;
      for (int i = 0; i < j - 1; ++i) {
        const double* l = row + i * stride;
        xs[i] = (xs[i] - l[0] * xj) - l[-1] * xp;  // the one-row order: the same rounding
      }
    }
    if (j == 0) xs[0] *= invDiagonal_[0];
  }

  double boundSign(int i) const { return state_[i] == BoundState::Upper ? 1.0 : -1.0; }

  /// Coefficient of variable i in active row e (an equality row or an inequality row).
  double rowCoefficient(const QpProblem& p, int e, int i) const {
    const int r = rowOf_[e];
    return r < p_ ? p.C(r, i) : p.A(r - p_, i);
  }

  /// L Lᵀ = H_FF, factored in place in L's storage, by columns (left-looking: column j takes one
  /// axpy per earlier column k with L(j, k) ≠ 0), on contiguous memory. Exact zeros are skipped:
  /// the free variables are taken in decreasing index order, which for a retargeting problem
  /// (columns numbered root first) is leaves first, and then H_FF, whose pattern is the tree's (a
  /// joint couples with its ancestors and descendants only), factors without fill-in — most L(j, k)
  /// are exactly zero.
  /// The columns are kept unscaled while factoring (U(:, k) = d_k L(:, k), so that
  /// L(j, k) L(i, k) = U(j, k) U(i, k) / d_k²) and scaled in a last pass: the next column then
  /// waits on one division per column instead of a square root, a division and the scaling.
  bool factorFree(const QpProblem& p) {
    const int n = nF_;
    for (int c = 0; c < n; ++c) {
      const double* h = p.H.col(freeIdx_[c]).data();  // symmetric: column, not row
      double* l = L_.col(c).data();
      for (int a = c; a < n; ++a) l[a] = h[freeIdx_[a]];
    }
    int* nonzero = nonzero_.data();
    double* inverseSquare = invDiagonal_.data();  // 1 / d_k² while factoring
    for (int j = 0; j < n; ++j) {
      double* cj = L_.col(j).data();
      int count = 0;
      for (int k = 0; k < j; ++k)
        if (L_(j, k) != 0.0) nonzero[count++] = k;
      // Two columns per pass: half the loads and stores of column j.
      int t = 0;
      for (; t + 1 < count; t += 2) {
        const int k0 = nonzero[t], k1 = nonzero[t + 1];
        const double* c0 = L_.col(k0).data();
        const double* c1 = L_.col(k1).data();
        const double l0 = c0[j] * inverseSquare[k0], l1 = c1[j] * inverseSquare[k1];
        for (int i = j; i < n; ++i) cj[i] -= l0 * c0[i] + l1 * c1[i];
      }
      if (t < count) {
        const int k0 = nonzero[t];
        const double* c0 = L_.col(k0).data();
        const double l0 = c0[j] * inverseSquare[k0];
        for (int i = j; i < n; ++i) cj[i] -= l0 * c0[i];
      }
      const double d2 = cj[j];
      if (!(d2 > 0.0) || !std::isfinite(d2)) return false;
      inverseSquare[j] = 1.0 / d2;
    }
    for (int j = 0; j < n; ++j) {
      double* cj = L_.col(j).data();
      const double inverse = std::sqrt(inverseSquare[j]);
      cj[j] *= inverse;  // d_j² / d_j
      invDiagonal_[j] = inverse;
      for (int i = j + 1; i < n; ++i) cj[i] *= inverse;
    }
    return true;
  }

  /// W column c = L⁻¹ (row e restricted to F).
  void computeWColumn(const QpProblem& p, int c) {
    for (int k = 0; k < nF_; ++k) W_(k, c) = rowCoefficient(p, c, freeIdx_[k]);
    solveLower(W_.col(c).head(nF_));
  }

  /// Gram–Schmidt of W column c against Q's first c columns, twice ("twice is enough").
  /// Returns false when the column is (numerically) dependent on them.
  bool orthonormalizeColumn(int c) {
    const double original = W_.col(c).head(nF_).norm();
    Q_.col(c).head(nF_) = W_.col(c).head(nF_);
    R_.col(c).head(c + 1).setZero();
    for (int pass = 0; pass < 2; ++pass) {
      tmp_.head(c).noalias() = Q_.topLeftCorner(nF_, c).transpose() * Q_.col(c).head(nF_);
      Q_.col(c).head(nF_).noalias() -= Q_.topLeftCorner(nF_, c) * tmp_.head(c);
      R_.col(c).head(c) += tmp_.head(c);
    }
    const double norm = Q_.col(c).head(nF_).norm();
    if (!(norm > options.dependencyTolerance * original) || original == 0.0) return false;
    R_(c, c) = norm;
    Q_.col(c).head(nF_) /= norm;
    return true;
  }

  /// Adds row r (equality r < p_, inequality p_ + j) to the working set if it is independent of
  /// the active rows over the free variables (used at start, where dependent rows are skipped).
  void tryAppendRow(const QpProblem& p, int r) {
    rowOf_[q_] = r;
    computeWColumn(p, q_);
    if (!orthonormalizeColumn(q_)) return;
    lambda_[q_] = 0.0;
    if (r >= p_) inE_[r - p_] = 1;
    ++q_;
  }

  /// Adds inequality row r (already known independent) with its multiplier.
  void appendRow(const QpProblem& p, int r, double multiplier) {
    rowOf_[q_] = r;
    computeWColumn(p, q_);
    if (!orthonormalizeColumn(q_)) return;  // cannot happen after a non-dependent step
    lambda_[q_] = multiplier;
    inE_[r - p_] = 1;
    ++q_;
  }

  void removeRow(int e) {
    if (rowOf_[e] >= p_) inE_[rowOf_[e] - p_] = 0;
    for (int c = e; c + 1 < q_; ++c) {
      rowOf_[c] = rowOf_[c + 1];
      lambda_[c] = lambda_[c + 1];
      W_.col(c).head(nF_) = W_.col(c + 1).head(nF_);
    }
    --q_;
    rebuildQR(e);
  }

  /// Re-orthonormalises W from column `from` on; a column that became dependent is dropped.
  void rebuildQR(int from) {
    for (int c = from; c < q_; ++c) {
      if (orthonormalizeColumn(c)) continue;
      removeRowNoRebuild(c);
      --c;
    }
  }
  void removeRowNoRebuild(int e) {
    if (rowOf_[e] >= p_) inE_[rowOf_[e] - p_] = 0;
    for (int c = e; c + 1 < q_; ++c) {
      rowOf_[c] = rowOf_[c + 1];
      lambda_[c] = lambda_[c + 1];
      W_.col(c).head(nF_) = W_.col(c + 1).head(nF_);
    }
    --q_;
  }

  /// Variable i leaves the free set: delete its row and column from L, then a rank-one update
  /// of the trailing block restores L Lᵀ = H_FF (always stable, unlike a downdate).
  bool fixVariable(const QpProblem& p, int i, BoundState state) {
    const int k = pos_[i];
    const int n = nF_;
    for (int r = k + 1; r < n; ++r) tmp_[r - k - 1] = L_(r, k);
    for (int c = 0; c < k; ++c)
      for (int r = k; r + 1 < n; ++r) L_(r, c) = L_(r + 1, c);
    for (int c = k; c + 1 < n; ++c) {
      for (int r = c; r + 1 < n; ++r) L_(r, c) = L_(r + 1, c + 1);
      invDiagonal_[c] = invDiagonal_[c + 1];
    }
    // The update vector is the removed column, nonzero on the variable's ancestors only (leaves
    // first), and each rotation fills it with the structure of column j, again ancestors: a zero
    // entry is an identity rotation (cs = 1, sn = 0), skipped, so the update walks the path to
    // the root instead of the whole trailing block. sqrt instead of hypot: the entries are
    // square roots of finite H entries, far from overflow, and hypot's care costs 20–40 ns.
    for (int j = k; j + 1 < n; ++j) {
      const double a = tmp_[j - k];
      if (a == 0.0) continue;
      const double ljj = L_(j, j);
      const double rr = std::sqrt(ljj * ljj + a * a), inverse = 1.0 / ljj;
      const double cs = rr * inverse, sn = a * inverse, csInverse = ljj / rr;
      L_(j, j) = rr;
      invDiagonal_[j] = 1.0 / rr;
      double* lj = L_.col(j).data();
      double* t = tmp_.data();  // t[r - k] pairs with row r
      for (int r = j + 1; r + 1 < n; ++r) {
        const double l = (lj[r] + sn * t[r - k]) * csInverse;
        lj[r] = l;
        t[r - k] = cs * t[r - k] - sn * l;
      }
    }
    for (int t = k; t + 1 < n; ++t) {
      freeIdx_[t] = freeIdx_[t + 1];
      pos_[freeIdx_[t]] = t;
    }
    --nF_;
    pos_[i] = -1;
    state_[i] = state;
    for (int c = 0; c < q_; ++c) computeWColumn(p, c);
    rebuildQR(0);
    return true;
  }

  /// Variable i joins the free set, appended last: one forward substitution extends L.
  bool freeVariable(const QpProblem& p, int i) {
    const int k = nF_;
    for (int t = 0; t < k; ++t) tmp_[t] = p.H(freeIdx_[t], i);
    solveLower(tmp_.head(k));
    const double d2 = p.H(i, i) - tmp_.head(k).squaredNorm();
    if (!(d2 > 0.0)) return false;
    const double d = std::sqrt(d2);
    L_.row(k).head(k) = tmp_.head(k).transpose();
    L_(k, k) = d;
    invDiagonal_[k] = 1.0 / d;
    freeIdx_[k] = i;
    pos_[i] = k;
    ++nF_;
    state_[i] = BoundState::Free;
    nu_[i] = 0.0;
    // W gains a row: W(k, c) = (a_{c,i} − l · W(0..k−1, c)) / d.
    for (int c = 0; c < q_; ++c)
      W_(k, c) = (rowCoefficient(p, c, i) - tmp_.head(k).dot(W_.col(c).head(k))) / d;
    rebuildQR(0);
    return true;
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
      nu_[j] = boundMultiplier(j);
    }
    residualCurrent_ = false;  // stale on F'
    incrementalPrunes_ = true;
    return true;
  }

  /// Solves H_FF x + A_EFᵀ λ = a, A_EF x = c with the current factors (range-space form):
  /// v = L⁻¹a, λ = R⁻¹R⁻ᵀ(Wᵀv − c), x = L⁻ᵀ(v − Wλ). Reads a (rhsA_) and c (rhsC_), writes
  /// x (dx_) and λ (dl_).
  void solveKkt() {
    v_.head(nF_) = rhsA_.head(nF_);
    solveLower(v_.head(nF_));
    if (q_ == 0) {  // bounds only (the usual retargeting tick): x = L⁻ᵀ L⁻¹ a
      dx_.head(nF_) = v_.head(nF_);
      solveLowerTransposed(dx_.head(nF_));
      return;
    }
    dl_.head(q_).noalias() = W_.topLeftCorner(nF_, q_).transpose() * v_.head(nF_);
    dl_.head(q_) -= rhsC_.head(q_);
    R_.topLeftCorner(q_, q_).transpose().triangularView<Eigen::Lower>().solveInPlace(dl_.head(q_));
    upperR().solveInPlace(dl_.head(q_));
    dx_.head(nF_) = v_.head(nF_);
    dx_.head(nF_).noalias() -= W_.topLeftCorner(nF_, q_) * dl_.head(q_);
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
    for (int e = 0; e < q_; ++e) baseC_[e] = rowRhs(p, e) - rowDot(p, e, x_);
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
      for (int e = 0; e < q_; ++e) {
        rhsC_[e] = rowRhs(p, e) - rowDot(p, e, x_);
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
    for (int e = 0; e < q_; ++e) {
      scale = std::max(scale, 1.0 + std::abs(rowRhs(p, e)));
      worst = std::max(worst, std::abs(rowRhs(p, e) - rowDot(p, e, x_)));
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
    for (int e = 0; e < q_; ++e) {
      const int r = rowOf_[e];
      if (r < p_)
        residual_.noalias() += lambda_[e] * p.C.row(r).transpose();
      else
        residual_.noalias() += lambda_[e] * p.A.row(r - p_).transpose();
    }
    return hx;
  }

  double rowRhs(const QpProblem& p, int e) const {
    const int r = rowOf_[e];
    return r < p_ ? p.d[r] : p.b[r - p_];
  }
  double rowDot(const QpProblem& p, int e, const Eigen::VectorXd& x) const {
    const int r = rowOf_[e];
    return r < p_ ? p.C.row(r).dot(x) : p.A.row(r - p_).dot(x);
  }

  /// ν_i = −σ_i (H x + g + A_Eᵀ λ)_i for each fixed variable.
  void computeBoundMultipliers(const QpProblem& p) {
    if (!residualCurrent_) stationarityResidual(p);
    for (int i = 0; i < n_; ++i) nu_[i] = state_[i] == BoundState::Free ? 0.0 : boundMultiplier(i);
  }
  /// ν_i of a fixed variable from the current residual: −σ_i r_i for an active bound, −r_i for a
  /// variable fixed by lower == upper.
  double boundMultiplier(int i) const {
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
    // z = −(H x + g + Aᵀλ + Cᵀμ) on fixed variables, 0 on free ones (stationarity, exactly);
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

  int n_ = 0, m_ = 0, p_ = 0, starts_ = 0, prunes_ = 0;
  int nF_ = 0, q_ = 0;
  int iterations_ = 0, maxIterations_ = 0;
  Eigen::MatrixXd L_, W_, Q_, R_;
  Eigen::VectorXd x_, nu_, v_, w_, z_, rho_, tmp_, u_, r_, lambda_, invNorm_;
  Eigen::VectorXd invDiagonal_;  // 1 / L(j, j): the solves multiply instead of divide
  Eigen::VectorXd rhsA_, rhsC_, baseA_, baseC_, dx_, dl_;  // KKT solves and refinement
  Eigen::VectorXd residual_;
  bool residualCurrent_ = false;    // residual_ matches the current x_ and λ
  bool incrementalPrunes_ = false;  // start() pruned bounds by pruneBound, unchecked
  std::vector<int> rowOf_, freeIdx_, pos_;
  std::vector<int> nonzero_;  // factorFree: the columns k < j with L(j, k) ≠ 0
  std::vector<BoundState> state_, warmState_;
  std::vector<char> inE_, warmRow_;
  bool haveWarm_ = false;
};
static_assert(QpBackend<ActiveSet>);

}  // namespace retarget
