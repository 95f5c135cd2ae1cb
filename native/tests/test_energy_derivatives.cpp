


// Every energy term's gradient and Hessian against central finite differences of the
// energy in the time-parallel chart, on a curved, twisted, joined, cable-driven model.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <functional>
#include <numeric>

#include "model/energy.hpp"
#include "rod/bend_twist_energy.hpp"
#include "rod/cable_energy.hpp"
#include "rod/stretch_energy.hpp"
#include "test_support.hpp"

namespace bendit {
namespace {

using EnergyFn = std::function<double(const Model&, const State&, const PoseParams&)>;
using GradFn = std::function<void(const Model&, const State&, const PoseParams&, Eigen::VectorXd&)>;
using HessFn = std::function<void(const Model&, const State&, const PoseParams&, HessianAssembler&)>;
using TermHessFn = void (*)(const Model&, const State&, const PoseParams&, HessianAssembler&, HessianKind);

HessFn of_kind(TermHessFn fn, HessianKind kind) {
  return [fn, kind](const Model& m, const State& s, const PoseParams& p, HessianAssembler& h) { fn(m, s, p, h, kind); };
}

struct Fixture {
  Model model;
  PoseParams params;
  State state;
  explicit Fixture(const ModelInput& input = testing::joined_rods_with_cable()) : model(input) {
    params = model.default_params();
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0.3, 3.0);
    for (int e = 0; e < model.num_edges(); ++e)
      for (int k = 0; k < 4; ++k) params.edge_stiffness(e, k) *= u(rng);
    params.tensions << 2.5;
    params.anchors.row(0) << -0.01, 0.004, -0.006;
    params.node_forces = model.self_weight(Eigen::Vector3d(0, 0, -9.81));
    params.node_forces.row(5) += Eigen::RowVector3d(0.1, -0.2, 0.05);
    state = testing::perturbed(model, model.rest_state(), 0.15, 0.4, 11);
  }
  double energy_along(const EnergyFn& fn, const Eigen::VectorXd& d, double h) const {
    return fn(model, model.moved_state(state, state.q + h * d), params);
  }
  Eigen::MatrixXd dense_hessian(const HessFn& fn) const {
    std::vector<int> all(model.num_dofs());
    std::iota(all.begin(), all.end(), 0);
    HessianAssembler h(all, model.num_dofs());
    h.begin();
    fn(model, state, params, h);
    h.finish();
    const Eigen::MatrixXd lower = Eigen::MatrixXd(h.matrix());
    Eigen::MatrixXd full = lower + lower.transpose();
    full.diagonal() = lower.diagonal();
    return full;
  }
};

void check_gradient(const Fixture& f, const EnergyFn& energy, const GradFn& grad) {
  Eigen::VectorXd g = Eigen::VectorXd::Zero(f.model.num_dofs());
  grad(f.model, f.state, f.params, g);
  for (unsigned seed = 1; seed <= 6; ++seed) {
    const Eigen::VectorXd d = testing::random_direction(f.model, seed);
    const double h = 1e-6;
    const double fd = (f.energy_along(energy, d, h) - f.energy_along(energy, d, -h)) / (2 * h);
    const double exact = g.dot(d);
    EXPECT_LT(std::abs(fd - exact), 1e-6 * std::abs(exact)) << "fd " << fd << " analytic " << exact;
  }
}

// Second directional differences of the energy: b^T H a.
void check_hessian(const Fixture& f, const EnergyFn& energy, const HessFn& hess) {
  const Eigen::MatrixXd H = f.dense_hessian(hess);
  for (unsigned seed = 1; seed <= 6; ++seed) {
    const Eigen::VectorXd a = testing::random_direction(f.model, seed);
    const Eigen::VectorXd b = testing::random_direction(f.model, seed + 100);
    const auto second_difference = [&](double h) {
      const auto e = [&](double sa, double sb) { return f.energy_along(energy, sa * a + sb * b, h); };
      return (e(1, 1) - e(1, -1) - e(-1, 1) + e(-1, -1)) / (4 * h * h);
    };
    // Richardson extrapolation of the O(h^2) central difference.
    const double h = 4e-4;
    const double fd = (4 * second_difference(h / 2) - second_difference(h)) / 3;
    const double exact = b.dot(H * a);
    EXPECT_LT(std::abs(fd - exact), 1e-6 * std::abs(exact)) << "fd " << fd << " analytic " << exact;
  }
}

// The gradient summed over two complementary index lists is the full one (the shape stages'
// differences sum only over the edges and stencils a shape parameter changes).
template <typename Add>
void check_partition(const Fixture& f, int count, const Add& add) {
  std::vector<int> even, odd;
  for (int i = 0; i < count; ++i) (i % 2 ? odd : even).push_back(i);
  Eigen::VectorXd full = Eigen::VectorXd::Zero(f.model.num_dofs()), parts = full;
  add(f.model, f.state, f.params, full, nullptr);
  add(f.model, f.state, f.params, parts, &even);
  add(f.model, f.state, f.params, parts, &odd);
  EXPECT_LT((parts - full).norm(), 1e-14 * full.norm());
  EXPECT_GT(full.norm(), 0);
}

TEST(EnergyDerivatives, StretchGradientAndHessian) {
  const Fixture f;
  check_gradient(f, stretch_energy, [](const Model& m, const State& s, const PoseParams& p, Eigen::VectorXd& g) {
    add_stretch_gradient(m, s, p, g);
  });
  check_hessian(f, stretch_energy, of_kind(add_stretch_hessian, HessianKind::Exact));
  check_partition(f, f.model.num_edges(), add_stretch_gradient);
}

TEST(EnergyDerivatives, BendTwistGradientAndHessianIncludingJoint) {
  const Fixture f;
  check_gradient(f, bend_twist_energy, [](const Model& m, const State& s, const PoseParams& p, Eigen::VectorXd& g) {
    add_bend_twist_gradient(m, s, p, g);
  });
  check_hessian(f, bend_twist_energy, of_kind(add_bend_twist_hessian, HessianKind::Exact));
  check_partition(f, static_cast<int>(f.model.stencils().size()), add_bend_twist_gradient);
}

TEST(EnergyDerivatives, BendTwistGradientAndHessianAtAJunctionOfThreeEnds) {
  const Fixture f(testing::junction_of_three_rods());
  ASSERT_EQ(f.model.junction_halves().size(), 3u);  // three ends, each read by two pairs
  check_gradient(f, bend_twist_energy, [](const Model& m, const State& s, const PoseParams& p, Eigen::VectorXd& g) {
    add_bend_twist_gradient(m, s, p, g);
  });
  check_hessian(f, bend_twist_energy, of_kind(add_bend_twist_hessian, HessianKind::Exact));
}

TEST(EnergyDerivatives, CableWithStandoffArmsGradientAndHessian) {
  const Fixture f;
  check_gradient(f, cable_energy, add_cable_gradient);
  check_hessian(f, cable_energy, of_kind(add_cable_hessian, HessianKind::Exact));
}

TEST(EnergyDerivatives, CablePassesARepeatedPointOnceWithFiniteDerivatives) {
  // Two guides moved onto one template end: the same node and standoff, one after the other.
  ModelInput twice = testing::joined_rods_with_cable();
  auto& points = twice.cables[0].points;
  points.insert(points.begin() + 1, points[1]);
  const Fixture f;
  const Model m(twice);
  ASSERT_EQ(m.cables()[0].points.size(), f.model.cables()[0].points.size());
  EXPECT_NEAR(cable_energy(m, f.state, f.params), cable_energy(f.model, f.state, f.params), 1e-15);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(m.num_dofs()), g0 = g;
  add_cable_gradient(m, f.state, f.params, g);
  add_cable_gradient(f.model, f.state, f.params, g0);
  EXPECT_LT((g - g0).cwiseAbs().maxCoeff(), 1e-15 * g0.cwiseAbs().maxCoeff());
  std::vector<int> all(m.num_dofs());
  std::iota(all.begin(), all.end(), 0);
  HessianAssembler h(all, m.num_dofs());
  h.begin();
  add_cable_hessian(m, f.state, f.params, h, HessianKind::Exact);
  h.finish();
  EXPECT_TRUE(Eigen::MatrixXd(h.matrix()).allFinite());
}

double min_eigenvalue(const Eigen::MatrixXd& h) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(h, Eigen::EigenvaluesOnly).eigenvalues().minCoeff();
}

// The convex model Newton falls back to: each term positive semi-definite where its exact
// Hessian is not, and the exact Hessian where the strains are at rest.
TEST(EnergyDerivatives, ConvexHessianIsSemidefiniteAndExactAtRest) {
  const Fixture f;
  bool some_term_indefinite = false;
  for (const TermHessFn term : {add_stretch_hessian, add_bend_twist_hessian, add_cable_hessian}) {
    const Eigen::MatrixXd exact = f.dense_hessian(of_kind(term, HessianKind::Exact));
    const Eigen::MatrixXd convex = f.dense_hessian(of_kind(term, HessianKind::Convex));
    const double scale = exact.cwiseAbs().maxCoeff();
    some_term_indefinite |= min_eigenvalue(exact) < -1e-6 * scale;
    EXPECT_GT(min_eigenvalue(convex), -1e-10 * scale);
    EXPECT_GT(convex.cwiseAbs().maxCoeff(), 0.1 * scale);  // the descent model, not nothing
  }
  EXPECT_TRUE(some_term_indefinite) << "the fixture no longer tells the two kinds apart";
  // Stretch: only a compressed edge's transverse term is dropped.
  Fixture stretched;
  stretched.state = stretched.model.moved_state(stretched.model.rest_state(), 1.02 * stretched.model.rest_state().q);
  const Eigen::MatrixXd s_exact = stretched.dense_hessian(of_kind(add_stretch_hessian, HessianKind::Exact));
  const Eigen::MatrixXd s_convex = stretched.dense_hessian(of_kind(add_stretch_hessian, HessianKind::Convex));
  EXPECT_LT((s_exact - s_convex).cwiseAbs().maxCoeff(), 1e-12 * s_exact.cwiseAbs().maxCoeff());
  Fixture rest;
  rest.state = rest.model.rest_state();
  for (const TermHessFn term : {add_stretch_hessian, add_bend_twist_hessian}) {
    const Eigen::MatrixXd exact = rest.dense_hessian(of_kind(term, HessianKind::Exact));
    const Eigen::MatrixXd convex = rest.dense_hessian(of_kind(term, HessianKind::Convex));
    EXPECT_LT((exact - convex).cwiseAbs().maxCoeff(), 1e-9 * exact.cwiseAbs().maxCoeff());
  }
}

TEST(EnergyDerivatives, TotalGradientIncludesDeadLoads) {
  const Fixture f;
  const Eigen::VectorXd g = total_gradient(f.model, f.state, f.params);
  const EnergyFn energy = total_energy;
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const Eigen::VectorXd d = testing::random_direction(f.model, seed);
    const double h = 1e-6;
    const double fd = (f.energy_along(energy, d, h) - f.energy_along(energy, d, -h)) / (2 * h);
    EXPECT_LT(std::abs(fd - g.dot(d)), 1e-6 * std::abs(g.dot(d)));
  }
}

TEST(EnergyInvariants, ZeroForceAtRest) {
  const Model m(testing::joined_rods_with_cable());
  const PoseParams p = m.default_params();
  const Eigen::VectorXd g = total_gradient(m, m.rest_state(), p);
  EXPECT_LT(g.cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_NEAR(total_energy(m, m.rest_state(), p), 0.0, 1e-18);
}

TEST(EnergyInvariants, RigidMotionLeavesElasticEnergyUnchanged) {
  const Fixture f;
  PoseParams p = f.params;
  p.node_forces.setZero();
  p.tensions.setZero();
  const double e0 = total_energy(f.model, f.state, p);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  const Eigen::Vector3d shift(0.3, -0.1, 2.0);
  State moved = f.state;
  for (int i = 0; i < f.model.num_nodes(); ++i) moved.q.segment<3>(3 * i) = R * f.state.q.segment<3>(3 * i) + shift;
  moved.tangent = f.state.tangent * R.transpose();
  moved.ref_d1 = f.state.ref_d1 * R.transpose();
  EXPECT_GT(e0, 1e-6);
  EXPECT_NEAR(total_energy(f.model, moved, p), e0, 1e-12 * e0);
}

}  // namespace
}  // namespace bendit
