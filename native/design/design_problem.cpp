#include "design/design_problem.hpp"

#include <Eigen/Sparse>
#include <cmath>
#include <numeric>
#include <optional>
#include <stdexcept>

#include "design/parallel.hpp"
#include "design/pose_result.hpp"
#include "design/stress_sensitivity.hpp"
#include "design/supports_moved.hpp"
#include "model/energy.hpp"
#include "rod/frames.hpp"
#include "rod/bend_twist_energy.hpp"
#include "rod/cable_energy.hpp"
#include "rod/stretch_energy.hpp"
#include "solve/stress.hpp"

namespace bendit {

namespace {

// A pose's local variables in PoseResult's layout, physical units.
Eigen::VectorXd local_values(const PoseParams& p) {
  const auto ne = p.edge_stiffness.rows(), nc = p.tensions.size();
  Eigen::VectorXd y(4 * ne + 4 * nc);
  for (Eigen::Index e = 0; e < ne; ++e) y.segment<4>(4 * e) = p.edge_stiffness.row(e).transpose();
  y.segment(4 * ne, nc) = p.tensions;
  for (Eigen::Index c = 0; c < nc; ++c) y.segment<3>(4 * ne + nc + 3 * c) = p.anchors.row(c).transpose();
  return y;
}

}  // namespace

Eigen::Vector3d DesignPose::marker_position(const Eigen::VectorXd& q, int i) const {
  const Vec3 x = q.segment<3>(3 * marker_nodes[i]);
  if (marker_partners.empty() || marker_partners[i] < 0) return x;
  const double w = marker_weights[i];
  return (1 - w) * x + w * q.segment<3>(3 * marker_partners[i]);
}

DesignProblem::DesignProblem(const Model& model, std::vector<DesignPose> poses, DesignSettings settings)
    : model_(std::make_shared<const Model>(model)), poses_(std::move(poses)), settings_(std::move(settings)),
      self_weight_(model.self_weight(settings_.gravity)) {
  for (const DesignPose& pose : poses_) {
    const size_t n = pose.marker_nodes.size();
    if (static_cast<size_t>(pose.targets.rows()) != n)
      throw std::invalid_argument("design pose: one target row per marker node");
    if (!pose.marker_partners.empty() && (pose.marker_partners.size() != n || pose.marker_weights.size() != n))
      throw std::invalid_argument("design pose: marker_partners and marker_weights need one entry per marker");
  }
  if (settings_.shape_lo.size() > 0) {
    if (!settings_.shape_rods) throw std::invalid_argument("shape parameters need shape_rods");
    if (settings_.shape_hi.size() != settings_.shape_lo.size() ||
        settings_.shape_initial.size() != settings_.shape_lo.size() ||
        !(settings_.shape_hi.array() > settings_.shape_lo.array()).all())
      throw std::invalid_argument("shape bounds: one (lo, hi) with lo < hi per shape parameter, and an initial value each");
    model_ = model_with_shape(settings_.shape_initial);
  }
  reference_stiffness_ = model_->default_stiffness();
  layout_variables();
  warm_.assign(poses_.size(), model_->rest_state());
}

void DesignProblem::set_warm_states(std::vector<State> states) {
  if (states.size() != poses_.size()) throw std::invalid_argument("one warm state per pose");
  warm_ = std::move(states);
  warm_known_ = true;
  accepted_serial_ = -1;  // the tangents are not these states'
}

SolveOptions DesignProblem::solve_options() const {
  SolveOptions o = settings_.solve;
  if (!warm_known_) return o;
  if (settings_.warm_max_iterations > 0) o.max_iterations = settings_.warm_max_iterations;
  if (settings_.warm_max_load_steps > 0) o.max_load_steps = settings_.warm_max_load_steps;
  if (settings_.warm_max_backtracks > 0) o.max_backtracks = settings_.warm_max_backtracks;
  return o;
}

void DesignProblem::layout_variables() {
  std::vector<double> lo, hi;
  std::vector<bool> log_scaled;
  const auto add = [&](double l, double h, bool log = false) {
    lo.push_back(l);
    hi.push_back(h);
    log_scaled.push_back(log);
    return static_cast<int>(lo.size()) - 1;
  };
  const int ne = model_->num_edges(), nc = model_->num_cables();
  for (int t = 0; t < num_poses(); ++t) {
    const bool own = !settings_.shared_stiffness || t == 0;
    stiffness_begin_.push_back(own ? static_cast<int>(lo.size()) : stiffness_begin_[0]);
    if (settings_.optimize_stiffness && own)
      for (int i = 0; i < 4 * ne; ++i) add(settings_.stiffness_lower, 1.0, true);
    tension_begin_.push_back(static_cast<int>(lo.size()));
    for (int c = 0; c < nc; ++c) add(0.0, settings_.max_tension[c]);
  }
  anchor_index_.assign(nc, {-1, -1, -1});
  for (int c = 0; c < nc; ++c)
    for (int k = 0; k < 3; ++k)
      if (settings_.anchor_hi(c, k) > settings_.anchor_lo(c, k))
        anchor_index_[c][k] = add(settings_.anchor_lo(c, k), settings_.anchor_hi(c, k));
  shape_begin_ = static_cast<int>(lo.size());
  for (int j = 0; j < settings_.shape_lo.size(); ++j) add(settings_.shape_lo[j], settings_.shape_hi[j]);
  lower_ = Eigen::Map<Eigen::VectorXd>(lo.data(), static_cast<Eigen::Index>(lo.size()));
  upper_ = Eigen::Map<Eigen::VectorXd>(hi.data(), static_cast<Eigen::Index>(hi.size()));
  log_scaled_.resize(static_cast<Eigen::Index>(log_scaled.size()));
  for (size_t i = 0; i < log_scaled.size(); ++i) log_scaled_[static_cast<Eigen::Index>(i)] = log_scaled[i];
}

Eigen::VectorXd DesignProblem::physical(const Eigen::VectorXd& z) const {
  Eigen::VectorXd y = lower_ + (upper_ - lower_).cwiseProduct(z);
  for (Eigen::Index i = 0; i < y.size(); ++i)
    if (log_scaled_[i]) y[i] = upper_[i] * std::pow(lower_[i] / upper_[i], 1 - z[i]);
  // Inside the bounds to the last bit: at z = 1 the sum can round past them (an anchor 2e-18 m
  // outside its box made the result's own spec invalid).
  return y.cwiseMax(lower_).cwiseMin(upper_);
}

Eigen::VectorXd DesignProblem::physical_slope(const Eigen::VectorXd& z) const {
  Eigen::VectorXd slope = upper_ - lower_;
  const Eigen::VectorXd y = physical(z);
  for (Eigen::Index i = 0; i < y.size(); ++i)
    if (log_scaled_[i]) slope[i] = y[i] * std::log(upper_[i] / lower_[i]);
  return slope;
}

Eigen::VectorXd DesignProblem::initial_point() const {
  Eigen::VectorXd y = upper_;  // full stiffness
  for (int t = 0; t < num_poses(); ++t)
    for (int c = 0; c < model_->num_cables(); ++c) y[tension_begin_[t] + c] = poses_[t].base.tensions[c];
  for (int c = 0; c < model_->num_cables(); ++c)
    for (int k = 0; k < 3; ++k)
      if (anchor_index_[c][k] >= 0) y[anchor_index_[c][k]] = poses_[0].base.anchors(c, k);
  y.tail(settings_.shape_lo.size()) = settings_.shape_initial;
  // A variable without room (a cable whose max_tension is 0) stays at its bound: z = 0.
  Eigen::VectorXd z = Eigen::VectorXd::Zero(y.size());
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    if (!(upper_[i] > lower_[i])) continue;
    z[i] = log_scaled_[i] ? 1 - std::log(y[i] / upper_[i]) / std::log(lower_[i] / upper_[i])
                          : (y[i] - lower_[i]) / (upper_[i] - lower_[i]);
  }
  return z.cwiseMax(0.0).cwiseMin(1.0);
}

Eigen::VectorXd DesignProblem::shape_values(const Eigen::VectorXd& z) const {
  return physical(z).tail(settings_.shape_lo.size());
}

std::shared_ptr<const Model> DesignProblem::model_with_shape(const Eigen::VectorXd& values) const {
  return model_with_rods(settings_.shape_rods(values));
}

std::shared_ptr<const Model> DesignProblem::model_with_rods(std::vector<Eigen::MatrixX3d> rods) const {
  ModelInput input = model_->input();
  if (rods.size() != input.rods.size()) throw std::invalid_argument("shape_rods: wrong number of rods");
  for (size_t r = 0; r < rods.size(); ++r)
    if (rods[r].rows() != input.rods[r].rows())
      throw std::invalid_argument("shape_rods: the number of points of a rod changed");
  input.rods = std::move(rods);
  return std::make_shared<const Model>(input);
}

std::vector<PoseParams> DesignProblem::pose_params(const Eigen::VectorXd& z) const {
  const Eigen::VectorXd y = physical(z);
  // Only shape stages change the rest shape (and they keep the node count).
  const bool reweigh = settings_.shape_lo.size() > 0 && !settings_.gravity.isZero();
  const Eigen::MatrixX3d weight_change = reweigh ? Eigen::MatrixX3d(model_->self_weight(settings_.gravity) - self_weight_)
                                                 : Eigen::MatrixX3d::Zero(self_weight_.rows(), 3);
  std::vector<PoseParams> out;
  for (int t = 0; t < num_poses(); ++t) {
    PoseParams p = poses_[t].base;
    if (reweigh) p.node_forces += weight_change;
    if (settings_.optimize_stiffness)
      for (int e = 0; e < model_->num_edges(); ++e)
        for (int k = 0; k < 4; ++k)
          p.edge_stiffness(e, k) = y[stiffness_variable(t, e, k)] * reference_stiffness_(e, k);
    for (int c = 0; c < model_->num_cables(); ++c) {
      p.tensions[c] = y[tension_begin_[t] + c];
      for (int k = 0; k < 3; ++k)
        if (anchor_index_[c][k] >= 0) p.anchors(c, k) = y[anchor_index_[c][k]];
    }
    out.push_back(std::move(p));
  }
  return out;
}

void DesignProblem::accept(const DesignEvaluation& e) {
  warm_ = e.states;
  warm_known_ = true;
  const bool latest = e.serial == serial_ && pending_.size() == warm_.size();
  if (latest) tangents_ = std::move(pending_);
  pending_.clear();
  accepted_serial_ = latest ? serial_ : -1;
}

std::optional<State> DesignProblem::predicted_start(int t, const PoseParams& params, const Eigen::VectorXd& shape,
                                                    const State& start, const StaticSolver& previous) const {
  const Tangent& tangent = tangents_[t];
  Eigen::VectorXd rhs = tangent.dg_dy * (local_values(params) - tangent.y);
  if (tangent.dg_shape.cols() > 0) rhs += tangent.dg_shape * (shape - tangent.shape);
  const Eigen::VectorXd dq = previous.solve_with_hessian(rhs);
  if (!dq.allFinite()) return std::nullopt;
  return model_->moved_state(start, start.q - dq);
}

DesignProblem::PoseResult DesignProblem::evaluate_pose(int t, const PoseParams& params, State state,
                                                       const StaticSolver* previous,
                                                       const Eigen::VectorXd& shape) {
  PoseResult r;
  StaticSolver& solver = *solvers_[t];
  if (previous != nullptr) {
    if (std::optional<State> predicted = predicted_start(t, params, shape, state, *previous)) {
      const double from_warm = solver.scaled_residual(total_gradient(*model_, state, params), params);
      const double from_predicted = solver.scaled_residual(total_gradient(*model_, *predicted, params), params);
      if (from_predicted < from_warm) state = std::move(*predicted);
    }
  }
  const SolveReport report = solver.solve(params, state, solve_options());
  r.newton_iterations = report.iterations;
  if (!report.converged) return r;
  const DesignPose& pose = poses_[t];
  Eigen::VectorXd df_dq = Eigen::VectorXd::Zero(model_->num_dofs());
  for (size_t i = 0; i < pose.marker_nodes.size(); ++i) {
    const int k = static_cast<int>(i);
    const Vec3 d = pose.marker_position(state.q, k) - pose.targets.row(k).transpose();
    r.target += 0.5 * d.squaredNorm();
    const int partner = pose.marker_partners.empty() ? -1 : pose.marker_partners[i];
    const double w = partner < 0 ? 0.0 : pose.marker_weights[i];
    df_dq.segment<3>(3 * pose.marker_nodes[i]) += (1 - w) * d;
    if (partner >= 0) df_dq.segment<3>(3 * partner) += w * d;
    r.error_max = std::max(r.error_max, d.norm());
    r.error_sum += d.norm();
  }
  const StressAggregate stress = stress_aggregate(*model_, state, params, settings_.ks_rho);
  r.ks = stress.ks;
  r.max_ratio = stress.max_ratio;

  // d(gradient)/d(local variables), one sparse matrix for both adjoints.
  const int ne = model_->num_edges(), nc = model_->num_cables();
  const int n_local = 4 * ne + 4 * nc;
  std::vector<Eigen::Triplet<double>> triplets;
  // Without stiffness variables the stiffness stays the pose's own: scatter skips its columns
  // and the tangent's dy is zero there, so they are left zero (exact, not an approximation).
  if (settings_.optimize_stiffness) {
    add_stretch_stiffness_jacobian(*model_, state, triplets, 0);
    add_bend_twist_stiffness_jacobian(*model_, state, params, triplets, 0);
  }
  add_cable_tension_jacobian(*model_, state, params, triplets, 4 * ne);
  add_cable_anchor_jacobian(*model_, state, params, triplets, 4 * ne + nc);
  Eigen::SparseMatrix<double> dg_dy(model_->num_dofs(), n_local);
  dg_dy.setFromTriplets(triplets.begin(), triplets.end());

  const Eigen::VectorXd lambda = solver.solve_with_hessian(df_dq);
  const Eigen::VectorXd mu = solver.solve_with_hessian(stress.d_q);
  r.d_target = -(dg_dy.transpose() * lambda);
  r.d_ks = -(dg_dy.transpose() * mu);
  for (int e = 0; e < ne; ++e)
    for (int k = 0; k < 4; ++k) r.d_ks[4 * e + k] += stress.d_stiffness(e, k);
  if (!shape_models_.empty()) {
    shape_sensitivity(params, state, lambda, mu, r);
    for (size_t j = 0; j < support_velocity_.size(); ++j)
      if (support_velocity_[j].size() > 0) r.d_target_shape[j] += df_dq.dot(support_velocity_[j]);
  }
  r.dg_dy = std::move(dg_dy);
  r.state = std::move(state);
  r.ok = true;
  return r;
}

double DesignProblem::sparsity(const Eigen::VectorXd& z, Eigen::VectorXd& grad) const {
  if (!settings_.optimize_stiffness || settings_.sparsity_weight == 0) return 0;
  // R = w sum_e [(sum_t sum_k (1 - u)^2 + eps)^(1/alpha) - eps^(1/alpha)]: smooth approximate L1.
  constexpr double eps = 1e-8;
  const double inv_alpha = 1.0 / settings_.sparsity_alpha;
  const Eigen::VectorXd y = physical(z), slope = physical_slope(z);
  double r = 0;
  for (int e = 0; e < model_->num_edges(); ++e) {
    double sq = 0;
    for (int t = 0; t < num_poses(); ++t)
      for (int k = 0; k < 4; ++k) sq += std::pow(1 - y[stiffness_variable(t, e, k)], 2);
    r += std::pow(sq + eps, inv_alpha) - std::pow(eps, inv_alpha);
    const double d_sq = settings_.sparsity_weight * inv_alpha * std::pow(sq + eps, inv_alpha - 1);
    for (int t = 0; t < num_poses(); ++t)
      for (int k = 0; k < 4; ++k) {
        const int i = stiffness_variable(t, e, k);
        grad[i] += d_sq * -2 * (1 - y[i]) * slope[i];
      }
  }
  return settings_.sparsity_weight * r;
}

DesignEvaluation DesignProblem::evaluate(const Eigen::VectorXd& z, int threads) {
  DesignEvaluation ev;
  const int n_shape = static_cast<int>(settings_.shape_lo.size());
  if (n_shape > 0) {
    // A shape the model cannot represent (a zero-length or folded edge) is a rejected step.
    try {
      const Eigen::VectorXd values = shape_values(z);
      const std::vector<Eigen::MatrixX3d> rods = settings_.shape_rods(values);
      auto model = model_with_rods(rods);
      std::vector<Eigen::MatrixXd> jacobian;
      if (settings_.shape_jacobian) jacobian = settings_.shape_jacobian(values);
      for (size_t r = 0; r < jacobian.size(); ++r)  // a wrong size is a caller's bug, not a bad step
        if (jacobian.size() != rods.size() || jacobian[r].rows() != 3 * rods[r].rows() ||
            jacobian[r].cols() != n_shape)
          throw std::logic_error("shape_jacobian: expected one (3 points) x shapes matrix per rod");
      build_shape_models(std::move(model), rods, values, jacobian, threads);
    } catch (const std::invalid_argument&) {
      return ev;
    }
  }
  ev.params = pose_params(z);
  ev.serial = ++serial_;
  const int np = num_poses();
  // The last evaluation was accepted: its solvers hold the Hessians its tangents need.
  const bool tangent = accepted_serial_ == serial_ - 1 && static_cast<int>(tangents_.size()) == np;
  // One solver per pose (its ordering and symbolic factorisation are reused), rebuilt with the model.
  std::vector<std::unique_ptr<StaticSolver>> previous;
  const std::shared_ptr<const Model> previous_model = solvers_model_;  // alive while `previous` is used
  if (solvers_.empty() || solvers_model_ != model_) {
    // Shape stages keep the topology: the new solvers reuse the old ones' pattern and ordering.
    std::vector<std::unique_ptr<StaticSolver>> fresh;
    for (int t = 0; t < np; ++t)
      fresh.push_back(solvers_.empty() ? std::make_unique<StaticSolver>(*model_)
                                       : std::make_unique<StaticSolver>(*model_, *solvers_[t]));
    previous = std::move(solvers_);
    solvers_ = std::move(fresh);
    solvers_model_ = model_;
  }
  const Eigen::VectorXd shape = n_shape > 0 ? shape_values(z) : Eigen::VectorXd();
  std::vector<PoseResult> results(np);
  const State rest = n_shape > 0 ? model_->rest_state() : State();
  parallel_for(np, threads, [&](int t) {
    const StaticSolver* before = !tangent ? nullptr : previous.empty() ? solvers_[t].get() : previous[t].get();
    results[t] = evaluate_pose(t, ev.params[t], n_shape > 0 ? with_supports_of(*model_, rest, warm_[t]) : warm_[t],
                               before, shape);
  });
  pending_.clear();
  ev.newton_iterations.resize(np);
  for (int t = 0; t < np; ++t) ev.newton_iterations[t] = results[t].newton_iterations;
  for (const auto& r : results)
    if (!r.ok) return ev;
  for (int t = 0; t < np; ++t)
    pending_.push_back({std::move(results[t].dg_dy), std::move(results[t].dg_shape), local_values(ev.params[t]), shape});

  if (!scale_set_) {
    double f0 = 0;
    for (const auto& r : results) f0 += r.target;
    objective_scale_ = f0 > 0 ? f0 : 1;
    scale_set_ = true;
  }
  const int n = num_variables(), ne = model_->num_edges(), nc = model_->num_cables();
  const Eigen::VectorXd slope = physical_slope(z);  // d physical / d z
  ev.objective_gradient = Eigen::VectorXd::Zero(n);
  ev.constraints.resize(np);
  ev.constraint_gradients = Eigen::MatrixXd::Zero(np, n);
  ev.max_stress_ratio.resize(np);
  ev.error_max.resize(np);
  double objective = 0, error_sum = 0;
  int error_count = 0;
  const auto scatter = [&](int t, const Eigen::VectorXd& local, double scale, Eigen::Ref<Eigen::VectorXd> out) {
    if (settings_.optimize_stiffness)
      for (int e = 0; e < ne; ++e)
        for (int k = 0; k < 4; ++k) {
          const int i = stiffness_variable(t, e, k);
          out[i] += scale * local[4 * e + k] * reference_stiffness_(e, k) * slope[i];
        }
    for (int c = 0; c < nc; ++c) {
      out[tension_begin_[t] + c] += scale * local[4 * ne + c] * slope[tension_begin_[t] + c];
      for (int k = 0; k < 3; ++k)
        if (anchor_index_[c][k] >= 0)
          out[anchor_index_[c][k]] += scale * local[4 * ne + nc + 3 * c + k] * slope[anchor_index_[c][k]];
    }
  };
  for (int t = 0; t < np; ++t) {
    const PoseResult& r = results[t];
    const double cable = 0.5 * settings_.cable_weight * ev.params[t].tensions.squaredNorm();
    objective += (r.target + cable) / objective_scale_;
    scatter(t, r.d_target, 1.0 / objective_scale_, ev.objective_gradient);
    for (int c = 0; c < nc; ++c) {
      const int i = tension_begin_[t] + c;
      ev.objective_gradient[i] += settings_.cable_weight * ev.params[t].tensions[c] * slope[i] / objective_scale_;
    }
    Eigen::VectorXd row = Eigen::VectorXd::Zero(n);
    scatter(t, r.d_ks, 1.0, row);
    for (int j = 0; j < n_shape; ++j) {
      const int i = shape_begin_ + j;
      ev.objective_gradient[i] += r.d_target_shape[j] * slope[i] / objective_scale_;
      row[i] += r.d_ks_shape[j] * slope[i];
    }
    ev.constraint_gradients.row(t) = row.transpose();
    ev.constraints[t] = r.ks - settings_.stress_limit;
    ev.max_stress_ratio[t] = r.max_ratio;
    ev.error_max[t] = r.error_max;
    error_sum += r.error_sum;
    error_count += static_cast<int>(poses_[t].marker_nodes.size());
    ev.states.push_back(r.state);
  }
  objective += sparsity(z, ev.objective_gradient);
  ev.objective = objective;
  ev.error_mean = error_count > 0 ? error_sum / error_count : 0;
  ev.ok = true;
  return ev;
}

}  // namespace bendit
