// The free rigid motions made finite: a curved wire between two pins swung far about them
// keeps its pins, its shape and its energy, and small swings are the linear field's.
#include <gtest/gtest.h>

#include "model/energy.hpp"
#include "model/model.hpp"
#include "solve/rigid_motions.hpp"
#include "test_support.hpp"

namespace bendit {
namespace {

Model pinned_wavy_wire() {
  ModelInput in;
  in.rods.push_back(testing::wavy_polyline(21, 0.1, 7, Eigen::Vector3d::Zero()));
  in.supports.push_back({0, 0, SupportType::Pin});
  in.supports.push_back({0, 20, SupportType::Pin});
  return Model(in);
}

// Bent and twisted off its rest shape, its pins where they are held.
State bent(const Model& m, unsigned seed) {
  Eigen::VectorXd q = testing::perturbed(m, m.rest_state(), 0.05, 0.3, seed).q;
  for (int d = 0; d < m.num_dofs(); ++d)
    if (m.fixed_dofs()[d]) q[d] = m.rest_state().q[d];
  return m.moved_state(m.rest_state(), q);
}

TEST(FreeRigidMotions, AFarSwingAboutTwoPinsKeepsThePinsTheShapeAndTheEnergy) {
  const Model m = pinned_wavy_wire();
  const FreeRigidMotions rigid(m);
  ASSERT_EQ(rigid.count(), 1);
  // Bent and twisted, so the energy would show a frame that does not turn with its edge.
  const State s = bent(m, 11);
  const PoseParams p = m.default_params();
  const Eigen::VectorXd field = rigid.fields(m, s).col(0);
  const Eigen::VectorXd part = FreeRigidMotions::part_of(m, rigid.fields(m, s), field);
  ASSERT_NEAR(part[0], 1.0, 1e-12);
  // alpha scales the field to a swing of about 2 radians.
  const Eigen::Vector3d axis = s.q.segment<3>(60) - s.q.head<3>();
  const double rate = field.segment<3>(30).norm() /
                      axis.normalized().cross(s.q.segment<3>(30) - s.q.head<3>()).norm();
  const State swung = m.moved_state(s, rigid.moved(m, s, s.q, part, 2.0 / rate));
  for (int d = 0; d < m.num_dofs(); ++d)
    if (m.fixed_dofs()[d]) EXPECT_EQ(swung.q[d], s.q[d]);
  for (int e = 0; e < m.num_edges(); ++e) {
    const auto [a, b] = m.edge_nodes()[e];
    EXPECT_NEAR((swung.q.segment<3>(3 * b) - swung.q.segment<3>(3 * a)).norm(),
                (s.q.segment<3>(3 * b) - s.q.segment<3>(3 * a)).norm(), 1e-15);
  }
  const double moved = (swung.q - s.q).head(3 * m.num_nodes()).cwiseAbs().maxCoeff();
  EXPECT_GT(moved, 0.01);  // it did swing far
  EXPECT_NEAR(total_energy(m, swung, p), total_energy(m, s, p), 1e-9 * total_energy(m, s, p));
}

TEST(FreeRigidMotions, ASmallSwingIsTheLinearFieldToSecondOrder) {
  const Model m = pinned_wavy_wire();
  const FreeRigidMotions rigid(m);
  const State s = bent(m, 12);
  const Eigen::VectorXd field = rigid.fields(m, s).col(0);
  const Eigen::VectorXd part = FreeRigidMotions::part_of(m, rigid.fields(m, s), field);
  const auto gap = [&](double alpha) { return (rigid.moved(m, s, s.q, part, alpha) - (s.q + alpha * field)).norm(); };
  EXPECT_GT(gap(1e-2), 0.0);
  EXPECT_NEAR(gap(1e-3) / gap(1e-2), 1e-2, 2e-3);
  EXPECT_NEAR(gap(1e-4) / gap(1e-3), 1e-2, 2e-3);
}

TEST(FreeRigidMotions, AClampLeavesNothingFree) {
  ModelInput in;
  in.rods.push_back(testing::wavy_polyline(11, 0.1, 3, Eigen::Vector3d::Zero()));
  in.supports.push_back({0, 0, SupportType::Clamp});
  EXPECT_EQ(FreeRigidMotions(Model(in)).count(), 0);
}

}  // namespace
}  // namespace bendit
