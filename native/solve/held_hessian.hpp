// The Hessian with one dof held per rigid motion (the dof the motion moves most), for the
// stability of equilibria whose supports leave rigid motions free (newton.cpp).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <vector>

namespace bendit {

class HeldHessian {
 public:
  // `h`: upper triangle of the reduced Hessian; `motions`: the free rigid motions, one column
  // each, in the reduced system's rows.
  HeldHessian(const Eigen::SparseMatrix<double>& h, const Eigen::MatrixXd& motions);

  // The Hessian without the held rows and columns is positive definite.
  bool definite() const;
  // C' H_kept^-1 C for C = the kept rows of `hr` (H times the motions).
  Eigen::MatrixXd coupling_solve(const Eigen::MatrixXd& hr) const;

 private:
  std::vector<int> kept_;  // per reduced row: its row in the held Hessian, or -1: held
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Upper, Eigen::NaturalOrdering<int>> ldlt_;
};

}  // namespace bendit
