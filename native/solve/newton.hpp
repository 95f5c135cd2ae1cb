// Static equilibrium: Newton's method on the total energy over the free dofs, with a
// backtracking line search, diagonal regularisation when the factorisation reports an
// indefinite Hessian, and load stepping from the rest state when a full step fails.
//
// The reduced system is numbered in a fill-reducing (AMD) order computed once from the model's
// stencil topology, and assembled straight into that order (upper triangle), so every
// factorisation runs on the assembled matrix without a permuted copy. A solve that starts
// exactly where the previous one ended, with the same stiffness, tensions and anchors (dead
// loads do not enter the Hessian), reuses that solve's final factorisation.
#pragma once
#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <limits>
#include <string>

#include "model/model.hpp"
#include "solve/hessian_assembler.hpp"
#include "solve/rigid_motions.hpp"

namespace bendit {

struct SolveOptions {
  int max_iterations = 100;  // per load step
  double tolerance = 1e-9;   // on the scaled gradient norm (see scaled_residual)
  int max_load_steps = 64;
  // Step halvings a line search may try before the Newton iteration fails (a step of 2^-40 of
  // Newton's barely moves the wire; a solve stuck there fails after many such iterations).
  int max_backtracks = 40;
  // Where the exact Hessian is indefinite and the scaled residual exceeds this, Newton steps on
  // the Hessian's convex part (HessianKind::Convex) instead of shifting the exact one (0: at
  // every indefinite iterate; infinity: never). One factorisation instead of a shift search.
  double convex_beyond_residual = std::numeric_limits<double>::infinity();
  // Line-search trials turn the rods' edges (turned_step) instead of moving nodes straight.
  // With both on, the template database's solves take a third of the time and reach the same
  // equilibria, and the design's about half (the Python layer turns both on there: the
  // finger's final error over budgets of 300-700 iterations spreads 9.7-10.8 mm with them,
  // 9.6-10.5 mm without). Off here, the plain Newton method of the solver's own tests.
  bool turn_edges = false;
  // A scaled residual within this factor of round-off's (StaticSolver::residual_floor) is
  // converged, whatever the tolerance (0: off); a floor above 1e-6 only once a Newton step no
  // longer halves the residual. The design's solves stop there: the finger's warm solves spent
  // a third of their iterations at 1e-9, the floor, on a tolerance of 1e-10.
  double round_off_factor = 0;
  // Factorise the Hessian at the solution for SolveReport::stable / neutral and for
  // solve_with_hessian. Off, both flags stay false and solve_with_hessian refuses until the
  // next solve with it on: the template database needs neither, and saves a factorisation in 12.
  bool check_stability = true;
};

struct SolveReport {
  bool converged = false;
  bool stable = false;  // the unregularised Hessian at the solution is positive definite
  // Not stable, but positive semi-definite: a motion that costs no energy (a straight wire
  // spinning about the line through its pins, a curved one turning about it).
  bool neutral = false;
  // Not stable, and the wire deforms stably: a rigid motion the supports leave free lowers the
  // energy, so it would turn about them (an arch between two pins pushed over at its crown).
  bool turns = false;
  int iterations = 0;
  int load_steps = 0;
  // The largest fraction of the loads with an equilibrium found (1 when converged). A failed
  // solve leaves the state as it was given, so this is what says how far it got.
  double load_reached = 0;
  double residual = 0;
  std::string message;
};

// The assembler StaticSolver uses: free dofs only, AMD-ordered, upper triangle.
HessianAssembler reduced_hessian_assembler(const Model& model);

class StaticSolver {
 public:
  explicit StaticSolver(const Model& model);
  // A solver for `model` reusing `layout`'s Hessian pattern and fill-reducing ordering:
  // for a model of the same topology (a design stage's rest shapes differ only in positions).
  StaticSolver(const Model& model, const StaticSolver& layout);

  // Solves in place: `state` is the warm start and receives the equilibrium.
  SolveReport solve(const PoseParams& params, State& state, const SolveOptions& options = {});

  // Solves H x = rhs on the free dofs with the factorisation of the last solution
  // (rhs and result are full-length; fixed entries are ignored / zero). Throws std::logic_error
  // after a solve without check_stability.
  Eigen::VectorXd solve_with_hessian(const Eigen::VectorXd& rhs) const;

  // max(|g_x|_inf / F, |g_theta|_inf / (F L)) over free dofs; F a force scale, L the wire length.
  double scaled_residual(const Eigen::VectorXd& gradient, const PoseParams& params) const;

  const Model& model() const { return model_; }
  // Upper triangle of the reduced Hessian, rows/columns numbered by free_index().
  const Eigen::SparseMatrix<double>& hessian() const { return assembler_.matrix(); }
  // free_index()[d] = row of global dof d in the reduced system (fill-reducing order), or -1.
  const std::vector<int>& free_index() const { return assembler_.free_index(); }

 private:
  bool newton(const PoseParams& params, State& state, const SolveOptions& options, SolveReport& report);
  // Backtracking from the full Newton `step` (Armijo; a trial that raises the energy must lower
  // the residual): the accepted state, its gradient and energy; false if no trial is accepted.
  bool line_search(const PoseParams& params, const SolveOptions& options, const Eigen::VectorXd& step,
                   double residual, State& state, Eigen::VectorXd& gradient, double& energy) const;
  bool load_stepping(const PoseParams& params, const State& state, const SolveOptions& options, State& work,
                     SolveReport& report);
  // A full vector's free dofs in the reduced system's order, and back (fixed dofs 0).
  void gather_free(const Eigen::VectorXd& full, Eigen::VectorXd& free) const;
  void scatter_free(const Eigen::VectorXd& free, Eigen::VectorXd& full) const;
  bool factorize(double shift);
  enum class Stability { Stable, Neutral, Unstable, Turns };
  static void set_stability(Stability found, SolveReport& report);
  // What the exact Hessian assembled at `state` (and its factorisation) says of the equilibrium:
  // positive definite, semi-definite with motions at no energy (report.neutral), or indefinite.
  Stability stability(const State& state) const;
  // The rows of free dofs, in the reduced system's order.
  Eigen::MatrixXd free_rows(const Eigen::MatrixXd& full) const;

  // After the exact Hessian failed to factorise: factorises `kind` (Convex: assembled here)
  // at (state, params), adding a diagonal shift only if that still fails (last_shift_ then
  // remembers it).
  bool factorize_regularised(const State& state, const PoseParams& params, HessianKind kind);
  void assemble(const State& state, const PoseParams& params, HessianKind kind = HessianKind::Exact);
  // The factorisation in ldlt_ is the unshifted, positive definite Hessian at (state, params).
  bool factorization_matches(const State& state, const PoseParams& params) const;
  void remember_factorization(const State& state, const PoseParams& params);
  double force_scale(const PoseParams& params) const;
  // The scaled residual that round-off leaves: every position carries eps |q|, which the
  // stiffest edge turns into a force of max(k_s / l, k_b / l^3) eps |q| (1e-9 N on a 10 cm wire
  // of r = 0.5 mm in 2 mm edges; bending's term wins below l = r/2).
  double residual_floor(const State& s, const PoseParams& params) const;

  const Model& model_;
  HessianAssembler assembler_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Upper, Eigen::NaturalOrdering<int>> ldlt_;
  Eigen::SparseMatrix<double> shifted_;
  bool analyzed_ = false;
  FreeRigidMotions rigid_;  // only through these can a mode cost no energy
  double wire_length_ = 0;
  double last_shift_ = 0;  // regularisation of the last indefinite factorisation
  // What the current factorisation was computed at (valid only when cache_valid_).
  bool cache_valid_ = false;
  Stability cached_stability_ = Stability::Stable;
  bool skipped_stability_ = false;  // the last solve left ldlt_ at one of its Newton iterates
  State cached_state_;
  Eigen::MatrixX4d cached_stiffness_;
  Eigen::VectorXd cached_tensions_;
  Eigen::MatrixX3d cached_anchors_;
  // Newton work vectors (reduced and full length).
  Eigen::VectorXd rhs_, step_free_, step_;
};

}  // namespace bendit
