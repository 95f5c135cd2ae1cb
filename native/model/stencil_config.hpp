// Gathering a bend-twist stencil's configuration from the model state.
#pragma once
#include <array>

#include "model/model.hpp"
#include "rod/bend_twist_stencil.hpp"

namespace bendit {

// Reference frame of an edge as seen along a stencil (a reversed edge flips t and d2).
void stencil_frame(const State& s, const EdgeUse& use, Vec3& d1, Vec3& d2);
StencilConfig stencil_config(const Model& m, const State& s, int k);
// Signed angle from the parallel-transported d1 of edge e to the d1 of edge f.
double reference_twist(const Model& m, const State& s, int k);

// Global dofs of a stencil's 11 local variables.
std::array<int, 11> stencil_dofs(const Model& m, const BendTwistStencil& st);
// Local (stencil) angles are sign * global angles: convert local derivatives to global ones.
void apply_angle_signs(const BendTwistStencil& st, Vec11& g);
void apply_angle_signs(const BendTwistStencil& st, Mat11& h);

}  // namespace bendit
