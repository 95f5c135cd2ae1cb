// A state with its supports where another model of the same wire holds them (the shape stages'
// models at moved rest shapes).
#pragma once

#include "model/model.hpp"

namespace bendit {

// State `s` with its supports moved to where model `m` holds them: fixed positions at m's rest
// positions, a clamped edge's material frame at m's rest frame; the free dofs keep their values
// and their frames are transported (the same chart), so a shape change acts on the supports
// as the prescribed displacement it is.
State with_supports_of(const Model& m, const State& rest, const State& s);

}  // namespace bendit
