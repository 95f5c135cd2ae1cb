#include "design/design_problem.hpp"

#include <Eigen/Sparse>
#include <cmath>
#include <numeric>
#include <optional>
#include <stdexcept>

#include "design/parallel.hpp"
#include "design/stress_sensitivity.hpp"
#include "model/energy.hpp"
#include "rod/frames.hpp"
#include "rod/bend_twist_energy.hpp"
#include "rod/cable_energy.hpp"
#include "rod/stretch_energy.hpp"
#include "solve/stress.hpp"

namespace bendit {

// Per-pose values and derivatives with respect to the pose's local variable layout
// [4 stiffness per edge | tension per cable | 3 anchor coordinates per cable] (physical units).
struct DesignProblem::PoseResult {
  bool ok = false;
  double target = 0, ks = 0, max_ratio = 0, error_max = 0, error_sum = 0;
  int newton_iterations = 0;
  Eigen::VectorXd d_target, d_ks;              // local pose variables
  Eigen::VectorXd d_target_shape, d_ks_shape;  // physical shape parameters
  State state;
  Eigen::SparseMatrix<double> dg_dy;  // the tangent (Tangent)
  Eigen::MatrixXd dg_shape;
};

namespace {

// State `s` with its supports moved to where model `m` holds them: fixed positions at m's rest
// positions, a clamped edge's material frame at m's rest frame; the free dofs keep their values
// and their frames are transported (the same chart), so a shape change acts on the supports
// as the prescribed displacement it is.
State with_supports_of(const Model& m, const State& rest, const State& s) {
  Eigen::VectorXd q = s.q;
  const int nx = 3 * m.num_nodes();
  for (int d = 0; d < nx; ++d)
    if (m.fixed_dofs()[d]) q[d] = rest.q[d];
  State out = m.moved_state(s, q);
  for (int e = 0; e < m.num_edges(); ++e) {
    const int d = m.theta_dof(e);
    if (!m.fixed_dofs()[d]) continue;
    const Vec3 t = out.tangent.row(e).transpose();
    out.q[d] = signed_angle(Vec3(out.ref_d1.row(e).transpose()), Vec3(rest.ref_d1.row(e).transpose()), t);
  }
  return m.moved_state(out, out.q);
}

// The KS at section loads `moved` (of model m, with its walls) to first order from where
// `slope` (d KS / d entry load, stencils then walls) was taken, over the stencil `rows` that
// differ and the walls, up to a constant that a difference over models cancels. A difference of
// the KS value itself is off where an entry's moment crosses zero, the kink of its ratio: a
// clamp that a shape parameter moves under an unloaded span (the sign of the KS gradient wrong).
double ks_first_order(const Model& m, const Eigen::MatrixX4d& moved, const Eigen::MatrixX4d& slope,
                      const std::vector<int>& rows) {
  const int nr = static_cast<int>(moved.rows());  // two per stencil
  double out = 0;
  for (const int k : rows) out += slope.middleRows<2>(2 * k).cwiseProduct(moved.middleRows<2>(2 * k)).sum();
  for (size_t w = 0; w < m.clamp_walls().size(); ++w)
    out += slope.row(nr + static_cast<int>(w)).dot(m.clamp_walls()[w].load(moved));
  return out;
}

// Whether `b` fixes the same dofs as `a` (rest state `ra`) at the same rest values (positions,
// clamped frames).
bool same_supports(const Model& a, const State& ra, const Model& b, const State& rb) {
  if (a.fixed_dofs() != b.fixed_dofs() || a.num_edges() != b.num_edges()) return false;
  const int nx = 3 * a.num_nodes();
  for (int d = 0; d < nx; ++d)
    if (a.fixed_dofs()[d] && ra.q[d] != rb.q[d]) return false;
  for (int e = 0; e < a.num_edges(); ++e)
    if (a.fixed_dofs()[a.theta_dof(e)] && ra.ref_d1.row(e) != rb.ref_d1.row(e)) return false;
  return true;
}

// A pose's local variables in PoseResult's layout, physical units.
Eigen::VectorXd local_values(const PoseParams& p) {
  const auto ne = p.edge_stiffness.rows(), nc = p.tensions.size();
  Eigen::VectorXd y(4 * ne + 4 * nc);
  for (Eigen::Index e = 0; e < ne; ++e) y.segment<4>(4 * e) = p.edge_stiffness.row(e).transpose();
  y.segment(4 * ne, nc) = p.tensions;
  for (Eigen::Index c = 0; c < nc; ++c) y.segment<3>(4 * ne + nc + 3 * c) = p.anchors.row(c).transpose();
  return y;
}

// g -= f, node forces (nodes x 3) as dofs: an external force's term of the energy gradient.
void subtract_forces(const Eigen::MatrixX3d& f, Eigen::VectorXd& g) {
  for (int i = 0; i < f.rows(); ++i) g.segment<3>(3 * i) -= f.row(i).transpose();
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

// d(gradient)/d(shape) by central differences of the analytic gradient at the fixed state (no
// equilibrium solves), combined with the adjoint vectors of the objective and the KS. Where all
// models hold their supports where model_ does and no cable arm moves, only the edges and
// stencils the parameter changes are differenced (the rest cancels), the KS recomputes only
// their section loads, and with two models the stretch and weight terms are exact.
void DesignProblem::shape_sensitivity(const PoseParams& params, const State& state,
                                      const Eigen::VectorXd& lambda, const Eigen::VectorXd& mu,
                                      PoseResult& r) const {
  static constexpr std::array<double, 4> four = {1.0 / 12, -8.0 / 12, 8.0 / 12, -1.0 / 12};  // at -2h..2h
  static constexpr std::array<double, 2> two = {-0.5, 0.5};                                   // at -h, h
  const int ns = static_cast<int>(shape_models_.size());
  r.d_target_shape = Eigen::VectorXd::Zero(ns);
  r.d_ks_shape = Eigen::VectorXd::Zero(ns);
  r.dg_shape.resize(model_->num_dofs(), ns);
  // model_'s stencil section loads, d KS / d entry load there, and a copy of the loads whose
  // changed rows a model overwrites and restores; gradient buffers shared by all models.
  Eigen::MatrixX4d loads = section_loads(*model_, state, params), moved = loads;
  const Eigen::MatrixX4d ks_slope = stress_ks_load_gradient(*model_, loads, settings_.ks_rho);
  const int ns_stencils = static_cast<int>(model_->stencils().size());
  Eigen::VectorXd g(model_->num_dofs()), dg(model_->num_dofs()), cable_g(model_->num_dofs());
  // A changed stencil's strains and their gradients are the state's: computed once per pose.
  std::vector<std::optional<StencilStrainGradient>> strains(model_->stencils().size());
  std::vector<Eigen::Vector3d> combined;  // per changed stencil: sum_i weight_i / h * moment_i
  std::vector<HalfLoads> combined_halves;  // the same, read on its half edges (the KS's)
  std::vector<int> all_stencils(static_cast<size_t>(ns_stencils));  // the KS rows of a whole change
  std::iota(all_stencils.begin(), all_stencils.end(), 0);
  const std::vector<int> none;  // a local change's stencils come in through `combined`
  for (int j = 0; j < ns; ++j) {
    const double h = settings_.shape_step * (settings_.shape_hi[j] - settings_.shape_lo[j]);
    const auto& models = shape_models_[j];
    const ShapeChange& change = shape_changes_[j];
    const bool exact_lengths = models.size() == 2;  // build_shape_models: then local
    bool local = !change.whole;
    for (const ShapeModel& sm : models) local = local && sm.same_supports;
    dg.setZero();
    double dks = 0;
    combined.assign(change.stencils.size(), Eigen::Vector3d::Zero());
    combined_halves.assign(change.stencils.size(), HalfLoads::Zero());
    // The KS's part goes through its moment gradient (below); a model whose clamps differ from
    // model_'s (a shape that moves a support to another node; never a local one, whose
    // supports are model_'s) has no slope for its walls.
    bool by_value = false;
    for (const ShapeModel& sm : models)
      by_value = by_value || (!local && sm.model->clamp_walls().size() != model_->clamp_walls().size());
    const std::vector<int>& rows = local ? none : change.whole ? all_stencils : change.stencils;
    for (size_t i = 0; i < models.size(); ++i) {
      const Model& m = *models[i].model;
      const double weight = (exact_lengths ? two[i] : four[i]) / h;
      g.setZero();  // stays zero with exact lengths: the stretch and weight come in at the end
      if (local) {
        if (!exact_lengths) add_stretch_gradient(m, state, params, g, &change.edges);
        for (size_t n = 0; n < change.stencils.size(); ++n) {
          const int k = change.stencils[n];
          if (!strains[k]) strains[k] = stencil_strain_gradient(*model_, state, k);
          const Eigen::Vector3d rest(m.rest_curvature()(k, 0), m.rest_curvature()(k, 1), m.rest_twist()[k]);
          // The moments from the state's strains, the axial forces at m's rest lengths.
          const Eigen::Vector3d moment = stencil_weight(m, params, k) * (strains[k]->strain - rest);
          const HalfLoads halves = half_loads(m, k, moment, stencil_axial(m, state, params, k).force);
          moved.middleRows<2>(2 * k) = halves;
          combined[n] += weight * moment;  // the stencils' gradient and KS terms at the end
          combined_halves[n] += weight * halves;
        }
        if (change.cable_arms) {  // a guide on the template: its arm turns with the frame there
          cable_g.setZero();
          add_cable_gradient(m, state, params, cable_g);
          dg += weight * cable_g;
        }
      } else {
        const State s = models[i].same_supports ? state : with_supports_of(m, models[i].rest, state);
        if (change.whole) {
          g = total_gradient(m, s, params);
          moved = section_loads(m, s, params);
        } else {  // node forces cancel in the difference; cables are cheap in full
          add_stretch_gradient(m, s, params, g, &change.edges);
          add_bend_twist_gradient(m, s, params, g, &change.stencils);
          add_cable_gradient(m, s, params, g);
          for (const int k : change.stencils) moved.middleRows<2>(2 * k) = section_load(m, s, params, k);
        }
      }
      dks += weight * (by_value ? stress_ks_of_loads(m, moved, settings_.ks_rho)
                                : ks_first_order(m, moved, ks_slope, rows));
      if (change.whole) {
        moved = loads;
      } else {
        for (const int k : change.stencils) moved.middleRows<2>(2 * k) = loads.middleRows<2>(2 * k);
      }
      if (!exact_lengths) {
        if (!settings_.gravity.isZero()) subtract_forces(m.self_weight(settings_.gravity), g);
        dg += weight * g;
      }
    }
    for (size_t n = 0; local && n < change.stencils.size(); ++n) {  // the local stencils' gradient difference
      const StencilStrainGradient& sg = *strains[change.stencils[n]];
      dks += ks_slope.middleRows<2>(2 * change.stencils[n]).cwiseProduct(combined_halves[n]).sum();
      const Eigen::Matrix<double, 11, 1> local_dg =
          combined[n][0] * sg.grad[0] + combined[n][1] * sg.grad[1] + combined[n][2] * sg.grad[2];
      for (int a = 0; a < 11; ++a) dg[sg.dofs[a]] += local_dg[a];
    }
    if (exact_lengths) add_rest_length_derivative(params, state, shape_velocity_[j], change.edges, dg);
    for (int d = 0; d < dg.size(); ++d)
      if (model_->fixed_dofs()[d]) dg[d] = 0;  // reactions: no equation to differentiate
    r.dg_shape.col(j) = dg;
    r.d_target_shape[j] = -lambda.dot(dg);
    r.d_ks_shape[j] = dks - mu.dot(dg);
  }
}

// The stretch and self-weight terms of d(gradient)/d(shape), exactly: both depend on the rest
// shape only through the rest lengths, d l_e = t_e . (v_n1 - v_n0) with the rest tangent t_e.
void DesignProblem::add_rest_length_derivative(const PoseParams& params, const State& state,
                                               const Eigen::MatrixX3d& velocity, const std::vector<int>& edges,
                                               Eigen::VectorXd& dg) const {
  const double line_density = model_->material().density * model_->material().area();
  const Eigen::MatrixX3d& x0 = model_->rest_positions();
  for (const int e : edges) {
    const auto& n = model_->edge_nodes()[e];
    const double rest = model_->rest_edge_length()[e];
    const Vec3 rest_tangent = (x0.row(n[1]) - x0.row(n[0])).transpose() / rest;
    const double dl = rest_tangent.dot((velocity.row(n[1]) - velocity.row(n[0])).transpose());
    const Vec3 d = state.q.segment<3>(3 * n[1]) - state.q.segment<3>(3 * n[0]);
    const double len = d.norm();
    // The stretch force on the second node, k_s (len / rest - 1) t, changes by -k_s len / rest^2 t dl;
    // each node's weight, half of each of its edges', by rho A dl g / 2.
    const Vec3 df = -params.edge_stiffness(e, 0) * len / (rest * rest) * dl * (d / len);
    const Vec3 dw = 0.5 * line_density * dl * settings_.gravity;
    dg.segment<3>(3 * n[0]) -= df + dw;
    dg.segment<3>(3 * n[1]) += df - dw;
  }
}

DesignProblem::ShapeChange DesignProblem::shape_change(const std::vector<ShapeModel>& models, const Model& base,
                                                       const State& base_rest) {
  // Beyond round-off (1e-16 relative) and far below a parameter step's first-order change.
  constexpr double tol = 1e-13;
  const auto differs = [](double x, double y, double scale) { return std::abs(x - y) > tol * scale; };
  const Model& a = *models[0].model;
  const int n = static_cast<int>(models.size());
  ShapeChange c;
  for (int e = 0; e < a.num_edges(); ++e) {
    bool changed = false;
    for (int i = 1; i < n && !changed; ++i)
      changed = differs(a.rest_edge_length()[e], models[i].model->rest_edge_length()[e], a.rest_edge_length()[e]);
    if (changed) c.edges.push_back(e);
  }
  std::vector<bool> edge_changed(static_cast<size_t>(a.num_edges()), false);
  for (const int e : c.edges) edge_changed[static_cast<size_t>(e)] = true;
  for (int k = 0; k < static_cast<int>(a.stencils().size()); ++k) {
    // A stencil's axial force is its edges' (stress.hpp): a changed rest length changes it.
    const BendTwistStencil& st = a.stencils()[k];
    bool changed = edge_changed[static_cast<size_t>(st.e.edge)] || edge_changed[static_cast<size_t>(st.f.edge)];
    for (int i = 1; i < n && !changed; ++i) {
      const Model& b = *models[i].model;
      changed = differs(a.rest_curvature()(k, 0), b.rest_curvature()(k, 0), 1.0) ||
                differs(a.rest_curvature()(k, 1), b.rest_curvature()(k, 1), 1.0) ||
                differs(a.rest_twist()[k], b.rest_twist()[k], 1.0) ||
                differs(a.voronoi_length()[k], b.voronoi_length()[k], a.voronoi_length()[k]);
    }
    if (changed) c.stencils.push_back(k);
  }
  for (int i = 1; i < n && !c.whole; ++i) {
    const Model& b = *models[i].model;
    for (int cable = 0; cable < a.num_cables() && !c.whole; ++cable) {
      const auto& pa = a.cables()[cable].points;
      const auto& pb = b.cables()[cable].points;
      c.whole = pa.size() != pb.size();
      for (size_t k = 0; k < pa.size() && !c.whole; ++k) {
        c.whole = pa[k].node != pb[k].node || pa[k].frame_edge != pb[k].frame_edge;
        c.cable_arms = c.cable_arms || (pa[k].arm - pb[k].arm).norm() > tol * (pa[k].arm.norm() + 1e-300);
      }
    }
  }
  if (!c.whole) add_support_changes(models, base, base_rest, c);
  return c;
}

// The edges and stencils at the supports a model moves from where base holds them (a clamped
// node's position or edge frame): with_supports_of moves the state there, so their strains
// change with the parameter even where the rest shape does not. A model that fixes other dofs
// than base makes the whole gradient differ.
void DesignProblem::add_support_changes(const std::vector<ShapeModel>& models, const Model& base,
                                        const State& base_rest, ShapeChange& c) {
  const int nn = base.num_nodes(), ne = base.num_edges();
  std::vector<bool> node_moved(nn, false), frame_moved(ne, false);
  bool any = false;
  for (const ShapeModel& sm : models) {
    if (sm.same_supports) continue;
    const Model& m = *sm.model;
    if (m.fixed_dofs() != base.fixed_dofs() || m.num_edges() != ne) {
      c.whole = true;
      return;
    }
    for (int d = 0; d < 3 * nn; ++d)
      if (base.fixed_dofs()[d] && sm.rest.q[d] != base_rest.q[d]) node_moved[d / 3] = any = true;
    for (int e = 0; e < ne; ++e)
      if (base.fixed_dofs()[base.theta_dof(e)] && sm.rest.ref_d1.row(e) != base_rest.ref_d1.row(e))
        frame_moved[e] = any = true;
  }
  if (!any) return;
  std::vector<bool> edge(ne, false), stencil(base.stencils().size(), false);
  for (const int e : c.edges) edge[e] = true;
  for (const int k : c.stencils) stencil[k] = true;
  for (int e = 0; e < ne; ++e) edge[e] = edge[e] || node_moved[base.edge_nodes()[e][0]] || node_moved[base.edge_nodes()[e][1]];
  for (size_t k = 0; k < stencil.size(); ++k) {
    const BendTwistStencil& st = base.stencils()[k];
    for (const int n : st.nodes) stencil[k] = stencil[k] || node_moved[n];
    stencil[k] = stencil[k] || frame_moved[st.e.edge] || frame_moved[st.f.edge];
  }
  c.edges.clear();
  c.stencils.clear();
  for (int e = 0; e < ne; ++e)
    if (edge[e]) c.edges.push_back(e);
  for (size_t k = 0; k < stencil.size(); ++k)
    if (stencil[k]) c.stencils.push_back(static_cast<int>(k));
}

// d(fixed position dofs)/d(shape) by the same fourth-order difference as the gradient's, where
// a model moves a support (those parameters have four models); empty where none does.
Eigen::VectorXd DesignProblem::support_velocity(const Model& base, const State& base_rest,
                                                const std::vector<ShapeModel>& models, double h) {
  static constexpr std::array<double, 4> four = {1.0 / 12, -8.0 / 12, 8.0 / 12, -1.0 / 12};  // at -2h..2h
  bool moved = false;
  for (const ShapeModel& sm : models) moved = moved || !sm.same_supports;
  if (!moved || models.size() != four.size()) return {};
  Eigen::VectorXd v = Eigen::VectorXd::Zero(base.num_dofs());
  const int nx = 3 * base.num_nodes();
  for (size_t i = 0; i < models.size(); ++i) {
    const State& rest = models[i].same_supports ? base_rest : models[i].rest;
    for (int d = 0; d < nx; ++d)
      if (base.fixed_dofs()[d]) v[d] += four[i] / h * rest.q[d];
  }
  return v;
}

DesignProblem::ShapeModel DesignProblem::shape_model(const Model& base, const State& base_rest,
                                                     std::shared_ptr<const Model> moved) {
  State rest = moved->rest_state();
  const bool same = same_supports(base, base_rest, *moved, rest);
  return {std::move(moved), same, same ? State() : std::move(rest)};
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
          p.edge_stiffness(e, k) = y[stiffness_begin_[t] + 4 * e + k] * reference_stiffness_(e, k);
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
      for (int k = 0; k < 4; ++k) sq += std::pow(1 - y[stiffness_begin_[t] + 4 * e + k], 2);
    r += std::pow(sq + eps, inv_alpha) - std::pow(eps, inv_alpha);
    const double d_sq = settings_.sparsity_weight * inv_alpha * std::pow(sq + eps, inv_alpha - 1);
    for (int t = 0; t < num_poses(); ++t)
      for (int k = 0; k < 4; ++k) {
        const int i = stiffness_begin_[t] + 4 * e + k;
        grad[i] += d_sq * -2 * (1 - y[i]) * slope[i];
      }
  }
  return settings_.sparsity_weight * r;
}

namespace {

constexpr std::array<double, 4> kFourPoint = {-2.0, -1.0, 1.0, 2.0};  // offsets, in steps h
constexpr std::array<double, 2> kTwoPoint = {-1.0, 1.0};

// d(rest positions)/d(shape_j) per node, from the rods' point Jacobians.
Eigen::MatrixX3d node_velocity(const Model& m, const std::vector<Eigen::MatrixXd>& jacobian, int j) {
  Eigen::MatrixX3d v = Eigen::MatrixX3d::Zero(m.num_nodes(), 3);
  for (int r = 0; r < m.num_rods(); ++r) {
    const auto& nodes = m.rod_nodes(r);
    for (size_t i = 0; i < nodes.size(); ++i) v.row(nodes[i]) = jacobian[r].col(j).segment<3>(3 * i).transpose();
  }
  return v;
}

}  // namespace

void DesignProblem::build_shape_models(std::shared_ptr<const Model> model, const std::vector<Eigen::MatrixX3d>& rods,
                                       const Eigen::VectorXd& values, const std::vector<Eigen::MatrixXd>& jacobian,
                                       int threads) {
  const int n_shape = static_cast<int>(values.size());
  const State rest = model->rest_state();
  const auto perturbed = [&](int j, double offset) {
    const double h = settings_.shape_step * (settings_.shape_hi[j] - settings_.shape_lo[j]);
    if (jacobian.empty()) {
      Eigen::VectorXd moved = values;
      moved[j] += offset * h;
      return shape_model(*model, rest, model_with_shape(moved));
    }
    // Rest points moved along d(points)/d(shape_j): the same first-order perturbation.
    std::vector<Eigen::MatrixX3d> moved = rods;
    for (size_t r = 0; r < rods.size(); ++r) {
      const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>> d(
          jacobian[r].col(j).data(), rods[r].rows(), 3);
      moved[r] += offset * h * d;
    }
    return shape_model(*model, rest, model_with_rods(std::move(moved)));
  };
  // With the Jacobian, a parameter first gets the models at -h and +h: where it moves no
  // support and no cable arm, their rest strains are differenced to second order, the stretch
  // and weight terms are exact (rest_length_derivative) and the KS goes through its moment
  // gradient (a two-point difference of the KS value was 2.6 % off at a sharp template);
  // elsewhere also those at -2h and +2h, a fourth-order difference of the whole gradient.
  // Building them is a fifth of a shape stage's time: in parallel where the points come from
  // the Jacobian (shape_rods is a Python callback, one at a time).
  const int workers = jacobian.empty() ? 1 : threads;
  decltype(shape_models_) models(n_shape);
  std::vector<ShapeChange> changes(n_shape);
  if (jacobian.empty()) {
    for (auto& m : models) m.resize(kFourPoint.size());
    parallel_for(4 * n_shape, workers, [&](int k) { models[k / 4][k % 4] = perturbed(k / 4, kFourPoint[k % 4]); });
    for (int j = 0; j < n_shape; ++j) changes[j] = shape_change(models[j], *model, rest);
  } else {
    for (auto& m : models) m.resize(kTwoPoint.size());
    parallel_for(2 * n_shape, workers, [&](int k) { models[k / 2][k % 2] = perturbed(k / 2, kTwoPoint[k % 2]); });
    std::vector<int> wide;
    for (int j = 0; j < n_shape; ++j) {
      changes[j] = shape_change(models[j], *model, rest);
      if (!models[j][0].same_supports || !models[j][1].same_supports || changes[j].whole) wide.push_back(j);
    }
    std::vector<std::array<ShapeModel, 2>> outer(wide.size());
    parallel_for(2 * static_cast<int>(wide.size()), workers,
                 [&](int k) { outer[k / 2][k % 2] = perturbed(wide[k / 2], kFourPoint[k % 2 == 0 ? 0 : 3]); });
    for (size_t w = 0; w < wide.size(); ++w) {
      std::vector<ShapeModel> four = {outer[w][0], models[wide[w]][0], models[wide[w]][1], outer[w][1]};
      models[wide[w]] = std::move(four);
      changes[wide[w]] = shape_change(models[wide[w]], *model, rest);
    }
  }
  std::vector<Eigen::MatrixX3d> velocity;
  std::vector<Eigen::VectorXd> supports(n_shape);
  for (int j = 0; j < n_shape; ++j) {
    velocity.push_back(models[j].size() == 2 ? node_velocity(*model, jacobian, j) : Eigen::MatrixX3d());
    const double h = settings_.shape_step * (settings_.shape_hi[j] - settings_.shape_lo[j]);
    supports[j] = support_velocity(*model, rest, models[j], h);
  }
  model_ = std::move(model);
  shape_models_ = std::move(models);
  shape_changes_ = std::move(changes);
  shape_velocity_ = std::move(velocity);
  support_velocity_ = std::move(supports);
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
          const int i = stiffness_begin_[t] + 4 * e + k;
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
