#pragma once
// Random QPs with a known feasible point, shared by the QP tests and benchmarks: SPD Hessians
// with a chosen condition number, bounds and general rows built around a feasible x̄ (some rows
// tight at x̄, so degeneracy appears), and a linear term that pulls the unconstrained minimum
// out of the feasible set so that many constraints end up active.

#include <Eigen/Dense>
#include <algorithm>
#include <random>

#include "retarget/lie/random.hpp"
#include "retarget/qp/problem.hpp"
#include "retarget/qp/tree_problem.hpp"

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

/// A random retargeting-shaped tree QP: `bodies` bodies under a random parent each (chains and
/// branch points), a floating root (three angular variables) or a fixed one, some bodies without
/// a column (prismatic-like) and some variables coupled to nothing (a base's translation); link
/// weights over four decades and some zero; regularisers from 1e-6 to 1; bounds around 0 (some
/// infinite, some lower == upper) and targets that pull well outside them.
inline TreeQpProblem randomTreeQp(int bodies, std::mt19937_64& rng) {
  const bool floating = uniformUnit(rng) < 0.5;
  // (At least one variable: a lone fixed root with none would be an empty problem.)
  const int decoupled = std::max(int(uniformUnit(rng) * 4), !floating && bodies == 1 ? 1 : 0);
  const int n = (floating ? 3 : 0) + (bodies - 1) + decoupled;
  TreeQpProblem p(bodies, n);
  p.rootColumn = floating ? decoupled : -1;  // the tree's variables after the decoupled ones
  int column = decoupled + (floating ? 3 : 0);
  for (int b = 1; b < bodies; ++b) {
    // Mostly b − 1 (a chain, as depth-first numbering gives), else any earlier body.
    p.parent[b] = uniformUnit(rng) < 0.7 ? b - 1 : int(uniformUnit(rng) * b);
    p.column[b] = uniformUnit(rng) < 0.1 ? -1 : column;
    ++column;
    p.axis[b] = randomUnitVector(rng) * (uniformUnit(rng) < 0.2 ? uniformIn(rng, -2.0, 2.0) : 1.0);
  }
  for (int b = 0; b < bodies; ++b) {
    p.weight[b] = uniformUnit(rng) < 0.3 ? 0.0 : std::pow(10.0, uniformIn(rng, -2.0, 2.0));
    p.target.col(b) = randomUnitVector(rng) * uniformIn(rng, 0.0, 50.0);
  }
  for (int i = 0; i < n; ++i) {
    p.diagonal[i] = std::pow(10.0, uniformIn(rng, -6.0, 0.0));
    p.linear[i] = uniformUnit(rng) < 0.3 ? uniformIn(rng, -1.0, 1.0) : 0.0;
    const double u = uniformUnit(rng);
    if (u < 0.1) {
      p.lower[i] = p.upper[i] = uniformIn(rng, -0.5, 0.5);
    } else if (u < 0.85) {
      const double centre = uniformIn(rng, -1.0, 1.0);
      p.lower[i] = centre - uniformIn(rng, 0.0, 2.0);
      p.upper[i] = centre + uniformIn(rng, 0.0, 2.0);
    }
  }
  return p;
}

}  // namespace retarget::test
