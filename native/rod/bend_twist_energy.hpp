// Bending and twisting energy over all stencils (method.md §1):
// E = 1/2 sum_k (s_k - s_rest_k)^T S_k (s_k - s_rest_k), s = (kappa_1, kappa_2, twist), with the
// stencil's weight S_k its half edges' stiffness in series (StencilHalves): diag(k_b1, k_b2, k_t)
// / l_k along a straight wire, the stiffness averaged over the stencil's two edges.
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
void add_bend_twist_stiffness_jacobian(const Model& m, const State& s, const PoseParams& p,
                                       std::vector<Eigen::Triplet<double>>& out, int column0);

// Stencil k's (k_b1, k_b2, k_t): the mean of its two edges'.
Eigen::Vector3d stencil_stiffness(const Model& m, const PoseParams& p, int k);
// Stencil k's weight S (the energy's Hessian in its strains) and dS/dk_c of one of its edges'
// stiffness component c (0: k_b1, 1: k_b2, 2: k_t), given S.
Eigen::Matrix3d stencil_weight(const Model& m, const PoseParams& p, int k);
Eigen::Matrix3d stencil_weight_slope(const Model& m, const PoseParams& p, int k, const Eigen::Matrix3d& weight,
                                     int c);

// Stencil k's strains (kappa_1, kappa_2, twist) and their gradients in its global dofs (`dofs`,
// angle signs applied). They depend on the state and the topology, not on the rest shape: a
// difference over rest shapes reuses them, each shape adding only its rest strains and weight.
// The stencil's gradient is sum_c M_c grad_c with the moments M = S (strain - rest).
struct StencilStrainGradient {
  Eigen::Vector3d strain;
  std::array<Eigen::Matrix<double, 11, 1>, 3> grad;
  std::array<int, 11> dofs;
};
StencilStrainGradient stencil_strain_gradient(const Model& m, const State& s, int k);

// Stencil k's internal moment conjugate to its strains, S (s - s_rest): (M_1, M_2, M_twist), N m.
Eigen::Vector3d stencil_moment(const Model& m, const State& s, const PoseParams& p, int k);

}  // namespace bendit
