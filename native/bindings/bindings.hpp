// Each binding file registers one part of the native API on the module.
#pragma once
#include <pybind11/pybind11.h>

namespace bendit {
void register_rod_bindings(pybind11::module_& m);
void register_solver_bindings(pybind11::module_& m);
void register_design_bindings(pybind11::module_& m);
void register_template_bindings(pybind11::module_& m);
}  // namespace bendit
