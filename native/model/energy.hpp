// Total potential energy of a pose: elastic energy + cable potentials - work of dead loads.
#pragma once
#include <Eigen/Core>

#include "model/model.hpp"
#include "solve/hessian_assembler.hpp"

namespace bendit {

double total_energy(const Model& m, const State& s, const PoseParams& p);
// Gradient with respect to all dofs (fixed ones included).
Eigen::VectorXd total_gradient(const Model& m, const State& s, const PoseParams& p);
void assemble_hessian(const Model& m, const State& s, const PoseParams& p, HessianAssembler& h,
                      HessianKind kind = HessianKind::Exact);

}  // namespace bendit
