#pragma once
// The factors of ActiveSet (qp/active_set.hpp) and their updates: the Cholesky factor of the
// free variables' Hessian, H_FF = L Lᵀ, which a fixed variable leaves by a rank-one update and
// a freed one joins by a forward substitution; and the active general rows in range-space form
// on the free variables, W = L⁻¹ A_EFᵀ = Q R, whose QR a bound change updates by rotations. Also
// the solver's state and its sizing, shared by the layers above (detail/active_set_kkt.hpp, then
// ActiveSet's dual iterations).

#include <Eigen/Core>
#include <Eigen/Jacobi>
#include <algorithm>
#include <cmath>
#include <vector>

#include "retarget/qp/problem.hpp"

namespace retarget {

struct ActiveSetOptions {
  int maxIterations = 0;                // 0: 10 · (n + rows) + 100
  double feasibilityTolerance = 1e-11;  // constraint violation accepted, × (1 + |rhs|)
  double dependencyTolerance = 1e-12;   // relative size of a direction treated as zero
  bool warmStart = true;
};

namespace detail {

class ActiveSetFactors {
 public:
  ActiveSetOptions options;

  /// Sizes every buffer (allocates): set-up work. solve() then allocates nothing, and refuses a
  /// problem or solution of other sizes (QpStatus::InvalidProblem) rather than resize them.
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
    boundMultipliers_.setZero(n_);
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
    rowValues_.setZero(m_);
    equalityValues_.setZero(p_);
    activeValues_.setZero(q);
    invDiagonal_.setZero(n_);
    warmState_.assign(static_cast<std::size_t>(n_), BoundState::Free);
    warmRow_.assign(static_cast<std::size_t>(m_), 0);
    haveWarm_ = false;
  }

 protected:
  // View of the factor R (W = Q R); L (H_FF = L Lᵀ) has its own solves below.
  auto upperR() { return R_.topLeftCorner(q_, q_).triangularView<Eigen::Upper>(); }

  // ---------------------------------------------------------------- linear algebra
  static double square(double a) { return a * a; }

  // Triangular solves with L (nF_ × nF_, column-major), by columns: Eigen's general
  // triangular solver works in panels of 8 with a matrix-vector product per panel, which at the
  // sizes here (20–40) cost more than the arithmetic.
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

  /// Gram–Schmidt of W column c against Q's first c columns. A second pass follows only when
  /// the first cancelled much of the column (its norm fell below 1/√2 of what it was, the
  /// criterion of Daniel, Gragg, Kaufman and Stewart): a pass that keeps more of it leaves Q
  /// orthogonal to round-off, and where it does not, a second pass is all a column needs
  /// ("twice is enough"). Returns false when the column is (numerically) dependent on them.
  bool orthonormalizeColumn(int c) {
    auto column = Q_.col(c).head(nF_);
    const double original = W_.col(c).head(nF_).norm();
    column = W_.col(c).head(nF_);
    R_.col(c).head(c + 1).setZero();
    double norm = original;
    for (int pass = 0; pass < 2 && c > 0; ++pass) {
      tmp_.head(c).noalias() = Q_.topLeftCorner(nF_, c).transpose() * column;
      column.noalias() -= Q_.topLeftCorner(nF_, c) * tmp_.head(c);
      R_.col(c).head(c) += tmp_.head(c);
      const double before = norm;
      norm = column.norm();
      if (norm >= kOnePassKeeps * before) break;
    }
    if (!(norm > options.dependencyTolerance * original) || original == 0.0) return false;
    R_(c, c) = norm;
    column /= norm;
    return true;
  }
  static constexpr double kOnePassKeeps = 0.7071067811865476;  // 1/√2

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

  /// Drops active row e: W loses column e, which leaves R upper Hessenberg from column e on;
  /// rotations of R's rows c, c + 1 (and of Q's columns) make it triangular again, and Q's last
  /// column goes (6 nF per column after e, where re-orthonormalising them costs 4 nF q each).
  /// The columns stay independent: a subset of independent columns is.
  void removeRow(int e) {
    removeRowNoRebuild(e);
    for (int c = e; c < q_; ++c) R_.col(c).head(c + 2) = R_.col(c + 1).head(c + 2);
    auto q = Q_.topRows(nF_);
    for (int c = e; c < q_; ++c) {
      const double a = R_(c, c), b = R_(c + 1, c);
      if (b == 0.0) continue;
      const double rho = std::sqrt(a * a + b * b), cs = a / rho, sn = b / rho;
      R_(c, c) = rho;
      for (int col = c + 1; col < q_; ++col) {
        const double upper = R_(c, col), lower = R_(c + 1, col);
        R_(c, col) = cs * upper + sn * lower;
        R_(c + 1, col) = cs * lower - sn * upper;
      }
      q.applyOnTheRight(c, c + 1,
                        Eigen::JacobiRotation<double>(cs, -sn));  // Q_c ← cs Q_c + sn Q_c+1
    }
  }

  /// Re-orthonormalises W from column `from` on; a column that became dependent is dropped.
  void rebuildQR(int from) {
    for (int c = from; c < q_; ++c) {
      if (orthonormalizeColumn(c)) continue;
      removeRowNoRebuild(c);
      --c;
    }
  }
  /// Drops active row e from W, the multipliers and the working set, leaving Q and R as they are.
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
  /// of the trailing block restores L Lᵀ = H_FF (always stable, unlike a downdate); W and its
  /// QR follow by the same rotations and a row deletion.
  bool fixVariable(BoundState state, int i) {
    const int k = pos_[i];
    const int n = nF_;
    for (int r = k + 1; r < n; ++r) tmp_[r - k - 1] = L_(r, k);
    // W = L⁻¹ A_Fᵀ loses row k: L̃ W = A_F'ᵀ with L̃ = L without row k, and the rotations below
    // make L̃ G = [L' 0], so W' is the first rows of Gᵀ (W with row k moved last). Q, rotated
    // the same way, keeps W = Q R on the n rows; the last row is then deleted from that QR.
    if (q_ > 0) moveRowLast(k, n);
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
      if (q_ > 0) rotateRows(j, n - 1, csInverse, a / rr);  // the rotation (ljj, a) / rr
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
    if (q_ > 0 && !deleteLastQRow()) rebuildQR(0);  // W lost rank with the row: drop columns
    return true;
  }

  /// Variable i joins the free set, appended last: one forward substitution extends L, and W
  /// gains a row that Givens rotations take into its QR.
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
    boundMultipliers_[i] = 0.0;
    // W gains a row: W(k, c) = (a_{c,i} − l · W(0..k−1, c)) / d.
    for (int c = 0; c < q_; ++c)
      W_(k, c) = (rowCoefficient(p, c, i) - tmp_.head(k).dot(W_.col(c).head(k))) / d;
    if (q_ > 0) appendQRow(k);
    return true;
  }

  // ---------------------------------------------------------------- QR updates (W = Q R)
  // A bound change adds or deletes one row of W; the thin QR follows by Givens rotations
  // (6 nF q flops) instead of a rebuild (about 2 nF q² for Gram–Schmidt with its second passes).
  // Each tick's start() builds the QR afresh, so the updates' round-off does not accumulate across
  // ticks.

  /// W row k (just written, the last row) joins the QR: with Q's row k zero and e = e_k,
  /// W = [Q e] [R; wᵀ], and q rotations of wᵀ into R's rows (applied to Q's columns and e)
  /// make it upper triangular again; the thin Q is the first q columns.
  void appendQRow(int k) {
    const int rows = nF_;
    double* wRow = tmp_.data();
    for (int c = 0; c < q_; ++c) {
      wRow[c] = W_(k, c);
      Q_(k, c) = 0.0;
    }
    auto q = Q_.topRows(rows);  // e is Q's spare column q_ (Q has room for one more)
    q.col(q_).setZero();
    q(k, q_) = 1.0;
    for (int j = 0; j < q_; ++j) {
      const double b = wRow[j];
      if (b == 0.0) continue;
      const double a = R_(j, j), rho = std::sqrt(a * a + b * b);
      const double c = a / rho, s = b / rho;
      R_(j, j) = rho;
      wRow[j] = 0.0;
      for (int col = j + 1; col < q_; ++col) {
        const double rj = R_(j, col), wc = wRow[col];
        R_(j, col) = c * rj + s * wc;
        wRow[col] = c * wc - s * rj;
      }
      q.applyOnTheRight(j, q_, Eigen::JacobiRotation<double>(c, -s));  // Q_j ← c Q_j + s e
    }
  }

  /// W's and Q's row k moves after the first n rows' last (rows k + 1 … n − 1 move up), as
  /// fixVariable moves L's.
  void moveRowLast(int k, int n) {
    for (int c = 0; c < q_; ++c) {
      double* wc = W_.col(c).data();
      double* qc = Q_.col(c).data();
      const double wk = wc[k], qk = qc[k];
      for (int r = k; r + 1 < n; ++r) {
        wc[r] = wc[r + 1];
        qc[r] = qc[r + 1];
      }
      wc[n - 1] = wk;
      qc[n - 1] = qk;
    }
  }

  /// Rows j and `last` of W and Q: [r_j; r_last] ← [c s; −s c] [r_j; r_last].
  void rotateRows(int j, int last, double c, double s) {
    for (int col = 0; col < q_; ++col) {
      double* wc = W_.col(col).data();
      double* qc = Q_.col(col).data();
      const double wj = wc[j], wl = wc[last], qj = qc[j], ql = qc[last];
      wc[j] = c * wj + s * wl;
      wc[last] = c * wl - s * wj;
      qc[j] = c * qj + s * ql;
      qc[last] = c * ql - s * qj;
    }
  }

  /// With W = Q R on nF_ + 1 rows, makes Q (nF_ rows) and R the QR of W without its last row:
  /// Q is extended by the unit z ⟂ Q with Q's last row e_last's remainder, and q rotations of
  /// the columns (last first) turn the last row into e_lastᵀ, keeping R triangular. Returns
  /// false when W loses rank with that row (‖z‖ ≈ 0, or a column left dependent), where the
  /// caller rebuilds the QR from W, dropping the dependent columns.
  bool deleteLastQRow() {
    const int rows = nF_ + 1, last = nF_;
    auto q = Q_.topRows(rows);
    auto basis = q.leftCols(q_);
    auto z = q.col(q_);  // Q's spare column
    u_.head(q_) = basis.row(last).transpose();
    z.noalias() = -basis * u_.head(q_);
    z[last] += 1.0;
    u_.head(q_).noalias() = basis.transpose() * z;  // Gram–Schmidt twice
    z.noalias() -= basis * u_.head(q_);
    const double norm = z.norm();
    if (!(norm > 1e-4)) return false;  // (z's direction is then accurate to 1e-12)
    z /= norm;
    double beta = z[last];
    double* bottom = tmp_.data();  // R's extra row, zero before the first rotation
    std::fill(bottom, bottom + q_, 0.0);
    for (int j = q_ - 1; j >= 0; --j) {
      const double alpha = Q_(last, j);
      if (alpha == 0.0) continue;
      const double rho = std::sqrt(alpha * alpha + beta * beta);
      const double c = beta / rho, s = alpha / rho;
      q.applyOnTheRight(j, q_, Eigen::JacobiRotation<double>(c, s));  // Q_j ← c Q_j − s z
      Q_(last, j) = 0.0;
      for (int col = j; col < q_; ++col) {  // bottom(col) is zero for col ≤ j
        const double rj = R_(j, col), bc = bottom[col];
        R_(j, col) = c * rj - s * bc;
        bottom[col] = s * rj + c * bc;
      }
      beta = rho;
    }
    // A column left (numerically) dependent on those before it is one a rebuild drops
    // (orthonormalizeColumn's test: R(j, j) against the column's norm).
    for (int j = 0; j < q_; ++j)
      if (!(R_(j, j) > options.dependencyTolerance * R_.col(j).head(j + 1).norm())) return false;
    return true;
  }

  int n_ = 0, m_ = 0, p_ = 0, starts_ = 0, prunes_ = 0;
  int nF_ = 0, q_ = 0;
  int iterations_ = 0, maxIterations_ = 0;
  Eigen::MatrixXd L_, W_, Q_, R_;
  Eigen::VectorXd x_, boundMultipliers_, v_, w_, z_, rho_, tmp_, u_, r_, lambda_;
  Eigen::VectorXd invNorm_;    // 1 / ‖row j of A‖, −1 until a solve forms it (rowInverseNorm)
  Eigen::VectorXd rowValues_;  // A x, for the most violated row
  Eigen::VectorXd equalityValues_, activeValues_;  // C x (or μ by rows of C), rows of E · x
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

}  // namespace detail
}  // namespace retarget
