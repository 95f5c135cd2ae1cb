// Stretching energy E_s = 1/2 sum_i k_s,i eps_i^2 |e_i_rest|, eps_i = |e_i| / |e_i_rest| - 1.
#pragma once
#include <Eigen/Core>
#include <Eigen/Sparse>
#include <vector>

#include "model/model.hpp"
#include "rod/frames.hpp"
#include "solve/hessian_assembler.hpp"

namespace bendit {

double stretch_energy(const Model& m, const State& s, const PoseParams& p);
// `only`: the edges to sum over (all if null).
void add_stretch_gradient(const Model& m, const State& s, const PoseParams& p, Eigen::VectorXd& g,
                          const std::vector<int>* only = nullptr);
void add_stretch_hessian(const Model& m, const State& s, const PoseParams& p, HessianAssembler& h,
                         HessianKind kind = HessianKind::Exact);
// d(gradient)/d(k_s of edge e): column column0 + 4 e (the stiffness layout of bend_twist).
void add_stretch_stiffness_jacobian(const Model& m, const State& s,
                                    std::vector<Eigen::Triplet<double>>& out, int column0);

}  // namespace bendit
