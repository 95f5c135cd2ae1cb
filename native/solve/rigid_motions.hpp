// The rigid motions the supports leave free: the only motions of an elastic wire's equilibrium
// that can cost no energy (a wire between two pins turning about the line through them, one
// hanging from a single pin, one held by cables only).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "model/model.hpp"

namespace bendit {

class FreeRigidMotions {
 public:
  // Per connected piece (edges and joints), the infinitesimal rigid motions that keep every
  // fixed dof of it still; judged at the rest shape, where the fixed dofs sit in every pose.
  explicit FreeRigidMotions(const Model& model);

  int count() const { return count_; }
  // The free motions at `state` as full dof vectors, one column each: a node moves by
  // v + w x (x - c), an edge's material frame spins by w . t about it.
  Eigen::MatrixXd fields(const Model& model, const State& state) const;

  // The coefficients of `step`'s part along the free motions `fields` (fields(model, state)),
  // by least squares over the node positions.
  static Eigen::VectorXd part_of(const Model& model, const Eigen::MatrixXd& fields, const Eigen::VectorXd& step);
  // `q` (dofs reached from `from`) moved by `alpha` times that part exactly, as a finite screw
  // motion of each piece: its points on the motion's axis (the pins) stay, its edges neither
  // stretch nor twist, and each edge angle is changed so its material frame turns with it
  // under the parallel transport Model::moved_state(from, .) makes.
  Eigen::VectorXd moved(const Model& model, const State& from, const Eigen::VectorXd& q,
                        const Eigen::VectorXd& coefficients, double alpha) const;

 private:
  struct Piece {
    std::vector<int> nodes, edges;
    Eigen::Vector3d centre;
    Eigen::Matrix<double, 6, Eigen::Dynamic> basis;  // (v, w length) per free motion
  };
  std::vector<Piece> pieces_;
  double length_ = 1;  // the wire's: rotations scaled by it weigh like translations
  int count_ = 0;
};

}  // namespace bendit
