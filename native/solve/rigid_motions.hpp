// Whether the supports leave some piece of the wire free to move rigidly: the only way an
// elastic rod's equilibrium can have a motion at no energy cost (a wire between two pins
// turning about the line through them, one hanging from a single pin, one held by cables only).
#pragma once

#include "model/model.hpp"

namespace bendit {

// True if a connected piece (edges and joints) admits an infinitesimal rigid motion (6 of
// them: translations, rotations about the origin) that keeps every fixed dof of it still;
// judged at the rest shape, where the fixed dofs sit in every pose.
bool admits_rigid_motion(const Model& model);

}  // namespace bendit
