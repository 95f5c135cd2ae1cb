// Newton's trial positions with each rod's edges turned rather than their ends moved along
// straight lines (a retraction of the linear step).
#pragma once
#include <Eigen/Core>

#include "model/model.hpp"

namespace bendit {

// Dofs q + alpha * step, except each rod's nodes after its first: every edge e rotates by the
// rotation its linearised change de implies (axis e x de, angle alpha |e x de| / |e|^2) and
// stretches by de's axial part; supports stay where q holds them. To first order in alpha this
// is the linear step (the same descent slope), but a large rotation adds no spurious stretch,
// which otherwise limits every Newton step of a wire swinging through a large angle.
Eigen::VectorXd turned_step(const Model& m, const Eigen::VectorXd& q, const Eigen::VectorXd& step, double alpha);

}  // namespace bendit
