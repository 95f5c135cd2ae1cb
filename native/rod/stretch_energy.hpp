// Stretching energy E_s = 1/2 sum_i k_s,i eps_i^2 |e_i_rest|, eps_i = |e_i| / |e_i_rest| - 1.
#pragma once
#include <Eigen/Core>

#include "model/model.hpp"
#include "rod/frames.hpp"
#include "solve/hessian_assembler.hpp"

namespace bendit {

double stretch_energy(const Model& m, const State& s, const PoseParams& p);
void add_stretch_gradient(const Model& m, const State& s, const PoseParams& p, Eigen::VectorXd& g);
void add_stretch_hessian(const Model& m, const State& s, const PoseParams& p, HessianAssembler& h);
// d(gradient)/d(k_s of edge e) for every edge: column e of `out` (num_dofs x num_edges).
void add_stretch_stiffness_jacobian(const Model& m, const State& s,
                                    std::vector<Eigen::Triplet<double>>& out, int column0);

}  // namespace bendit
