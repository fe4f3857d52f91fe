// qp/cold/<n>x<m>, qp/warm/<n>x<m>, qp/llt/<n>: the active-set solver against its floor, one
// Cholesky solve of the same H. m is the number of general rows (0: bounds only). Problems
// drift like a control loop's: a stream of 256 precomputed problems whose Hessian and
// linear term follow a seeded random walk, with about a fifth of the bounds active.
// qp/tree/<bodies>, qp/tree_dense/<bodies>: a bounds-only tree problem (tree_problem.hpp)
// solved warm on the tree by TreeActiveSet, and in its dense form by ActiveSet; the bodies'
// targets follow a seeded random walk.

#include <Eigen/Cholesky>
#include <random>

#include "../tests/qp_problems.hpp"
#include "retarget/qp/active_set.hpp"
#include "retarget/qp/tree_active_set.hpp"
#include "support.hpp"

namespace retarget::bench {
namespace {

std::vector<QpProblem> problemStream(int n, int m) {
  std::mt19937_64 rng(static_cast<std::uint64_t>(n * 1000 + m));
  test::QpShape shape;
  shape.n = n;
  shape.inequalities = m;
  shape.condition = 1e4;
  QpProblem base = test::randomQp(shape, rng);
  // The unconstrained minimum sits inside the box for four variables in five and beyond a
  // bound for the fifth, so that about a fifth of the bounds are active (see the counter).
  Eigen::VectorXd target(n);
  for (int i = 0; i < n; ++i) {
    const double lo = base.lower[i], hi = base.upper[i];
    if (i % 5 == 4)
      target[i] =
          uniformUnit(rng) < 0.5 ? lo - uniformIn(rng, 0.1, 0.3) : hi + uniformIn(rng, 0.1, 0.3);
    else
      target[i] = uniformIn(rng, lo + 0.2 * (hi - lo), hi - 0.2 * (hi - lo));
  }
  const Eigen::MatrixXd drift = test::randomSpd(n, 10.0, rng);
  std::vector<QpProblem> stream;
  for (int t = 0; t < 256; ++t) {
    QpProblem p = base;
    p.H += (1e-3 * (1.0 + std::sin(0.05 * t))) * drift;  // stays positive definite
    for (int i = 0; i < n; ++i) target[i] += uniformIn(rng, -0.01, 0.01);
    p.g = -p.H * target;
    stream.push_back(p);
  }
  return stream;
}

void qpBenchmark(benchmark::State& state, int n, int m, bool warm) {
  const std::vector<QpProblem> stream = problemStream(n, m);
  ActiveSet solver(n, m, 0);
  solver.options.warmStart = warm;
  QpSolution s(n, m, 0);
  std::size_t tick = 0;
  double activeBounds = 0, activeRows = 0, iterations = 0, solves = 0;
  solver.solve(stream.back(), s);
  timePerCall(state, [&] {
    solver.solve(stream[tick++ % stream.size()], s);
    benchmark::DoNotOptimize(s.x.data());
    for (const BoundState b : s.bounds) activeBounds += b != BoundState::Free;
    for (const char r : s.activeRows) activeRows += r;
    iterations += s.iterations;
    solves += 1;
  });
  state.counters["active_bounds"] = activeBounds / solves;
  state.counters["active_rows"] = activeRows / solves;
  state.counters["iterations"] = iterations / solves;
}

void lltBenchmark(benchmark::State& state, int n) {
  const std::vector<QpProblem> stream = problemStream(n, 0);
  Eigen::MatrixXd factor(n, n);
  Eigen::VectorXd x(n);
  std::size_t tick = 0;
  timePerCall(state, [&] {
    const QpProblem& p = stream[tick++ % stream.size()];
    factor = p.H;
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(factor);
    x = -p.g;
    llt.solveInPlace(x);
    benchmark::DoNotOptimize(x.data());
  });
}

std::vector<TreeQpProblem> treeStream(int bodies) {
  std::mt19937_64 rng(static_cast<std::uint64_t>(bodies));
  TreeQpProblem p = test::randomTreeQp(bodies, rng);
  std::vector<TreeQpProblem> stream;
  for (int t = 0; t < 256; ++t) {
    for (int b = 0; b < bodies; ++b) p.target.col(b) += randomUnitVector(rng) * 0.5;
    stream.push_back(p);
  }
  return stream;
}

void treeBenchmark(benchmark::State& state, int bodies, bool dense) {
  const std::vector<TreeQpProblem> stream = treeStream(bodies);
  std::vector<QpProblem> denseStream;
  for (const TreeQpProblem& p : stream) denseStream.push_back(p.toDense());
  const int n = stream[0].variables();
  TreeActiveSet tree(stream[0]);
  ActiveSet solver(n, 0, 0);
  QpSolution s(n, 0, 0);
  std::size_t tick = 0;
  double activeBounds = 0, iterations = 0, solves = 0;
  timePerCall(state, [&] {
    const std::size_t k = tick++ % stream.size();
    if (dense)
      solver.solve(denseStream[k], s);
    else
      tree.solve(stream[k], s);
    benchmark::DoNotOptimize(s.x.data());
    for (const BoundState b : s.bounds)
      activeBounds += b == BoundState::Lower || b == BoundState::Upper;
    iterations += s.iterations;
    solves += 1;
  });
  state.counters["n"] = n;
  state.counters["active_bounds"] = activeBounds / solves;
  state.counters["iterations"] = iterations / solves;
}

const bool registered = [] {
  for (const int bodies : {33, 67})
    for (const bool dense : {false, true})
      benchmark::RegisterBenchmark(
          ((dense ? "qp/tree_dense/" : "qp/tree/") + std::to_string(bodies)).c_str(),
          [=](benchmark::State& st) { treeBenchmark(st, bodies, dense); })
          ->UseManualTime()
          ->Unit(benchmark::kMicrosecond);
  for (const int n : {15, 38, 72}) {
    for (const int m : {0, 10})
      for (const bool warm : {false, true}) {
        const std::string name = std::string("qp/") + (warm ? "warm/" : "cold/") +
                                 std::to_string(n) + "x" + std::to_string(m);
        benchmark::RegisterBenchmark(name.c_str(),
                                     [=](benchmark::State& st) { qpBenchmark(st, n, m, warm); })
            ->UseManualTime()
            ->Unit(benchmark::kMicrosecond);
      }
    benchmark::RegisterBenchmark(("qp/llt/" + std::to_string(n)).c_str(),
                                 [=](benchmark::State& st) { lltBenchmark(st, n); })
        ->UseManualTime()
        ->Unit(benchmark::kMicrosecond);
  }
  return true;
}();

}  // namespace
}  // namespace retarget::bench
