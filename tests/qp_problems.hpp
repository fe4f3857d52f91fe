#pragma once
// Random QPs with a known feasible point, shared by the QP tests and benchmarks: SPD Hessians
// with a chosen condition number, bounds and general rows built around a feasible x̄ (some rows
// tight at x̄, so degeneracy appears), and a linear term that pulls the unconstrained minimum
// out of the feasible set so that many constraints end up active.

#include <Eigen/Dense>
#include <random>

#include "retarget/lie/random.hpp"
#include "retarget/qp/problem.hpp"

namespace retarget::test {

struct QpShape {
  int n = 10, inequalities = 0, equalities = 0;
  double condition = 1e4;
  double pull = 3.0;          // how far outside the box the unconstrained minimum sits
  double infiniteBounds = 0;  // fraction of bounds left infinite
};

/// H = Uᵀ diag(σ) U with σ log-spaced in [1/condition, 1] and U random orthogonal.
inline Eigen::MatrixXd randomSpd(int n, double condition, std::mt19937_64& rng) {
  Eigen::MatrixXd m(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) m(i, j) = uniformIn(rng, -1, 1);
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(m);
  const Eigen::MatrixXd u = qr.householderQ();
  Eigen::VectorXd sigma(n);
  for (int i = 0; i < n; ++i) sigma[i] = std::pow(condition, -(n == 1 ? 0.0 : double(i) / (n - 1)));
  Eigen::MatrixXd h = u * sigma.asDiagonal() * u.transpose();
  return (h + h.transpose()) / 2;
}

inline QpProblem randomQp(const QpShape& s, std::mt19937_64& rng) {
  QpProblem p(s.n, s.inequalities, s.equalities);
  p.H = randomSpd(s.n, s.condition, rng);
  Eigen::VectorXd feasible(s.n), target(s.n);
  for (int i = 0; i < s.n; ++i) {
    feasible[i] = uniformIn(rng, -0.5, 0.5);
    target[i] = uniformIn(rng, -s.pull, s.pull);
    const double lo = uniformIn(rng, 0.0, 1.0), hi = uniformIn(rng, 0.0, 1.0);
    if (uniformUnit(rng) >= s.infiniteBounds) p.lower[i] = feasible[i] - lo;
    if (uniformUnit(rng) >= s.infiniteBounds) p.upper[i] = feasible[i] + hi;
  }
  p.g = -p.H * target;
  for (int j = 0; j < s.inequalities; ++j) {
    for (int i = 0; i < s.n; ++i) p.A(j, i) = uniformIn(rng, -1, 1);
    // A quarter of the rows pass exactly through x̄ (degenerate vertices); the rest leave slack.
    const double slack = uniformUnit(rng) < 0.25 ? 0.0 : uniformIn(rng, 0.0, 0.5);
    p.b[j] = p.A.row(j).dot(feasible) + slack;
  }
  for (int k = 0; k < s.equalities; ++k) {
    for (int i = 0; i < s.n; ++i) p.C(k, i) = uniformIn(rng, -1, 1);
    p.d[k] = p.C.row(k).dot(feasible);
  }
  return p;
}

}  // namespace retarget::test
