#include "solve/held_hessian.hpp"

#include <Eigen/QR>

namespace bendit {

HeldHessian::HeldHessian(const Eigen::SparseMatrix<double>& h, const Eigen::MatrixXd& motions)
    : kept_(static_cast<size_t>(h.rows()), 0) {
  // Pivoted QR of the motions' transpose picks, per motion, a dof no other held one stands for.
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> pick(motions.transpose());
  for (Eigen::Index k = 0; k < motions.cols(); ++k) kept_[static_cast<size_t>(pick.colsPermutation().indices()[k])] = -1;
  int next = 0;
  for (int& row : kept_)
    if (row == 0) row = next++;
  std::vector<Eigen::Triplet<double>> entries;
  for (int c = 0; c < h.outerSize(); ++c)
    for (Eigen::SparseMatrix<double>::InnerIterator it(h, c); it; ++it)
      if (kept_[it.row()] >= 0 && kept_[it.col()] >= 0) entries.emplace_back(kept_[it.row()], kept_[it.col()], it.value());
  Eigen::SparseMatrix<double> kept(next, next);
  kept.setFromTriplets(entries.begin(), entries.end());
  ldlt_.compute(kept);
}

bool HeldHessian::definite() const {
  return ldlt_.info() == Eigen::Success && (ldlt_.vectorD().array() > 0).all();
}

Eigen::MatrixXd HeldHessian::coupling_solve(const Eigen::MatrixXd& hr) const {
  Eigen::MatrixXd c(ldlt_.rows(), hr.cols());
  for (size_t d = 0; d < kept_.size(); ++d)
    if (kept_[d] >= 0) c.row(kept_[d]) = hr.row(static_cast<Eigen::Index>(d));
  return c.transpose() * ldlt_.solve(c);
}

}  // namespace bendit
