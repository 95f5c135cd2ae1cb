#include "solve/newton.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "model/energy.hpp"
#include "solve/held_hessian.hpp"
#include "solve/turned_step.hpp"

namespace bendit {
namespace {

std::vector<int> free_dof_index(const Model& m, int& num_free) {
  std::vector<int> index(m.num_dofs(), -1);
  num_free = 0;
  for (int d = 0; d < m.num_dofs(); ++d)
    if (!m.fixed_dofs()[d]) index[d] = num_free++;
  return index;
}

// Structural pattern of the reduced Hessian (lower triangle, natural free numbering) from the
// model topology: stretch edges, bend-twist stencils, and each cable segment's two route
// points (a cable's length couples neighbouring points only). It only steers the ordering; the
// assembler records the actual pattern, so a missing entry costs fill-in, never correctness.
Eigen::SparseMatrix<double> topology_pattern(const Model& m, const std::vector<int>& index, int num_free) {
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < num_free; ++i) t.emplace_back(i, i, 1.0);
  std::vector<int> rows;
  const auto couple = [&](const std::vector<int>& dofs) {
    rows.clear();
    for (const int d : dofs)
      if (index[d] >= 0) rows.push_back(index[d]);
    for (size_t a = 0; a < rows.size(); ++a)
      for (size_t b = 0; b < a; ++b) t.emplace_back(std::max(rows[a], rows[b]), std::min(rows[a], rows[b]), 1.0);
  };
  std::vector<int> dofs;
  const auto add_node = [&](int n) {
    for (int c = 0; c < 3; ++c) dofs.push_back(3 * n + c);
  };
  for (const auto& en : m.edge_nodes()) {
    dofs.clear();
    add_node(en[0]);
    add_node(en[1]);
    couple(dofs);
  }
  for (const auto& st : m.stencils()) {
    dofs.clear();
    for (const int n : st.nodes) add_node(n);
    dofs.push_back(m.theta_dof(st.e.edge));
    dofs.push_back(m.theta_dof(st.f.edge));
    couple(dofs);
  }
  const auto add_point = [&](const CablePoint& cp) {
    add_node(cp.node);
    for (int k = 0; k < cp.num_frames; ++k) {
      add_node(m.edge_nodes()[cp.frames[k].edge][0]);
      add_node(m.edge_nodes()[cp.frames[k].edge][1]);
      dofs.push_back(m.theta_dof(cp.frames[k].edge));
    }
  };
  for (const auto& cable : m.cables())
    for (size_t k = 0; k < cable.points.size(); ++k) {  // segment k -> k+1
      dofs.clear();
      add_point(cable.points[k]);
      if (k + 1 < cable.points.size()) add_point(cable.points[k + 1]);
      std::sort(dofs.begin(), dofs.end());
      dofs.erase(std::unique(dofs.begin(), dofs.end()), dofs.end());
      couple(dofs);
    }
  Eigen::SparseMatrix<double> pattern(num_free, num_free);
  pattern.setFromTriplets(t.begin(), t.end());
  return pattern;
}

// Free dofs numbered in the AMD order Eigen's SimplicialLDLT would apply to the natural
// numbering, so the assembled matrix is already the permuted one.
}  // namespace

HessianAssembler reduced_hessian_assembler(const Model& m) {
  int num_free = 0;
  std::vector<int> index = free_dof_index(m, num_free);
  if (num_free > 0) {
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>> amd;
    amd.analyzePattern(topology_pattern(m, index, num_free));
    const auto& perm = amd.permutationP().indices();
    if (perm.size() == num_free)
      for (int& i : index)
        if (i >= 0) i = perm[i];
  }
  return HessianAssembler(std::move(index), num_free, HessianAssembler::Triangle::Upper);
}

namespace {

// Round-off floors (of the wire length, and of the scaled residual): a step this small ends
// Newton at once; steps below the noise floor that no longer reduce the residual end it after
// kStalledSteps of them.
constexpr double kStepFloor = 1e-14, kFloorResidual = 1e-6;
constexpr double kNoiseStep = 1e-12, kNoiseResidual = 1e-5;
constexpr int kStalledSteps = 5;
// A step moving no node by more than this of the wire length is no progress on a stalled residual.
constexpr double kStallStep = 1e-9;
// A round-off floor (StaticSolver::residual_floor) up to this is trusted as the noise level.
constexpr double kTrustedFloor = 1e-6;
// Pivots (each against its own diagonal entry) above this leave no doubt: positive definite.
// Below it, where the supports leave a rigid motion free, the pivots cannot tell a motion that
// costs no energy (its pivot lands anywhere within about 1e-6 of zero, of either sign: a
// semicircle between two pins, -1.3e-8 at 1 mm edges, +9.5e-7 at 0.3 mm) from a soft or an
// unstable one (a column 10 % past its Euler load: -1.4e-6): the free rigid motions decide.
constexpr double kClearPivot = 1e-4;
// A free rigid motion whose energy (the Schur complement's) is at most this of w' D w
// (D = |diag H|) costs none. Such motions measure 1e-28 to 7e-17 (round-off: pinned arcs, L and
// V shapes, straight wires, on one pin or two); a 10 cm semicircle of 0.5 mm steel swinging
// under its weight between two pins 4e-10 at 2 mm edges, 6e-13 at 0.5 mm (D grows as the
// edges shrink): at about 0.1 mm edges so light a pendulum would read as neutral.
constexpr double kNeutralQuotient = 1e-15;

PoseParams scaled_loads(const PoseParams& p, double lambda) {
  PoseParams s = p;
  s.node_forces *= lambda;
  s.tensions *= lambda;
  return s;
}

}  // namespace

StaticSolver::StaticSolver(const Model& model)
    : model_(model), assembler_(reduced_hessian_assembler(model)), rigid_(model) {
  wire_length_ = model.rest_edge_length().sum();
}

StaticSolver::StaticSolver(const Model& model, const StaticSolver& layout)
    : model_(model), assembler_(layout.assembler_), rigid_(model) {
  const Model& old = layout.model_;
  // Counts only: the caller guarantees the connectivity (a design stage's fixed layout).
  if (model.num_nodes() != old.num_nodes() || model.num_edges() != old.num_edges() ||
      model.fixed_dofs() != old.fixed_dofs() || model.stencils().size() != old.stencils().size() ||
      model.num_cables() != old.num_cables())
    throw std::invalid_argument("StaticSolver: the model's topology differs from the layout's");
  wire_length_ = model.rest_edge_length().sum();
}

double StaticSolver::force_scale(const PoseParams& p) const {
  const double elastic = p.edge_stiffness.col(1).minCoeff() / (wire_length_ * wire_length_);
  return std::max({p.node_forces.rowwise().norm().sum(), p.tensions.sum(), elastic});
}

double StaticSolver::residual_floor(const State& s, const PoseParams& p) const {
  // A node's position carries round-off eps * reach, so an edge's stretch force carries
  // eps * reach * k_s / l and its bending force eps * reach * k_b / l^3: the stiffest edge's
  // larger of the two, N/m (bending wins below l = r/2 on a round wire).
  double stiffest = 0;
  for (int e = 0; e < model_.num_edges(); ++e) {
    const double l = model_.rest_edge_length()[e];
    const double bending = std::max(p.edge_stiffness(e, 1), p.edge_stiffness(e, 2)) / (l * l * l);
    stiffest = std::max({stiffest, p.edge_stiffness(e, 0) / l, bending});
  }
  const double reach = s.q.head(3 * model_.num_nodes()).cwiseAbs().maxCoeff();
  return std::numeric_limits<double>::epsilon() * stiffest * reach / force_scale(p);
}

double StaticSolver::scaled_residual(const Eigen::VectorXd& g, const PoseParams& p) const {
  const double f = force_scale(p);
  double rx = 0, rt = 0;
  const int nx = 3 * model_.num_nodes();
  for (int d = 0; d < model_.num_dofs(); ++d) {
    if (model_.fixed_dofs()[d]) continue;
    if (d < nx) rx = std::max(rx, std::abs(g[d]));
    else rt = std::max(rt, std::abs(g[d]));
  }
  return std::max(rx / f, rt / (f * wire_length_));
}

void StaticSolver::assemble(const State& state, const PoseParams& params, HessianKind kind) {
  cache_valid_ = false;
  assemble_hessian(model_, state, params, assembler_, kind);
}

bool StaticSolver::factorization_matches(const State& s, const PoseParams& p) const {
  if (!cache_valid_) return false;
  const auto same = [](const auto& a, const auto& b) {
    return a.rows() == b.rows() && a.cols() == b.cols() && (a.size() == 0 || a == b);
  };
  // Dead loads (node_forces) do not enter the Hessian.
  return same(s.q, cached_state_.q) && same(s.tangent, cached_state_.tangent) &&
         same(s.ref_d1, cached_state_.ref_d1) && same(s.ref_twist, cached_state_.ref_twist) &&
         same(p.edge_stiffness, cached_stiffness_) && same(p.tensions, cached_tensions_) &&
         same(p.anchors, cached_anchors_);
}

void StaticSolver::remember_factorization(const State& s, const PoseParams& p) {
  cached_state_ = s;
  cached_stiffness_ = p.edge_stiffness;
  cached_tensions_ = p.tensions;
  cached_anchors_ = p.anchors;
  cache_valid_ = true;
}

bool StaticSolver::factorize(double shift) {
  cache_valid_ = false;
  const Eigen::SparseMatrix<double>& h = assembler_.matrix();
  if (shift > 0) {
    shifted_ = h;
    for (int i = 0; i < shifted_.rows(); ++i) shifted_.coeffRef(i, i) += shift;
  }
  const Eigen::SparseMatrix<double>& a = shift > 0 ? shifted_ : h;
  if (!analyzed_) {
    ldlt_.analyzePattern(a);
    analyzed_ = true;
  }
  ldlt_.factorize(a);
  if (ldlt_.info() != Eigen::Success) return false;
  return (ldlt_.vectorD().array() > 0).all();
}

StaticSolver::Stability StaticSolver::stability(const State& state) const {
  const Eigen::SparseMatrix<double>& h = assembler_.matrix();
  // Each pivot against its own row (the assembled matrix is already in the factorisation's
  // order), so a soft twist dof counts as much as a stiff position.
  const Eigen::ArrayXd diagonal = h.diagonal().cwiseAbs().array().max(1e-300);
  const bool factored = ldlt_.info() == Eigen::Success;
  if (factored && (ldlt_.vectorD().array() / diagonal).minCoeff() > kClearPivot) return Stability::Stable;
  // Without a rigid motion the supports allow, nothing is that soft but by physics: the signs hold.
  if (rigid_.count() == 0) return factored && (ldlt_.vectorD().array() > 0).all() ? Stability::Stable : Stability::Unstable;
  // The free rigid motions R, and the Hessian in the basis [R, the other dofs] (one dof held per
  // motion, the one it moves most, so the basis spans all): by Sylvester's law its inertia is
  // the Hessian's, that of the held Hessian plus that of the Schur complement on R. R is exact,
  // so a motion at no cost gives a complement of round-off (H R ~ 0), never a pivot's.
  const Eigen::MatrixXd r = free_rows(rigid_.fields(model_, state));
  const Eigen::MatrixXd hr = h.selfadjointView<Eigen::Upper>() * r;
  const HeldHessian held(h, r);
  if (!held.definite()) return Stability::Unstable;
  const Eigen::MatrixXd complement = r.transpose() * hr - held.coupling_solve(hr);
  const Eigen::MatrixXd mass = r.transpose() * diagonal.matrix().asDiagonal() * r;
  const Eigen::VectorXd mu = Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd>(
                                 0.5 * (complement + complement.transpose()), mass, Eigen::EigenvaluesOnly)
                                 .eigenvalues();
  if (mu.minCoeff() < -kNeutralQuotient) return Stability::Turns;  // the held Hessian is definite
  return mu.minCoeff() <= kNeutralQuotient ? Stability::Neutral : Stability::Stable;
}

Eigen::MatrixXd StaticSolver::free_rows(const Eigen::MatrixXd& full) const {
  const auto& index = assembler_.free_index();
  Eigen::MatrixXd out(assembler_.num_free(), full.cols());
  for (size_t d = 0; d < index.size(); ++d)
    if (index[d] >= 0) out.row(index[d]) = full.row(static_cast<Eigen::Index>(d));
  return out;
}

void StaticSolver::gather_free(const Eigen::VectorXd& full, Eigen::VectorXd& free) const {
  const auto& index = assembler_.free_index();
  for (size_t d = 0; d < index.size(); ++d)
    if (index[d] >= 0) free[index[d]] = full[static_cast<Eigen::Index>(d)];
}

void StaticSolver::scatter_free(const Eigen::VectorXd& free, Eigen::VectorXd& full) const {
  const auto& index = assembler_.free_index();
  full.setZero();
  for (size_t d = 0; d < index.size(); ++d)
    if (index[d] >= 0) full[static_cast<Eigen::Index>(d)] = free[index[d]];
}

Eigen::VectorXd StaticSolver::solve_with_hessian(const Eigen::VectorXd& rhs) const {
  if (skipped_stability_) throw std::logic_error("solve_with_hessian: the last solve ran without check_stability");
  Eigen::VectorXd r(assembler_.num_free());
  gather_free(rhs, r);
  Eigen::VectorXd full(model_.num_dofs());
  scatter_free(ldlt_.solve(r), full);
  return full;
}

bool StaticSolver::factorize_regularised(const State& state, const PoseParams& p, HessianKind kind) {
  if (kind == HessianKind::Convex) {
    assemble(state, p, kind);
    if (factorize(0)) return true;
  }
  const double diag = assembler_.matrix().diagonal().cwiseAbs().maxCoeff();
  if (!std::isfinite(diag) || diag <= 0) return false;  // no scale to shift by (a NaN or empty Hessian)
  // Shifts from near the last one that worked (indefiniteness persists over a few iterations).
  double shift = std::max(1e-10 * diag, 0.1 * last_shift_);
  do {
    if (factorize(shift)) {
      last_shift_ = shift;
      return true;
    }
    shift *= 10;
  } while (shift <= 1e3 * diag);
  return false;
}

bool StaticSolver::line_search(const PoseParams& p, const SolveOptions& o, const Eigen::VectorXd& step,
                               double residual, State& state, Eigen::VectorXd& g, double& energy) const {
  const double slope = g.dot(step);
  // With turned edges, the step's part along the free rigid motions is made as a finite motion:
  // turned edges alone rebuild a wire from its first node, so a wire between two pins swinging
  // 60 degrees about them came back far off its second pin, and no step was accepted.
  const bool rigid = o.turn_edges && rigid_.count() > 0;
  const Eigen::MatrixXd fields = rigid ? rigid_.fields(model_, state) : Eigen::MatrixXd();
  const Eigen::VectorXd part = rigid ? FreeRigidMotions::part_of(model_, fields, step) : Eigen::VectorXd();
  const Eigen::VectorXd elastic = rigid ? Eigen::VectorXd(step - fields * part) : step;
  double alpha = 1;
  for (int ls = 0; ls < o.max_backtracks; ++ls, alpha *= 0.5) {
    Eigen::VectorXd q = o.turn_edges ? turned_step(model_, state.q, elastic, alpha)
                                     : Eigen::VectorXd(state.q + alpha * step);
    if (rigid) q = rigid_.moved(model_, state, q, part, alpha);
    State trial = model_.moved_state(state, q);
    const double e = total_energy(model_, trial, p);
    if (!std::isfinite(e)) continue;
    // Armijo, with room for round-off once the energy change is at machine precision.
    const double allowance = 1e-13 * (std::abs(energy) + std::abs(e));
    if (e <= energy + 1e-4 * alpha * slope + allowance) {
      Eigen::VectorXd g_trial = total_gradient(model_, trial, p);
      if (e > energy && scaled_residual(g_trial, p) > residual) continue;
      state = std::move(trial);
      g = std::move(g_trial);
      energy = e;
      return true;
    }
  }
  return false;
}

bool StaticSolver::newton(const PoseParams& p, State& state, const SolveOptions& o, SolveReport& report) {
  Eigen::VectorXd g = total_gradient(model_, state, p);
  double energy = total_energy(model_, state, p);
  double previous = std::numeric_limits<double>::infinity(), best = previous;
  int stalled = 0;  // Newton steps in a row below the noise floor that did not halve the residual
  double last_moved = 0;  // the last Newton step's largest node move, of the wire length
  rhs_.resize(assembler_.num_free());
  step_free_.resize(assembler_.num_free());
  step_.resize(model_.num_dofs());
  const double round_off = o.round_off_factor > 0 ? o.round_off_factor * residual_floor(state, p) : 0.0;
  const double tolerance = std::max(o.tolerance, round_off);
  for (int it = 0; it < o.max_iterations; ++it) {
    report.residual = scaled_residual(g, p);
    if (report.residual <= o.tolerance) return true;
    // The floor is a worst case (every coordinate off by eps * reach). Where it is small it is
    // the solves' own noise, and stopping there saves the design a third of its iterations;
    // where it is large (edges far finer than the wire's reach) a straight wire, whose
    // transverse coordinates are small, lies well below it: stop there only once a step no
    // longer halves the residual (a 0.1 m cantilever in 10^4 edges had stopped 4 % short).
    if (report.residual <= round_off && (round_off <= kTrustedFloor || report.residual > 0.5 * previous))
      return true;
    // Round-off floor: a Newton step that barely moved the wire no longer reduces a residual
    // that is already tiny. A step that moved it is progress even where the residual grew: a
    // pinned wire swinging to hang along gravity had stopped after one step, 95 % short.
    if (report.residual < 1e-7 && report.residual > 0.9 * previous && last_moved < kStallStep) return true;
    previous = report.residual;
    // A warm start at the previous solution: its final factorisation is this Hessian's.
    if (!factorization_matches(state, p)) {
      assemble(state, p);
      // An indefinite Hessian: its convex part far from equilibrium (if asked), else a shift.
      const HessianKind fallback =
          report.residual > o.convex_beyond_residual ? HessianKind::Convex : HessianKind::Exact;
      if (factorize(0)) last_shift_ = 0;
      // A residual already within the round-off floor that only went on to halve it is converged.
      else if (!factorize_regularised(state, p, fallback)) return report.residual <= tolerance;
    }
    gather_free(g, rhs_);
    rhs_ = -rhs_;
    step_free_ = ldlt_.solve(rhs_);
    scatter_free(step_free_, step_);
    const Eigen::VectorXd& step = step_;
    // Round-off floor: the Newton step no longer moves the wire measurably. The residual that
    // round-off leaves grows with the edge count and the stretch-to-bend stiffness ratio: a
    // 1 m wire of r = 0.5 mm in 0.5 mm edges under its weight keeps 1e-6 while Newton's steps
    // move its nodes by 1e-13 m, pure noise, and no longer reduce it.
    const double moved = step.head(3 * model_.num_nodes()).cwiseAbs().maxCoeff() / wire_length_;
    if (moved < kStepFloor && report.residual < kFloorResidual) return true;
    last_moved = moved;
    stalled = moved < kNoiseStep && report.residual > 0.5 * best ? stalled + 1 : 0;
    best = std::min(best, report.residual);
    if (stalled >= kStalledSteps && report.residual < kNoiseResidual) return true;

    const bool accepted = line_search(p, o, step, report.residual, state, g, energy);
    ++report.iterations;
    if (!accepted) {
      report.residual = scaled_residual(g, p);
      return report.residual <= tolerance;
    }
  }
  report.residual = scaled_residual(g, p);
  return report.residual <= tolerance;
}

// Load stepping from the rest state (supports kept where `state` has them): the load fraction
// grows after each converged step and halves after a failed one.
bool StaticSolver::load_stepping(const PoseParams& params, const State& state, const SolveOptions& o, State& work,
                                 SolveReport& report) {
  const State rest = model_.rest_state();
  Eigen::VectorXd q = rest.q;
  for (int d = 0; d < model_.num_dofs(); ++d)
    if (model_.fixed_dofs()[d]) q[d] = state.q[d];
  work = model_.moved_state(rest, q);
  double lambda = 0, step = 0.25;
  report.load_steps = 0;
  while (lambda < 1 && report.load_steps < o.max_load_steps && step > 1.0 / 4096) {
    const double target = std::min(1.0, lambda + step);
    State trial = work;
    ++report.load_steps;
    if (newton(scaled_loads(params, target), trial, o, report)) {
      work = std::move(trial);
      lambda = target;
      step *= 1.5;
    } else {
      step *= 0.5;
    }
  }
  report.load_reached = lambda;
  return lambda >= 1;
}

void StaticSolver::set_stability(Stability found, SolveReport& report) {
  report.stable = found == Stability::Stable;
  report.neutral = found == Stability::Neutral;
  report.turns = found == Stability::Turns;
}

SolveReport StaticSolver::solve(const PoseParams& params, State& state, const SolveOptions& o) {
  SolveReport report;
  skipped_stability_ = !o.check_stability;
  // Loads beyond double range would scale the residual to zero: "converged" at rest.
  if (!std::isfinite(force_scale(params))) {
    report.message = "the loads are not finite: forces, weights or tensions overflow";
    return report;
  }
  report.load_steps = 1;
  State work = state;
  const bool ok = newton(params, work, o, report) || load_stepping(params, state, o, work, report);
  report.converged = ok;
  if (ok) report.load_reached = 1;
  if (!ok) {
    char residual[32];
    std::snprintf(residual, sizeof residual, "%.3g", report.residual);  // to_string printed 1e-9 as 0.000000
    report.message = std::string("Newton did not converge (scaled residual ") + residual + ")";
    return report;
  }
  state = std::move(work);
  if (!o.check_stability) return report;
  if (factorization_matches(state, params)) {
    set_stability(cached_stability_, report);  // only definite factorisations are remembered
    return report;
  }
  assemble(state, params);
  const bool definite = factorize(0);
  const Stability found = stability(state);
  set_stability(found, report);
  if (definite) {
    remember_factorization(state, params);
    cached_stability_ = found;
  }
  if (report.turns) {
    report.message =
        "equilibrium is not a stable minimum (a rigid motion the supports leave free lowers the energy)";
  } else if (!report.stable && !report.neutral) {
    report.message = ldlt_.info() != Eigen::Success
                         ? "singular Hessian at the solution (an unsupported rigid motion?)"
                         : "equilibrium is not a stable minimum (the Hessian is indefinite)";
  }
  return report;
}

}  // namespace bendit
