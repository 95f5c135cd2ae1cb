// Bending and twisting energy over all stencils (method.md §1):
// E = 1/2 sum_k (1/l_k) [ (kappa_k - kappa_rest_k)^T B_k (kappa_k - kappa_rest_k) + k_t,k (m_k - m_rest_k)^2 ],
// with B_k = diag(k_b1, k_b2) and k_t averaged over the stencil's two edges.
#pragma once
#include <Eigen/Core>
#include <Eigen/Sparse>
#include <array>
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

// Stencil k's strains (kappa_1, kappa_2, twist), their gradients in its global dofs (`dofs`,
// angle signs applied) and its stiffness (k_b1, k_b2, k_t, the mean of its edges'). They depend
// on the state and the topology, not on the rest shape: a difference over rest shapes reuses
// them, each shape adding only its rest strains and Voronoi length. The stencil's gradient is
// sum_c M_c grad_c with the moments M = stiffness .* (strain - rest) / l.
struct StencilStrainGradient {
  Eigen::Vector3d strain, stiffness;
  std::array<Eigen::Matrix<double, 11, 1>, 3> grad;
  std::array<int, 11> dofs;
};
StencilStrainGradient stencil_strain_gradient(const Model& m, const State& s, const PoseParams& p, int k);

// Stencil k's internal moment in the material frame: (M_1, M_2, M_twist), N m.
Eigen::Vector3d stencil_moment(const Model& m, const State& s, const PoseParams& p, int k);

}  // namespace bendit
