// Static equilibrium: Newton's method on the total energy over the free dofs, with a
// backtracking line search, diagonal regularisation when the factorisation reports an
// indefinite Hessian, and load stepping from the rest state when a full step fails.
#pragma once
#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <string>

#include "model/model.hpp"
#include "solve/hessian_assembler.hpp"

namespace bendit {

struct SolveOptions {
  int max_iterations = 100;  // per load step
  double tolerance = 1e-9;   // on the scaled gradient norm (see residual_scale)
  int max_load_steps = 64;
};

struct SolveReport {
  bool converged = false;
  bool stable = false;  // the unregularised Hessian at the solution is positive definite
  int iterations = 0;
  int load_steps = 0;
  double residual = 0;
  std::string message;
};

class StaticSolver {
 public:
  explicit StaticSolver(const Model& model);

  // Solves in place: `state` is the warm start and receives the equilibrium.
  SolveReport solve(const PoseParams& params, State& state, const SolveOptions& options = {});

  // Solves H x = rhs on the free dofs with the factorisation of the last solution
  // (rhs and result are full-length; fixed entries are ignored / zero).
  Eigen::VectorXd solve_with_hessian(const Eigen::VectorXd& rhs) const;

  // max(|g_x|_inf / F, |g_theta|_inf / (F L)) over free dofs; F a force scale, L the wire length.
  double scaled_residual(const Eigen::VectorXd& gradient, const PoseParams& params) const;

  const Model& model() const { return model_; }
  const Eigen::SparseMatrix<double>& hessian() const { return assembler_.matrix(); }
  const std::vector<int>& free_index() const { return assembler_.free_index(); }

 private:
  bool newton(const PoseParams& params, State& state, const SolveOptions& options, SolveReport& report);
  bool factorize(double shift);
  double force_scale(const PoseParams& params) const;

  const Model& model_;
  HessianAssembler assembler_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>> ldlt_;
  Eigen::SparseMatrix<double> shifted_;
  bool analyzed_ = false;
  double wire_length_ = 0;
};

}  // namespace bendit
