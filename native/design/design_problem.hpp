// The design problem of method.md §2:
//   min  1/2 sum_t |S x_t - x^_t|^2 + w_c/2 sum_t |tau_t|^2 + R(p)
//   s.t. equilibrium in every pose, KS_rho(sigma_v / sigma_y) <= limit in every pose,
// over per-edge stiffness (Stage 1), per-pose tensions, shared anchor positions and the rest
// shape's parameters (the template stages: shape_sensitivity differences the rest shape).
// Gradients by the adjoint method: one extra solve per pose and per function with the
// factorisation of that pose's equilibrium.
#pragma once
#include <Eigen/Core>
#include <Eigen/Sparse>
#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "model/model.hpp"
#include "solve/newton.hpp"

namespace bendit {

struct DesignPose {
  PoseParams base;               // dead loads; initial tensions and anchors
  std::vector<int> marker_nodes;  // global node index per target
  Eigen::MatrixX3d targets;       // one row per marker node
  // A marker inside a template sits on its chord: (1 - w) x[marker_nodes[i]] + w x[partners[i]].
  // Empty, or one per marker (-1: the node alone).
  std::vector<int> marker_partners;
  std::vector<double> marker_weights;

  Eigen::Vector3d marker_position(const Eigen::VectorXd& q, int i) const;
};

struct DesignSettings {
  bool optimize_stiffness = false;
  bool shared_stiffness = false;     // one stiffness per edge for all poses (else one per pose)
  double cable_weight = 1e-6;        // w_c, m^2 per N^2 (objective in m^2)
  double sparsity_weight = 1e-2;     // w_sparse, in m^2 (scaled by the input objective)
  double sparsity_alpha = 4;
  double stiffness_lower = 1e-3;     // beta
  double stress_limit = 1.0;         // on sigma_v / sigma_y
  double ks_rho = 200;               // KS aggregation sharpness (overestimate <= ln(N)/rho)
  Eigen::VectorXd max_tension;       // per cable
  Eigen::MatrixX3d anchor_lo, anchor_hi;  // per cable; equal bounds fix a coordinate
  SolveOptions solve;
  // Once a pose has an equilibrium (a warm start from an accepted design), its solves get this
  // budget instead of `solve`'s: a warm start that fails is a step the optimiser rejects
  // anyway, and on the leg such failures had cost 60 % of the time (16 load steps each).
  int warm_max_iterations = 0;  // per load step; 0: solve's
  int warm_max_load_steps = 0;  // 0: solve's
  int warm_max_backtracks = 0;  // 0: solve's
  // Stages 2 and 3: rest-shape parameters shared by all poses. shape_rods maps their physical
  // values to the rest polylines of every rod, with a fixed number of points per rod.
  Eigen::VectorXd shape_lo, shape_hi, shape_initial;
  std::function<std::vector<Eigen::MatrixX3d>(const Eigen::VectorXd&)> shape_rods;
  // Optional: d(rest points)/d(shape) per rod, (3 * points) x shapes with rows x0, y0, z0, x1, ...
  // With it the sensitivity models come from one shape_rods call instead of 2 per parameter.
  std::function<std::vector<Eigen::MatrixXd>(const Eigen::VectorXd&)> shape_jacobian;
  double shape_step = 1e-6;  // central-difference step for d(gradient)/d(shape), per unit range
  // The wire's own weight moves with its rest shape: the poses' node_forces hold it for the
  // model passed in, and each rest shape's replaces it (the templates' extra wire weighs too).
  Eigen::Vector3d gravity = Eigen::Vector3d::Zero();
};

// One evaluation of the design functions at normalised variables z in [0,1]^n.
struct DesignEvaluation {
  bool ok = false;
  double objective = 0;
  Eigen::VectorXd objective_gradient;
  Eigen::VectorXd constraints;           // per pose: KS stress ratio - limit
  Eigen::MatrixXd constraint_gradients;  // poses x n
  Eigen::VectorXd max_stress_ratio;      // exact max per pose
  Eigen::VectorXd error_max;             // per pose, m
  double error_mean = 0;
  std::vector<State> states;
  std::vector<PoseParams> params;
  Eigen::VectorXi newton_iterations;  // per pose
  long serial = 0;  // which evaluate() call of its problem made it
};

class DesignProblem {
 public:
  DesignProblem(const Model& model, std::vector<DesignPose> poses, DesignSettings settings);

  int num_variables() const { return static_cast<int>(lower_.size()); }
  int num_poses() const { return static_cast<int>(poses_.size()); }
  // Normalised start point from the poses' initial tensions and anchors, full stiffness.
  Eigen::VectorXd initial_point() const;
  // Per-pose parameters at normalised z.
  std::vector<PoseParams> pose_params(const Eigen::VectorXd& z) const;
  // Solves every pose (warm-started from the last accepted states, moved along their tangent
  // where the last accepted evaluation was the last one) and differentiates.
  DesignEvaluation evaluate(const Eigen::VectorXd& z, int threads);
  // Makes an evaluation's equilibria the warm start of the next ones.
  void accept(const DesignEvaluation& e);
  // Warm starts for the next evaluation (one state per pose), e.g. a previous frame's equilibria.
  void set_warm_states(std::vector<State> states);
  // Physical value of each variable (stiffness ratio, tension, anchor coordinate, shape parameter).
  // Stiffness ratios are log-scaled, u = beta^(1 - z): compliance spans three decades, and a
  // linear scale gives a step near u = 1 a thousandth of the effect of the same step near beta.
  Eigen::VectorXd physical(const Eigen::VectorXd& z) const;
  // d physical / d z, per variable.
  Eigen::VectorXd physical_slope(const Eigen::VectorXd& z) const;
  const Model& model() const { return *model_; }
  // Physical shape parameters at normalised z.
  Eigen::VectorXd shape_values(const Eigen::VectorXd& z) const;
  const DesignSettings& settings() const { return settings_; }
  // The objective's normalisation (the first evaluation's target term unless set): a problem
  // continuing another's run sets the other's, so their objectives compare.
  double objective_scale() const { return objective_scale_; }
  void set_objective_scale(double scale) {
    objective_scale_ = scale;
    scale_set_ = true;
  }

 private:
  struct PoseResult;
  void layout_variables();
  SolveOptions solve_options() const;  // settings_.solve, or its warm budget once warm_known_
  int stiffness_variable(int t, int e, int k) const { return stiffness_begin_[t] + 4 * e + k; }
  // The difference step of shape parameter j: shape_step of its range.
  double shape_step_size(int j) const { return settings_.shape_step * (settings_.shape_hi[j] - settings_.shape_lo[j]); }
  // Solves pose t with its own solver (solvers_[t]: one thread each), so not const.
  PoseResult evaluate_pose(int t, const PoseParams& params, State state, const StaticSolver* previous,
                           const Eigen::VectorXd& shape);
  std::shared_ptr<const Model> model_with_shape(const Eigen::VectorXd& values) const;
  std::shared_ptr<const Model> model_with_rods(std::vector<Eigen::MatrixX3d> rods) const;
  // A model at a shape moved by +-h along one parameter, and whether it holds its supports where
  // model_ does (then a state of model_ is already one of it: no frames to re-transport).
  struct ShapeModel {
    std::shared_ptr<const Model> model;
    bool same_supports = false;
    State rest;  // the model's rest state, kept where it moves the supports (with_supports_of)
  };
  static ShapeModel shape_model(const Model& base, const State& base_rest, std::shared_ptr<const Model> moved);
  // What a shape parameter's models differ in: the edges whose rest length and the
  // stencils whose rest strains or Voronoi length differ, with those at a support that a model
  // moves from where base holds it (their state moves there, with_supports_of), and whether a
  // cable point or which dofs are fixed differs (then the whole gradient is differenced). Only
  // those enter the difference of gradients (a template moves its own nodes; on a curved rod
  // rotated out of its plane the transported rest frames beyond it turn too, and show here).
  struct ShapeChange {
    std::vector<int> edges, stencils;
    bool whole = false;
    bool cable_arms = false;  // only the arms of cable points on the template move
    // A junction pair's frame offset moves with the shape (model.hpp): its strains at the state
    // are each model's own, so the changed stencils are differenced model by model (the local
    // difference, with model_'s strains, had missed most of the shape's effect there).
    bool frame_offsets = false;
  };
  static ShapeChange shape_change(const std::vector<ShapeModel>& models, const Model& base, const State& base_rest);
  static void add_support_changes(const std::vector<ShapeModel>& models, const Model& base, const State& base_rest,
                                  ShapeChange& c);
  static Eigen::VectorXd support_velocity(const Model& base, const State& base_rest,
                                          const std::vector<ShapeModel>& models, double h);
  void shape_sensitivity(const PoseParams& params, const State& state, const Eigen::VectorXd& lambda,
                         const Eigen::VectorXd& mu, PoseResult& r) const;
  double sparsity(const Eigen::VectorXd& z, Eigen::VectorXd& grad) const;

  std::shared_ptr<const Model> model_;  // at the current shape
  // Per shape parameter, the models at -h, +h (the stretch and weight terms exact, the KS
  // through its moment gradient), or, where the parameter moves a support or a cable arm (or
  // without the Jacobian), at -2h, -h, +h, +2h (a fourth-order difference of the whole
  // gradient and of the KS value), and what they change.
  std::vector<std::vector<ShapeModel>> shape_models_;
  std::vector<ShapeChange> shape_changes_;
  // Per parameter with two models: d(rest positions)/d(parameter) per node (else empty).
  std::vector<Eigen::MatrixX3d> shape_velocity_;
  // Per parameter whose models move a support: d(fixed position dofs)/d(parameter), zero at
  // the free dofs (else empty); a marker on a moved support moves with it, not through the
  // equilibrium (the adjoint sees the free dofs only).
  std::vector<Eigen::VectorXd> support_velocity_;
  void build_shape_models(std::shared_ptr<const Model> model, const std::vector<Eigen::MatrixX3d>& rods,
                          const Eigen::VectorXd& values, const std::vector<Eigen::MatrixXd>& jacobian, int threads);
  void add_rest_length_derivative(const PoseParams& params, const State& state, const Eigen::MatrixX3d& velocity,
                                  const std::vector<int>& edges, Eigen::VectorXd& dg) const;
  int shape_begin_ = 0;
  std::vector<DesignPose> poses_;
  DesignSettings settings_;
  Eigen::VectorXd lower_, upper_;
  Eigen::Array<bool, Eigen::Dynamic, 1> log_scaled_;  // stiffness variables
  // Variable indices: stiffness_begin_[t] (4 per edge), tension_begin_[t] (per cable), anchor_index_
  // (3 per cable, -1 fixed).
  std::vector<int> stiffness_begin_, tension_begin_;
  std::vector<std::array<int, 3>> anchor_index_;
  Eigen::MatrixX4d reference_stiffness_;
  double objective_scale_ = 1;
  bool scale_set_ = false;
  std::vector<State> warm_;
  bool warm_known_ = false;  // warm_ holds equilibria (else the rest state: a cold solve)
  // The equilibrium's first-order change per pose, at the last evaluation: the next one starts
  // Newton from q - H^-1 (dg/dy dy + dg/ds ds) where that has the lower residual (the solver
  // still holds that H). A warm start had cost the finger's shape stages 5.4 Newton steps a solve.
  struct Tangent {
    Eigen::SparseMatrix<double> dg_dy;  // d gradient / d local variables (PoseResult layout)
    Eigen::MatrixXd dg_shape;            // d gradient / d physical shape parameters (dofs x shapes)
    Eigen::VectorXd y, shape;            // the local variables and shape parameters there
  };
  std::vector<Tangent> tangents_, pending_;  // valid for accepted_serial_ == serial_
  long serial_ = 0, accepted_serial_ = -1;
  std::optional<State> predicted_start(int t, const PoseParams& params, const Eigen::VectorXd& shape,
                                       const State& start, const StaticSolver& previous) const;
  Eigen::MatrixX3d self_weight_;  // of the model passed in, which the poses' node_forces include
  std::vector<std::unique_ptr<StaticSolver>> solvers_;  // per pose, for solvers_model_
  std::shared_ptr<const Model> solvers_model_;          // keeps the solvers' model alive
};

}  // namespace bendit
