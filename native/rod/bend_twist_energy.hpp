// Bending and twisting energy over all stencils (method.md §1):
// E = 1/2 sum_k (1/l_k) [ (kappa_k - kappa_rest_k)^T B_k (kappa_k - kappa_rest_k) + k_t,k (m_k - m_rest_k)^2 ],
// with B_k = diag(k_b1, k_b2) and k_t averaged over the stencil's two edges.
#pragma once
#include <Eigen/Core>
#include <Eigen/Sparse>
#include <vector>

#include "model/model.hpp"
#include "solve/hessian_assembler.hpp"

namespace bendit {

double bend_twist_energy(const Model& m, const State& s, const PoseParams& p);
// `only`: the stencils to sum over (all if null).
void add_bend_twist_gradient(const Model& m, const State& s, const PoseParams& p, Eigen::VectorXd& g,
                             const std::vector<int>* only = nullptr);
void add_bend_twist_hessian(const Model& m, const State& s, const PoseParams& p, HessianAssembler& h,
                            HessianKind kind = HessianKind::Exact);
// d(gradient)/d(stiffness): columns column0 + 4*e + {1, 2, 3} for k_b1, k_b2, k_t of edge e.
void add_bend_twist_stiffness_jacobian(const Model& m, const State& s,
                                       std::vector<Eigen::Triplet<double>>& out, int column0);

// Internal moments per stencil in the material frame: (M_1, M_2, M_twist), N m.
Eigen::MatrixX3d stencil_moments(const Model& m, const State& s, const PoseParams& p);

}  // namespace bendit
