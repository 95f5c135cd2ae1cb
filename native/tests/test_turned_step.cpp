// Newton's turned trial step: the linear step to first order, a rigid rotation kept exact.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "model/model.hpp"
#include "solve/turned_step.hpp"
#include "test_support.hpp"

namespace bendit {
namespace {

TEST(TurnedStep, AgreesWithTheLinearStepToFirstOrder) {
  const Model m(testing::joined_rods_with_cable());
  const State s = testing::perturbed(m, m.rest_state(), 0.15, 0.4, 3);
  Eigen::VectorXd step = testing::random_direction(m, 5);
  for (int d = 0; d < m.num_dofs(); ++d)
    if (m.fixed_dofs()[d]) step[d] = 0;
  const auto gap = [&](double alpha) { return (turned_step(m, s.q, step, alpha) - (s.q + alpha * step)).norm(); };
  EXPECT_GT(gap(1e-2), 0.0);
  // Second order: a tenth of the step leaves a hundredth of the gap.
  EXPECT_NEAR(gap(1e-3) / gap(1e-2), 1e-2, 2e-3);
  EXPECT_NEAR(gap(1e-4) / gap(1e-3), 1e-2, 2e-3);
}

TEST(TurnedStep, LinearisedRigidRotationBecomesTheRotationAndSupportsStay) {
  ModelInput in;
  const int nodes = 11;
  Eigen::MatrixX3d pts = Eigen::MatrixX3d::Zero(nodes, 3);
  for (int i = 0; i < nodes; ++i) pts(i, 0) = 0.01 * i;
  in.rods.push_back(pts);
  in.supports.push_back({0, 0, SupportType::Clamp});
  const Model m(in);
  const State s = m.rest_state();
  const double phi = 1.0;  // a radian: the linear step would stretch the wire by 41 %
  const Eigen::Vector3d axis = Eigen::Vector3d::UnitZ(), pivot = s.q.segment<3>(3);  // the clamp's second node
  Eigen::VectorXd step = Eigen::VectorXd::Zero(m.num_dofs());
  for (int i = 2; i < nodes; ++i) step.segment<3>(3 * i) = phi * axis.cross(s.q.segment<3>(3 * i) - pivot);
  const Eigen::VectorXd q = turned_step(m, s.q, step, 1.0);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(phi, axis).toRotationMatrix();
  for (int i = 1; i < nodes; ++i)
    EXPECT_LT((q.segment<3>(3 * i) - (pivot + R * (s.q.segment<3>(3 * i) - pivot))).norm(), 1e-12) << i;
  for (int d = 0; d < m.num_dofs(); ++d) {
    if (m.fixed_dofs()[d]) {
      EXPECT_EQ(q[d], s.q[d]);
    }
  }
}

}  // namespace
}  // namespace bendit
