// The QP backends. ActiveSet is checked by optimality residuals (KKT), not stored answers, on
// random problems up to condition 1e8; against brute-force enumeration of active sets for
// n ≤ 6; warm against cold; on infeasible and degenerate sets; and for zero heap allocations.
// TreeActiveSet is checked the same ways on random tree problems, through their dense form,
// which is itself checked against the tree's cost evaluated body by body.

#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <Eigen/Dense>
#include <cstdint>

#include "allocation_counter.hpp"
#include "qp_problems.hpp"
#include "retarget/qp/active_set.hpp"
#include "retarget/qp/damped_least_squares.hpp"
#include "retarget/qp/tree_active_set.hpp"

using namespace retarget;

namespace {

struct Kkt {
  double stationarity = 0, primal = 0, dual = 0, complementarity = 0;
  double worst() const { return std::max({stationarity, primal, dual, complementarity}); }
};

/// KKT residuals in the sign convention of problem.hpp, scaled by the problem's magnitude.
Kkt kktResiduals(const QpProblem& p, const QpSolution& s) {
  Kkt k;
  const Eigen::VectorXd& x = s.x;
  const double scale =
      1.0 + p.g.cwiseAbs().maxCoeff() + p.H.cwiseAbs().maxCoeff() * x.cwiseAbs().maxCoeff();
  Eigen::VectorXd grad = p.H * x + p.g + p.A.transpose() * s.inequalityMultipliers +
                         p.C.transpose() * s.equalityMultipliers + s.boundMultipliers;
  k.stationarity = grad.cwiseAbs().maxCoeff() / scale;
  for (int i = 0; i < p.variables(); ++i) {
    k.primal = std::max({k.primal, p.lower[i] - x[i], x[i] - p.upper[i]});
    const double z = s.boundMultipliers[i];
    // z ≥ 0 only at the upper bound, ≤ 0 only at the lower bound.
    k.dual = std::max(k.dual, std::max(z, 0.0) * (std::isfinite(p.upper[i]) ? 0.0 : 1.0));
    k.dual = std::max(k.dual, std::max(-z, 0.0) * (std::isfinite(p.lower[i]) ? 0.0 : 1.0));
    if (z > 0)
      k.complementarity = std::max(k.complementarity, z * std::abs(p.upper[i] - x[i]) / scale);
    if (z < 0)
      k.complementarity = std::max(k.complementarity, -z * std::abs(x[i] - p.lower[i]) / scale);
  }
  for (int j = 0; j < p.inequalities(); ++j) {
    const double slack = p.A.row(j).dot(x) - p.b[j];
    k.primal = std::max(k.primal, slack);
    k.dual = std::max(k.dual, -s.inequalityMultipliers[j]);
    k.complementarity =
        std::max(k.complementarity, std::abs(s.inequalityMultipliers[j] * slack) / scale);
  }
  for (int e = 0; e < p.equalities(); ++e)
    k.primal = std::max(k.primal, std::abs(p.C.row(e).dot(x) - p.d[e]));
  return k;
}

std::mt19937_64 rngFromRapidCheck() {
  return std::mt19937_64(*rc::gen::arbitrary<std::uint64_t>());
}

test::QpShape randomShape(std::mt19937_64& rng, int minN, int maxN, int maxRows) {
  test::QpShape s;
  s.n = minN + int(uniformUnit(rng) * (maxN - minN + 1));
  s.inequalities = int(uniformUnit(rng) * (maxRows + 1));
  s.equalities = uniformUnit(rng) < 0.3 ? int(uniformUnit(rng) * 3) : 0;
  const double conditions[] = {1.0, 1e2, 1e4, 1e6, 1e8};
  s.condition = conditions[int(uniformUnit(rng) * 5)];
  s.pull = uniformIn(rng, 0.5, 4.0);
  s.infiniteBounds = uniformUnit(rng) < 0.3 ? 0.3 : 0.0;
  return s;
}

/// The exact optimum by enumeration: every choice of active bounds (none, lower, upper per
/// variable) and active rows; for each, solve the equality-constrained problem and keep the
/// feasible solution of least cost. Exponential (3ⁿ·2ᵐ systems); only for n ≤ 8 and few rows.
Eigen::VectorXd bruteForce(const QpProblem& p) {
  const int n = p.variables(), m = p.inequalities(), e = p.equalities();
  double best = std::numeric_limits<double>::infinity();
  Eigen::VectorXd bestX;
  int boundChoices = 1;
  for (int i = 0; i < n; ++i) boundChoices *= 3;
  for (int code = 0; code < boundChoices; ++code)
    for (int rows = 0; rows < (1 << m); ++rows) {
      std::vector<Eigen::VectorXd> normals;
      std::vector<double> rhs;
      int c = code;
      bool skip = false;
      for (int i = 0; i < n; ++i, c /= 3) {
        if (c % 3 == 0) continue;
        const double bound = c % 3 == 1 ? p.lower[i] : p.upper[i];
        if (!std::isfinite(bound)) skip = true;
        normals.push_back(Eigen::VectorXd::Unit(n, i));
        rhs.push_back(bound);
      }
      if (skip) continue;
      for (int j = 0; j < m; ++j)
        if (rows & (1 << j)) {
          normals.push_back(p.A.row(j).transpose());
          rhs.push_back(p.b[j]);
        }
      for (int k = 0; k < e; ++k) {
        normals.push_back(p.C.row(k).transpose());
        rhs.push_back(p.d[k]);
      }
      const int q = int(normals.size());
      if (q > n) continue;
      Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(n + q, n + q);
      Eigen::VectorXd r(n + q);
      kkt.topLeftCorner(n, n) = p.H;
      r.head(n) = -p.g;
      for (int a = 0; a < q; ++a) {
        kkt.block(0, n + a, n, 1) = normals[a];
        kkt.block(n + a, 0, 1, n) = normals[a].transpose();
        r[n + a] = rhs[a];
      }
      const Eigen::FullPivLU<Eigen::MatrixXd> lu(kkt);
      if (lu.rank() < n + q) continue;
      const Eigen::VectorXd x = lu.solve(r).head(n);
      const double tol = 1e-9;
      bool feasible =
          ((x - p.lower).array() >= -tol).all() && ((p.upper - x).array() >= -tol).all();
      if (m > 0) feasible = feasible && ((p.A * x - p.b).array() <= tol).all();
      if (e > 0) feasible = feasible && ((p.C * x - p.d).cwiseAbs().array() <= tol).all();
      if (!feasible) continue;
      const double cost = 0.5 * x.dot(p.H * x) + p.g.dot(x);
      if (cost < best) {
        best = cost;
        bestX = x;
      }
    }
  return bestX;
}

}  // namespace

TEST_CASE("ActiveSet: KKT conditions hold to 1e-9 on random problems", "[qp]") {
  rc::prop("random sizes 15–75, up to 20 rows, condition up to 1e8", [] {
    auto rng = rngFromRapidCheck();
    const test::QpShape shape = randomShape(rng, 15, 75, 20);
    const QpProblem p = test::randomQp(shape, rng);
    ActiveSet solver(shape.n, shape.inequalities, shape.equalities);
    QpSolution s(shape.n, shape.inequalities, shape.equalities);
    RC_ASSERT(solver.solve(p, s) == QpStatus::Optimal);
    const Kkt k = kktResiduals(p, s);
    RC_LOG() << "n=" << shape.n << " m=" << shape.inequalities << " cond=" << shape.condition
             << " kkt: " << k.stationarity << " " << k.primal << " " << k.dual << " "
             << k.complementarity;
    RC_ASSERT(k.worst() < 1e-9);
    int active = 0;
    for (const BoundState b : s.bounds) active += b != BoundState::Free;
    RC_TAG(active > shape.n / 5 ? "many active bounds" : "few active bounds");
  });
}

TEST_CASE("ActiveSet: equals brute-force enumeration for n ≤ 8", "[qp]") {
  rc::prop("same optimum as enumerating every active set", [] {
    auto rng = rngFromRapidCheck();
    test::QpShape shape = randomShape(rng, 1, 8, 3);
    shape.equalities = std::min(shape.equalities, 1);
    const QpProblem p = test::randomQp(shape, rng);
    ActiveSet solver(shape.n, shape.inequalities, shape.equalities);
    QpSolution s(shape.n, shape.inequalities, shape.equalities);
    RC_ASSERT(solver.solve(p, s) == QpStatus::Optimal);
    const Eigen::VectorXd expected = bruteForce(p);
    RC_ASSERT(expected.size() == shape.n);
    RC_ASSERT((s.x - expected).cwiseAbs().maxCoeff() <
              1e-7 * (1.0 + expected.cwiseAbs().maxCoeff()));
  });
}

TEST_CASE("ActiveSet: a warm-started solve equals a cold one", "[qp]") {
  rc::prop("a stream of nearby problems, warm vs fresh solver", [] {
    auto rng = rngFromRapidCheck();
    const test::QpShape shape = randomShape(rng, 15, 75, 20);
    QpProblem p = test::randomQp(shape, rng);
    ActiveSet warm(shape.n, shape.inequalities, shape.equalities);
    QpSolution sw(shape.n, shape.inequalities, shape.equalities), sc = sw;
    for (int tick = 0; tick < 5; ++tick) {
      // Drift as a control loop's problem does between ticks.
      for (int i = 0; i < shape.n; ++i) p.g[i] += uniformIn(rng, -0.05, 0.05);
      for (int j = 0; j < shape.inequalities; ++j) p.b[j] += uniformIn(rng, 0.0, 0.01);
      ActiveSet cold(shape.n, shape.inequalities, shape.equalities);
      RC_ASSERT(warm.solve(p, sw) == QpStatus::Optimal);
      RC_ASSERT(cold.solve(p, sc) == QpStatus::Optimal);
      RC_ASSERT(kktResiduals(p, sw).worst() < 1e-9);
      RC_ASSERT((sw.x - sc.x).cwiseAbs().maxCoeff() < 1e-7 * (1.0 + sc.x.cwiseAbs().maxCoeff()));
    }
  });
}

// Guards the factors on the balance step's shape of problem: a tree-patterned H, whose factor
// (leaves first) is sparse, so that the factorisation skips its zero columns and a fixed
// variable's update walks only the path to the root; and rows that lie on one branch and the
// root (a foot's) or on every variable (the CoM's), whose columns of W are as sparse and whose
// Gram–Schmidt takes one pass or two. A stream of such problems, solved warm and cold, must
// satisfy KKT and agree.
TEST_CASE("ActiveSet: tree-patterned problems with rows on a branch, warm and cold", "[qp][tree]") {
  rc::prop("tree H, branch and dense rows, drifting", [] {
    auto rng = rngFromRapidCheck();
    TreeQpProblem tree = test::randomTreeQp(2 + int(uniformUnit(rng) * 40), rng);
    const int n = tree.variables();
    const int m = int(uniformUnit(rng) * 9), e = int(uniformUnit(rng) * 5);
    // A point within the bounds that every row admits: the rows are built around it.
    Eigen::VectorXd feasible(n);
    for (int i = 0; i < n; ++i) {
      const double lo = tree.lower[i], hi = tree.upper[i];
      feasible[i] = std::isfinite(lo) && std::isfinite(hi) ? uniformIn(rng, lo, hi)
                    : std::isfinite(lo)                    ? lo + uniformUnit(rng)
                    : std::isfinite(hi)                    ? hi - uniformUnit(rng)
                                                           : uniformIn(rng, -1.0, 1.0);
    }
    const auto randomRow = [&] {
      Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(n);
      if (uniformUnit(rng) < 0.3) {
        for (int i = 0; i < n; ++i) row[i] = uniformIn(rng, -1.0, 1.0);
        return row;
      }
      // A branch: the columns from a random body up to the root, and the root's own.
      for (int b = int(uniformUnit(rng) * tree.bodies()); b > 0; b = tree.parent[b])
        if (tree.column[b] >= 0) row[tree.column[b]] = uniformIn(rng, -1.0, 1.0);
      if (tree.rootColumn >= 0)
        for (int k = 0; k < 3; ++k) row[tree.rootColumn + k] = uniformIn(rng, -1.0, 1.0);
      return row;
    };
    Eigen::MatrixXd A(m, n), C(e, n);
    Eigen::VectorXd slack(m);
    for (int j = 0; j < m; ++j) {
      A.row(j) = randomRow();
      slack[j] = uniformUnit(rng) < 0.25 ? 0.0 : uniformIn(rng, 0.0, 0.5);
    }
    for (int k = 0; k < e; ++k) C.row(k) = randomRow();
    ActiveSet warm(n, m, e);
    QpSolution sw(n, m, e), sc(n, m, e);
    for (int tick = 0; tick < 5; ++tick) {
      if (tick > 0)  // the targets drift, as between a control loop's ticks
        for (int b = 0; b < tree.bodies(); ++b) tree.target.col(b) += randomUnitVector(rng);
      const QpProblem d = tree.toDense();
      QpProblem p(n, m, e);
      p.H = d.H;
      p.g = d.g;
      p.lower = d.lower;
      p.upper = d.upper;
      p.A = A;
      p.b = A * feasible + slack;
      p.C = C;
      p.d = C * feasible;
      ActiveSet cold(n, m, e);
      RC_ASSERT(warm.solve(p, sw) == QpStatus::Optimal);
      RC_ASSERT(cold.solve(p, sc) == QpStatus::Optimal);
      RC_ASSERT(kktResiduals(p, sw).worst() < 1e-9);
      RC_ASSERT(kktResiduals(p, sc).worst() < 1e-9);
      RC_ASSERT((sw.x - sc.x).cwiseAbs().maxCoeff() < 1e-7 * (1.0 + sc.x.cwiseAbs().maxCoeff()));
    }
  });
}

TEST_CASE("ActiveSet: nearly dependent rows keep the range-space basis orthonormal", "[qp]") {
  // Guards Gram–Schmidt's second pass. Two held feet's rows are nearly dependent while the
  // knees are nearly straight (a column of W then keeps 1e-3 to 1e-7 of its norm against the
  // others); one pass leaves Q far from orthogonal there, which the equality solve's iterative
  // refinement hides from the KKT residual. Rows here: k random, then k that are combinations
  // of them plus a part of relative size δ, as equalities, with random inequalities; cold and
  // warm over drifting ticks. Measured: |QᵀQ − I| at most 2.0e-15 over 700 cases; with one
  // pass always, up to 9e-11, 2.4e-7 and 4.3e-4 at δ = 1e-3, 1e-5 and 1e-7, above 1e-13 on
  // most cases.
  rc::prop("nearly dependent equality rows", [] {
    auto rng = rngFromRapidCheck();
    test::QpShape shape;
    shape.n = 12 + int(uniformUnit(rng) * 30);
    shape.inequalities = int(uniformUnit(rng) * 10);
    const int k = 1 + int(uniformUnit(rng) * 4);
    shape.equalities = 2 * k;
    const double conditions[] = {1.0, 1e2, 1e4};
    shape.condition = conditions[int(uniformUnit(rng) * 3)];
    const double deltas[] = {1e-3, 1e-5, 1e-7};
    const double delta = deltas[int(uniformUnit(rng) * 3)];
    QpProblem p = test::randomQp(shape, rng);
    // The feasible point the rows were built around: the equality rows' right sides are kept
    // consistent by solving for them at a point that satisfies the bounds.
    const Eigen::VectorXd inside = (p.lower.cwiseMax(-1e3) + p.upper.cwiseMin(1e3)) / 2;
    for (int r = 0; r < k; ++r) {
      Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(shape.n);
      for (int j = 0; j < k; ++j) row += uniformIn(rng, -1.0, 1.0) * p.C.row(j);
      for (int i = 0; i < shape.n; ++i) row[i] += delta * row.norm() * uniformIn(rng, -1.0, 1.0);
      p.C.row(k + r) = row;
    }
    p.d = p.C * inside;
    for (int j = 0; j < shape.inequalities; ++j)
      p.b[j] = p.A.row(j).dot(inside) + uniformIn(rng, 0.0, 0.5);
    // KKT, with the stationarity residual measured against the size of the rows' terms in it:
    // nearly dependent rows take multipliers of order 1/δ, and the residual's round-off with
    // them (measured: at most 4.6e-14 over 4500 cases, the primal residual of δ = 1e-3).
    const auto settled = [&](const QpSolution& s) {
      Kkt k = kktResiduals(p, s);
      const double scale =
          1.0 + p.g.cwiseAbs().maxCoeff() + p.H.cwiseAbs().maxCoeff() * s.x.cwiseAbs().maxCoeff();
      Eigen::VectorXd terms = p.C.cwiseAbs().transpose() * s.equalityMultipliers.cwiseAbs();
      if (shape.inequalities > 0)
        terms += p.A.cwiseAbs().transpose() * s.inequalityMultipliers.cwiseAbs();
      k.stationarity *= scale / (scale + terms.maxCoeff());
      return k.worst();
    };
    ActiveSet warm(shape.n, shape.inequalities, shape.equalities);
    QpSolution sw(shape.n, shape.inequalities, shape.equalities),
        sc(shape.n, shape.inequalities, shape.equalities);
    for (int tick = 0; tick < 3; ++tick) {
      if (tick > 0)
        for (int i = 0; i < shape.n; ++i) p.g[i] += 0.1 * uniformIn(rng, -1.0, 1.0);
      ActiveSet cold(shape.n, shape.inequalities, shape.equalities);
      RC_ASSERT(cold.solve(p, sc) == QpStatus::Optimal);
      RC_ASSERT(warm.solve(p, sw) == QpStatus::Optimal);
      RC_LOG() << "delta=" << delta << " loss cold " << cold.basisOrthogonalityLoss() << " warm "
               << warm.basisOrthogonalityLoss();
      RC_ASSERT(cold.basisOrthogonalityLoss() < 1e-14);
      RC_ASSERT(warm.basisOrthogonalityLoss() < 1e-14);
      RC_ASSERT(settled(sc) < 2e-13);
      RC_ASSERT(settled(sw) < 2e-13);
    }
  });
}

// Guards the bounds-only warm start (the retargeter's usual tick): its pruned bounds move the
// solution incrementally instead of re-solving, and bounds the last solution violates start
// active (a guess, pruned when wrong); on problems up to condition 1e8, the warm solution must
// still satisfy KKT and equal a cold solve.
TEST_CASE("ActiveSet: a bounds-only warm start (pruned, guessed) equals a cold solve", "[qp]") {
  int prunes = 0;
  rc::prop("a stream of bounds-only problems whose pull turns", [&prunes] {
    auto rng = rngFromRapidCheck();
    test::QpShape shape = randomShape(rng, 15, 75, 0);
    shape.inequalities = shape.equalities = 0;
    QpProblem p = test::randomQp(shape, rng);
    ActiveSet warm(shape.n);
    QpSolution sw(shape.n, 0, 0), sc = sw;
    for (int tick = 0; tick < 8; ++tick) {
      // A large turn of the linear term, so that bounds active at the last tick are released,
      // and bounds that move (as the retargeter's joint limits do), so that the last solution
      // lies beyond some of them and the warm start guesses them active.
      for (int i = 0; i < shape.n; ++i) {
        p.g[i] = 0.7 * p.g[i] + uniformIn(rng, -1.0, 1.0);
        const double shift = uniformIn(rng, -0.2, 0.2);
        if (std::isfinite(p.lower[i]) && std::isfinite(p.upper[i])) {
          p.lower[i] += shift;
          p.upper[i] += shift;
        }
      }
      ActiveSet cold(shape.n);
      RC_ASSERT(warm.solve(p, sw) == QpStatus::Optimal);
      RC_ASSERT(cold.solve(p, sc) == QpStatus::Optimal);
      prunes += warm.prunes();
      RC_ASSERT(kktResiduals(p, sw).worst() < 1e-9);
      RC_ASSERT((sw.x - sc.x).cwiseAbs().maxCoeff() < 1e-7 * (1.0 + sc.x.cwiseAbs().maxCoeff()));
    }
  });
  CHECK(prunes > 100);  // the property exercised the pruning path
}

// Guards the warm start's guess: a bound that moved past the last solution (a joint reaching
// its limit) starts active, so the solve needs no dual iteration; and a wrong guess (the
// optimum moved back inside) is pruned to the same optimum as a cold solve.
TEST_CASE("ActiveSet: a bound that moved past the last solution starts active", "[qp]") {
  QpProblem p(3, 0, 0);
  p.H.setIdentity();
  p.g = -Eigen::Vector3d(0.5, 0.2, -0.1);  // unconstrained optimum inside the box
  p.lower.setConstant(-1.0);
  p.upper.setConstant(1.0);
  ActiveSet solver(3);
  QpSolution s(3, 0, 0);
  REQUIRE(solver.solve(p, s) == QpStatus::Optimal);
  CHECK(s.bounds[0] == BoundState::Free);
  p.upper[0] = 0.3;  // moved past x₀ = 0.5
  REQUIRE(solver.solve(p, s) == QpStatus::Optimal);
  CHECK(s.iterations == 0);
  CHECK(solver.prunes() == 0);
  CHECK(s.bounds[0] == BoundState::Upper);
  CHECK(s.x[0] == 0.3);
  p.upper[0] = 1.0;  // free again at x₀ = 0.5
  REQUIRE(solver.solve(p, s) == QpStatus::Optimal);
  REQUIRE(s.bounds[0] == BoundState::Free);
  p.upper[0] = 0.3;  // past x₀ again, but the optimum moves inside: the guess is wrong
  p.g[0] = -0.1;
  REQUIRE(solver.solve(p, s) == QpStatus::Optimal);
  CHECK(solver.prunes() == 1);
  CHECK(s.bounds[0] == BoundState::Free);
  CHECK(s.x[0] == Approx(0.1).margin(1e-15));
}

TEST_CASE("ActiveSet: infeasible problems are reported, never as optimal", "[qp]") {
  rc::prop("contradictory rows added to a feasible problem", [] {
    auto rng = rngFromRapidCheck();
    test::QpShape shape = randomShape(rng, 2, 40, 8);
    shape.inequalities += 2;
    QpProblem p = test::randomQp(shape, rng);
    // a·x ≤ β and −a·x ≤ −β − gap cannot both hold.
    const int m = shape.inequalities;
    p.A.row(m - 1) = -p.A.row(m - 2);
    p.b[m - 1] = -p.b[m - 2] - uniformIn(rng, 0.01, 1.0);
    ActiveSet solver(shape.n, m, shape.equalities);
    QpSolution s(shape.n, m, shape.equalities);
    RC_ASSERT(solver.solve(p, s) == QpStatus::Infeasible);
    // The documented fallback: x honours the bounds.
    RC_ASSERT(((s.x - p.lower).array() >= -1e-12).all());
    RC_ASSERT(((p.upper - s.x).array() >= -1e-12).all());
    RC_ASSERT(s.x.allFinite());
  });
  SECTION("inconsistent equalities") {
    QpProblem p(3, 0, 2);
    p.H.setIdentity();
    p.C << 1, 1, 0, 2, 2, 0;
    p.d << 1, 3;
    ActiveSet solver(3, 0, 2);
    QpSolution s(3, 0, 2);
    CHECK(solver.solve(p, s) == QpStatus::Infeasible);
  }
  SECTION("a row that the bounds cannot meet") {
    QpProblem p(2, 1, 0);
    p.H.setIdentity();
    p.lower << -1, -1;
    p.upper << 1, 1;
    p.A << 1, 1;
    p.b << -3;  // x0 + x1 ≤ −3 needs a corner beyond the box
    ActiveSet solver(2, 1, 0);
    QpSolution s(2, 1, 0);
    CHECK(solver.solve(p, s) == QpStatus::Infeasible);
    CHECK(s.x.cwiseAbs().maxCoeff() <= 1.0);
  }
}

TEST_CASE("ActiveSet: degenerate constraint sets converge without cycling", "[qp]") {
  std::mt19937_64 rng(99);
  for (int trial = 0; trial < 50; ++trial) {
    test::QpShape shape;
    shape.n = 20;
    shape.inequalities = 12;
    shape.condition = 1e6;
    shape.pull = 5.0;  // most bounds active
    QpProblem p = test::randomQp(shape, rng);
    // Redundant copies, a scaled parallel row, and rows that repeat a bound.
    p.A.row(1) = p.A.row(0);
    p.b[1] = p.b[0];
    p.A.row(2) = 3.0 * p.A.row(0);
    p.b[2] = 3.0 * p.b[0];
    p.A.row(3).setZero();
    p.A(3, 4) = 1.0;
    p.b[3] = p.upper[4];
    p.A.row(4).setZero();
    p.A(4, 5) = -2.0;
    p.b[4] = -2.0 * p.lower[5];
    ActiveSet solver(shape.n, shape.inequalities, 0);
    QpSolution s(shape.n, shape.inequalities, 0);
    REQUIRE(solver.solve(p, s) == QpStatus::Optimal);
    CAPTURE(trial, s.iterations);
    CHECK(kktResiduals(p, s).worst() < 1e-9);
    CHECK(s.iterations < 200);
  }
}

TEST_CASE("ActiveSet and DampedLeastSquares: bad input gets a status and a safe x", "[qp]") {
  QpProblem p(3, 1, 0);
  p.H.setIdentity();
  p.g << 1, 2, 3;
  p.A << 1, 0, 0;
  p.b << 0;
  ActiveSet as(3, 1, 0);
  DampedLeastSquares dls(3);
  QpSolution s(3, 1, 0);

  QpProblem nan = p;
  nan.g[1] = std::nan("");
  CHECK(as.solve(nan, s) == QpStatus::NonFiniteInput);
  CHECK(s.x.allFinite());
  CHECK(dls.solve(nan, s) == QpStatus::NonFiniteInput);
  CHECK(s.x.allFinite());

  // ActiveSet checks H only when a solve fails or its result is not finite (the residual H x
  // covers all of H). Guard that argument: a NaN or ±∞ in any single entry of H — free or fixed
  // block, a variable fixed at exactly 0 (∞ · 0), one triangle only, cold or warm — is reported.
  {
    QpProblem base(5, 1, 0);
    base.H.setIdentity();
    base.H(0, 1) = base.H(1, 0) = 0.3;
    base.g << 1, -2, 3, 0.5, -1;
    base.lower << -10, -10, 0, -0.1, -10;  // x_2 fixed at exactly 0, x_3 on its lower bound
    base.upper << 10, 10, 0, 10, 10;
    base.A << 1, 1, 0, 0, 1;
    base.b << 5;
    ActiveSet warm(5, 1, 0), cold(5, 1, 0);
    QpSolution out(5, 1, 0);
    for (const double bad : {std::nan(""), std::numeric_limits<double>::infinity(),
                             -std::numeric_limits<double>::infinity()})
      for (int i = 0; i < 5; ++i)
        for (int j = 0; j < 5; ++j) {
          CAPTURE(bad, i, j);
          REQUIRE(warm.solve(base, out) == QpStatus::Optimal);
          QpProblem broken = base;
          broken.H(i, j) = bad;
          CHECK(warm.solve(broken, out) == QpStatus::NonFiniteInput);
          CHECK(out.x.allFinite());
          cold.resetWarmStart();
          CHECK(cold.solve(broken, out) == QpStatus::NonFiniteInput);
        }
  }

  QpProblem crossed = p;
  crossed.lower[0] = 1;
  crossed.upper[0] = 0;
  CHECK(as.solve(crossed, s) == QpStatus::InvalidBounds);
  CHECK(dls.solve(crossed, s) == QpStatus::InvalidBounds);

  QpProblem indefinite = p;
  indefinite.H(2, 2) = -1;
  CHECK(as.solve(indefinite, s) == QpStatus::NotPositiveDefinite);
  CHECK(dls.solve(indefinite, s) == QpStatus::NotPositiveDefinite);

  // A variable with lower == upper is fixed, and its multiplier is whatever stationarity needs.
  QpProblem fixed = p;
  fixed.lower[2] = fixed.upper[2] = 0.5;
  REQUIRE(as.solve(fixed, s) == QpStatus::Optimal);
  CHECK(s.x[2] == 0.5);
  CHECK(s.bounds[2] == BoundState::Fixed);
  CHECK(kktResiduals(fixed, s).stationarity < 1e-14);
}

TEST_CASE("DampedLeastSquares: the unconstrained optimum, clamped", "[qp]") {
  std::mt19937_64 rng(4);
  test::QpShape shape;
  shape.n = 12;
  QpProblem p = test::randomQp(shape, rng);
  DampedLeastSquares dls(12);
  QpSolution s(12, 0, 0);
  REQUIRE(dls.solve(p, s) == QpStatus::Optimal);
  const Eigen::VectorXd unconstrained = p.H.llt().solve(-p.g);
  CHECK((s.x - unconstrained.cwiseMax(p.lower).cwiseMin(p.upper)).cwiseAbs().maxCoeff() < 1e-9);
}

// ------------------------------------------------------------------ TreeActiveSet

namespace {

/// The tree QP's objective at x, evaluated as its definition reads (tree_problem.hpp): each
/// body's ω by walking up to the root, then Σ_b ½ W‖ω‖² − Yᵀω + Σ_i ½ d x² + c x.
double treeObjective(const TreeQpProblem& p, const Eigen::VectorXd& x) {
  double f = 0.0;
  for (int i = 0; i < p.variables(); ++i)
    f += 0.5 * p.diagonal[i] * x[i] * x[i] + p.linear[i] * x[i];
  for (int b = 0; b < p.bodies(); ++b) {
    Eigen::Vector3d omega = Eigen::Vector3d::Zero();
    if (p.rootColumn >= 0) omega = x.segment<3>(p.rootColumn);
    for (int a = b; a > 0; a = p.parent[a])
      if (p.column[a] >= 0) omega += p.axis[a] * x[p.column[a]];
    f += 0.5 * p.weight[b] * omega.squaredNorm() - p.target.col(b).dot(omega);
  }
  return f;
}

}  // namespace

TEST_CASE("TreeQpProblem::toDense states the tree's cost", "[qp][tree]") {
  // Guards the dense form every other tree test compares through: ½ xᵀHx + gᵀx must equal the
  // cost summed body by body, at random x, on random trees (chains, branch points, bodies
  // without a column, decoupled variables, fixed and floating roots).
  rc::prop("objective agrees at random points", [] {
    auto rng = rngFromRapidCheck();
    const TreeQpProblem p = test::randomTreeQp(1 + int(uniformUnit(rng) * 30), rng);
    const QpProblem d = p.toDense();
    RC_ASSERT((d.H - d.H.transpose()).cwiseAbs().maxCoeff() == 0.0);
    for (int trial = 0; trial < 3; ++trial) {
      Eigen::VectorXd x(p.variables());
      for (int i = 0; i < x.size(); ++i) x[i] = uniformIn(rng, -2.0, 2.0);
      const double dense = 0.5 * x.dot(d.H * x) + d.g.dot(x), tree = treeObjective(p, x);
      RC_ASSERT(std::abs(dense - tree) < 1e-10 * (1.0 + std::abs(tree)));
    }
  });
}

TEST_CASE("TreeActiveSet: KKT holds and the optimum equals ActiveSet's, cold and warm",
          "[qp][tree]") {
  // Guards the tree recursion (the elimination of free and held joints, the root's 3 × 3 solve
  // with some of its components held, the pass down, the gradient pass up) and the primal
  // active-set iterations, against an independent solver on the same problem in dense form; then
  // a stream of drifting problems whose bounds move, as the retargeter's do, solved warm.
  rc::prop("random tree problems", [] {
    auto rng = rngFromRapidCheck();
    TreeQpProblem p = test::randomTreeQp(1 + int(uniformUnit(rng) * 40), rng);
    const int n = p.variables();
    TreeActiveSet tree(p);
    QpSolution st(n, 0, 0), sd(n, 0, 0);
    for (int tick = 0; tick < 6; ++tick) {
      if (tick > 0) {
        for (int b = 0; b < p.bodies(); ++b) p.target.col(b) += randomUnitVector(rng) * 2.0;
        for (int i = 0; i < n; ++i)
          if (p.lower[i] != p.upper[i]) {
            const double shift = uniformIn(rng, -0.2, 0.2);
            p.lower[i] += shift;
            p.upper[i] += shift;
          }
      }
      const QpProblem d = p.toDense();
      ActiveSet dense(n);
      RC_ASSERT(tree.solve(p, st) == QpStatus::Optimal);
      RC_ASSERT(dense.solve(d, sd) == QpStatus::Optimal);
      RC_ASSERT(kktResiduals(d, st).worst() < 1e-9);
      // The same optimum: the same objective to round-off, and the same point as far as the
      // conditioning fixes it. The objectives' gap is taken as (x_t − x_d)ᵀ(½H(x_t + x_d) + g),
      // exact to round-off in x_t − x_d; f(x_t) − f(x_d) is not: each f sums terms far larger
      // than itself (f −9.6e6 evaluated 1e-4 apart at two points whose gap is 1e-14). Measured
      // over 2.4e6 problems: gap ≤ 4.6e-15 (1 + |f|). With regularisers down to 1e-6 and weights
      // up to 1e3, H's condition reaches 5e8: along its flattest direction (λ_min) two points
      // whose objectives agree to ε_f can be sqrt(2 ε_f / λ_min) apart (measured: 1e-3 with a
      // degenerate bound), so the point is compared within that.
      const double fd = 0.5 * sd.x.dot(d.H * sd.x) + d.g.dot(sd.x);
      const double gap = (st.x - sd.x).dot(0.5 * (d.H * (st.x + sd.x)) + d.g);
      const double roundOff = 2e-14 * (1.0 + std::abs(fd));
      RC_ASSERT(std::abs(gap) <= roundOff);
      const double lambdaMin =
          Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(d.H, Eigen::EigenvaluesOnly)
              .eigenvalues()
              .minCoeff();
      const double flat = std::sqrt(2.0 * roundOff / lambdaMin);
      RC_ASSERT((st.x - sd.x).cwiseAbs().maxCoeff() <
                std::max(1e-7 * (1.0 + sd.x.cwiseAbs().maxCoeff()), flat));
      for (int i = 0; i < n; ++i) {
        RC_ASSERT(st.x[i] >= p.lower[i]);
        RC_ASSERT(st.x[i] <= p.upper[i]);
      }
    }
  });
}

TEST_CASE("TreeActiveSet: equals brute-force enumeration for n ≤ 7", "[qp][tree]") {
  // An optimum that does not depend on either solver's method: every choice of active bounds.
  rc::prop("small random trees", [] {
    auto rng = rngFromRapidCheck();
    TreeQpProblem p = test::randomTreeQp(1 + int(uniformUnit(rng) * 5), rng);
    RC_PRE(p.variables() <= 7 && p.variables() > 0);  // discarded, not counted as passed
    const QpProblem d = p.toDense();
    TreeActiveSet tree(p);
    QpSolution s(p.variables(), 0, 0);
    RC_ASSERT(tree.solve(p, s) == QpStatus::Optimal);
    const Eigen::VectorXd exact = bruteForce(d);
    RC_ASSERT(exact.size() == p.variables());
    RC_ASSERT((s.x - exact).cwiseAbs().maxCoeff() < 1e-7 * (1.0 + exact.cwiseAbs().maxCoeff()));
  });
}

TEST_CASE("TreeActiveSet: an iteration limit still returns a point within the bounds",
          "[qp][tree]") {
  // The primal method keeps x feasible at every iteration; the retargeter relies on it only
  // through the status, but a caller reading x must never see a bound violated.
  std::mt19937_64 rng(29);
  int limited = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const TreeQpProblem p = test::randomTreeQp(30, rng);
    TreeActiveSet tree(p);
    tree.options.maxIterations = 2;
    QpSolution s(p.variables(), 0, 0);
    const QpStatus status = tree.solve(p, s);
    REQUIRE((status == QpStatus::Optimal || status == QpStatus::IterationLimit));
    limited += status == QpStatus::IterationLimit;
    CHECK(s.x.allFinite());
    CHECK(((s.x - p.lower).array() >= 0.0).all());
    CHECK(((p.upper - s.x).array() >= 0.0).all());
  }
  CHECK(limited > 10);  // the limit was reached, so the property was exercised
}

TEST_CASE("TreeActiveSet: bad input gets a status, a safe x and a named structure error",
          "[qp][tree]") {
  std::mt19937_64 rng(31);
  const TreeQpProblem good = test::randomTreeQp(12, rng);
  const int n = good.variables();
  TreeActiveSet tree(good);
  QpSolution s(n, 0, 0);
  REQUIRE(tree.solve(good, s) == QpStatus::Optimal);
  const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
  const auto expect = [&](const TreeQpProblem& p, QpStatus status) {
    CHECK(tree.solve(p, s) == status);
    CHECK(s.x.allFinite());
    CHECK(tree.solve(good, s) == QpStatus::Optimal);  // and the next good problem is solved
  };
  for (const double bad : {nan, inf}) {
    TreeQpProblem p = good;
    p.weight[3] = bad;
    expect(p, QpStatus::NonFiniteInput);
    p = good;
    p.target(1, 5) = bad;
    expect(p, QpStatus::NonFiniteInput);
    p = good;
    p.axis[4][2] = bad;
    expect(p, QpStatus::NonFiniteInput);
    p = good;
    p.linear[n - 1] = bad;
    expect(p, QpStatus::NonFiniteInput);
    p = good;
    p.diagonal[0] = bad;
    expect(p, QpStatus::NonFiniteInput);
  }
  TreeQpProblem p = good;
  p.lower[2] = nan;
  expect(p, QpStatus::NonFiniteInput);
  p = good;
  p.lower[2] = inf;  // no x satisfies x ≥ +∞
  expect(p, QpStatus::NonFiniteInput);
  p = good;
  p.weight[2] = -1.0;
  expect(p, QpStatus::NotPositiveDefinite);
  p = good;
  p.diagonal[1] = 0.0;
  expect(p, QpStatus::NotPositiveDefinite);
  p = good;
  p.lower[1] = 1.0;
  p.upper[1] = 0.0;
  expect(p, QpStatus::InvalidBounds);
  p = good;
  p.parent[7] = 9;  // a child before its parent
  expect(p, QpStatus::InvalidProblem);
  CHECK_THROWS_WITH(TreeActiveSet(p), Catch::Contains("body 7 has parent 9"));
  p = good;
  for (int b = 2; b < p.bodies(); ++b)
    if (p.column[b] >= 0 && p.column[1] >= 0) p.column[b] = p.column[1];
  if (p.column[1] >= 0) {
    expect(p, QpStatus::InvalidProblem);
    CHECK_THROWS_WITH(TreeActiveSet(p), Catch::Contains("reuses variable"));
  }
  p = good;
  p.weight.resize(3);
  expect(p, QpStatus::InvalidProblem);
  CHECK_THROWS_WITH(p.toDense(), Catch::Contains("one entry per body"));
}

TEST_CASE("QP solves allocate nothing", "[qp][allocation]") {
  std::mt19937_64 rng(8);
  test::QpShape shape;
  shape.n = 38;
  shape.inequalities = 12;
  shape.equalities = 2;
  QpProblem p = test::randomQp(shape, rng);
  ActiveSet as(38, 12, 2);
  DampedLeastSquares dls(38, 12, 2);
  QpSolution s(38, 12, 2);
  as.solve(p, s);  // warm the solver once, as a control loop's first tick does
  TreeQpProblem tp = test::randomTreeQp(33, rng);
  TreeActiveSet tree(tp);
  QpSolution ts(tp.variables(), 0, 0);
  tree.solve(tp, ts);
  std::size_t count = 0;
  int optimal = 0;  // a solve that fails early allocates nothing and would prove nothing
  {
    const test::AllocationCounter counter;
    for (int tick = 0; tick < 20; ++tick) {
      p.g[tick % 38] += 0.1;
      optimal += as.solve(p, s) == QpStatus::Optimal;
      optimal += dls.solve(p, s) == QpStatus::Optimal;
      tp.target(tick % 3, tick) += 1.0;
      optimal += tree.solve(tp, ts) == QpStatus::Optimal;
    }
    count = counter.count();
  }
  CHECK(count == 0);
  CHECK(optimal == 60);
}

TEST_CASE("Solvers refuse a problem or solution of other sizes than reserved", "[qp]") {
  // Guards sizing as set-up work: solve() is noexcept and allocates nothing, so a problem or a
  // solution of another size must be refused (InvalidProblem) rather than resized in the solve
  // (an allocation that could throw inside noexcept); the reserved size still solves after it.
  std::mt19937_64 rng(5);
  const QpProblem good = test::randomQp({3}, rng);
  ActiveSet dense(3);
  QpSolution s(3, 0, 0);
  REQUIRE(dense.solve(good, s) == QpStatus::Optimal);
  const QpProblem larger = test::randomQp({4}, rng);
  CHECK(dense.solve(larger, s) == QpStatus::InvalidProblem);
  QpSolution small(2, 0, 0);
  CHECK(dense.solve(good, small) == QpStatus::InvalidProblem);
  CHECK(small.x.size() == 2);  // untouched, not resized
  QpProblem withRows(3, 1, 0);
  withRows.H = good.H;
  CHECK(dense.solve(withRows, s) == QpStatus::InvalidProblem);
  CHECK(dense.solve(good, s) == QpStatus::Optimal);

  const TreeQpProblem tree = test::randomTreeQp(8, rng), other = test::randomTreeQp(9, rng);
  TreeActiveSet onTree(tree);
  QpSolution t(tree.variables(), 0, 0);
  REQUIRE(onTree.solve(tree, t) == QpStatus::Optimal);
  CHECK(onTree.solve(other, t) == QpStatus::InvalidProblem);
  QpSolution wrong(tree.variables() + 1, 0, 0);
  CHECK(onTree.solve(tree, wrong) == QpStatus::InvalidProblem);
  CHECK(wrong.x.size() == tree.variables() + 1);
  CHECK(onTree.solve(tree, t) == QpStatus::Optimal);
}
