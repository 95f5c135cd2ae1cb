#include "bindings/bindings.hpp"

PYBIND11_MODULE(_native, m) {
  m.doc() = "Bend-It native core: discrete elastic rods, statics, design optimisation";
  bendit::register_rod_bindings(m);
  bendit::register_solver_bindings(m);
  bendit::register_design_bindings(m);
}
