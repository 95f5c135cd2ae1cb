#include "bindings/bindings.hpp"
#include "model/model.hpp"

PYBIND11_MODULE(_native, m) {
  m.doc() = "Bend-It native core: discrete elastic rods, statics, design optimisation";
  m.attr("MECHANICS_REVISION") = bendit::kMechanicsRevision;
  m.attr("NEAR_WALL_SHARE") = bendit::kNearWallShare;
  m.attr("CLAMP_NODE_SHARE") = bendit::kClampNodeShare;
  bendit::register_rod_bindings(m);
  bendit::register_solver_bindings(m);
  bendit::register_design_bindings(m);
  bendit::register_template_bindings(m);
}
