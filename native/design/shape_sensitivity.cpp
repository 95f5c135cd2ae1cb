// The shape stages' sensitivity of DesignProblem (design_problem.hpp): the models at rest shapes
// moved along each shape parameter, and d(gradient)/d(shape) by differences over them.
#include <Eigen/Core>
#include <array>
#include <numeric>
#include <optional>

#include "design/design_problem.hpp"
#include "design/parallel.hpp"
#include "design/pose_result.hpp"
#include "design/stress_sensitivity.hpp"
#include "design/supports_moved.hpp"
#include "model/energy.hpp"
#include "rod/bend_twist_energy.hpp"
#include "rod/cable_energy.hpp"
#include "rod/stretch_energy.hpp"
#include "solve/stress.hpp"

namespace bendit {
namespace {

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

// g -= f, node forces (nodes x 3) as dofs: an external force's term of the energy gradient.
void subtract_forces(const Eigen::MatrixX3d& f, Eigen::VectorXd& g) {
  for (int i = 0; i < f.rows(); ++i) g.segment<3>(3 * i) -= f.row(i).transpose();
}

// Central differences: the models' offsets, in steps h, and the weights of their values.
constexpr std::array<double, 4> kFourPoint = {-2.0, -1.0, 1.0, 2.0};
constexpr std::array<double, 4> kFourPointWeight = {1.0 / 12, -8.0 / 12, 8.0 / 12, -1.0 / 12};
constexpr std::array<double, 2> kTwoPoint = {-1.0, 1.0};
constexpr std::array<double, 2> kTwoPointWeight = {-0.5, 0.5};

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

// d(gradient)/d(shape) by central differences of the analytic gradient at the fixed state (no
// equilibrium solves), combined with the adjoint vectors of the objective and the KS. Where all
// models hold their supports where model_ does and no cable arm moves, only the edges and
// stencils the parameter changes are differenced (the rest cancels), the KS recomputes only
// their section loads, and with two models the stretch and weight terms are exact.
void DesignProblem::shape_sensitivity(const PoseParams& params, const State& state,
                                      const Eigen::VectorXd& lambda, const Eigen::VectorXd& mu,
                                      PoseResult& r) const {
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
    const double h = shape_step_size(j);
    const auto& models = shape_models_[j];
    const ShapeChange& change = shape_changes_[j];
    const bool exact_lengths = models.size() == 2;  // build_shape_models: then local
    bool local = !change.whole && !change.frame_offsets;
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
      const double weight = (exact_lengths ? kTwoPointWeight[i] : kFourPointWeight[i]) / h;
      g.setZero();  // stays zero with exact lengths: the stretch and weight come in at the end
      if (local) {
        if (!exact_lengths) add_stretch_gradient(m, state, params, g, &change.edges);
        for (size_t n = 0; n < change.stencils.size(); ++n) {
          const int k = change.stencils[n];
          if (!strains[k]) strains[k] = stencil_strain_gradient(*model_, state, k);
          // The moments from the state's strains, the axial forces at m's rest lengths.
          const Eigen::Vector3d moment = stencil_weight(m, params, k) * (strains[k]->strain - m.rest_strain(k));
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
    for (int i = 1; i < n; ++i) {  // a frame offset is compared even where an edge changed
      const Model& b = *models[i].model;
      const bool turned = differs(a.frame_offset(k), b.frame_offset(k), 1.0);
      c.frame_offsets = c.frame_offsets || turned;
      changed = changed || turned || differs(a.rest_curvature()(k, 0), b.rest_curvature()(k, 0), 1.0) ||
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
        c.whole = pa[k].node != pb[k].node || !pa[k].same_arm(pb[k]);
        for (int f = 0; f < pa[k].num_frames && !c.whole; ++f) {
          const Eigen::Vector3d& arm = pa[k].frames[f].arm;
          c.cable_arms = c.cable_arms || (arm - pb[k].frames[f].arm).norm() > tol * (arm.norm() + 1e-300);
        }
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
  bool moved = false;
  for (const ShapeModel& sm : models) moved = moved || !sm.same_supports;
  if (!moved || models.size() != kFourPointWeight.size()) return {};
  Eigen::VectorXd v = Eigen::VectorXd::Zero(base.num_dofs());
  const int nx = 3 * base.num_nodes();
  for (size_t i = 0; i < models.size(); ++i) {
    const State& rest = models[i].same_supports ? base_rest : models[i].rest;
    for (int d = 0; d < nx; ++d)
      if (base.fixed_dofs()[d]) v[d] += kFourPointWeight[i] / h * rest.q[d];
  }
  return v;
}

DesignProblem::ShapeModel DesignProblem::shape_model(const Model& base, const State& base_rest,
                                                     std::shared_ptr<const Model> moved) {
  State rest = moved->rest_state();
  const bool same = same_supports(base, base_rest, *moved, rest);
  return {std::move(moved), same, same ? State() : std::move(rest)};
}

void DesignProblem::build_shape_models(std::shared_ptr<const Model> model, const std::vector<Eigen::MatrixX3d>& rods,
                                       const Eigen::VectorXd& values, const std::vector<Eigen::MatrixXd>& jacobian,
                                       int threads) {
  const int n_shape = static_cast<int>(values.size());
  const State rest = model->rest_state();
  const auto perturbed = [&](int j, double offset) {
    const double h = shape_step_size(j);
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
      if (!models[j][0].same_supports || !models[j][1].same_supports || changes[j].whole ||
          changes[j].frame_offsets)
        wide.push_back(j);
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
    const double h = shape_step_size(j);
    supports[j] = support_velocity(*model, rest, models[j], h);
  }
  model_ = std::move(model);
  shape_models_ = std::move(models);
  shape_changes_ = std::move(changes);
  shape_velocity_ = std::move(velocity);
  support_velocity_ = std::move(supports);
}

}  // namespace bendit
