// Static solver; solves release the GIL so poses can run on Python threads in parallel.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "bindings/bindings.hpp"
#include "solve/newton.hpp"

namespace py = pybind11;

namespace bendit {

void register_solver_bindings(py::module_& m) {
  py::class_<SolveReport>(m, "SolveReport")
      .def_readonly("converged", &SolveReport::converged)
      .def_readonly("stable", &SolveReport::stable)
      .def_readonly("neutral", &SolveReport::neutral)
      .def_readonly("turns", &SolveReport::turns)
      .def_readonly("iterations", &SolveReport::iterations)
      .def_readonly("load_steps", &SolveReport::load_steps)
      .def_readonly("load_reached", &SolveReport::load_reached)
      .def_readonly("residual", &SolveReport::residual)
      .def_readonly("message", &SolveReport::message);

  py::class_<StaticSolver>(m, "StaticSolver")
      .def(py::init<const Model&>(), py::keep_alive<1, 2>())
      .def("solve",
           [](StaticSolver& s, const PoseParams& p, State& state, int max_iterations, double tolerance,
              int max_load_steps, double convex_beyond_residual, bool turn_edges, double round_off_factor,
              int max_backtracks, bool check_stability) {
             SolveOptions o;
             o.check_stability = check_stability;
             o.max_backtracks = max_backtracks;
             o.convex_beyond_residual = convex_beyond_residual;
             o.turn_edges = turn_edges;
             o.round_off_factor = round_off_factor;
             o.max_iterations = max_iterations;
             o.tolerance = tolerance;
             o.max_load_steps = max_load_steps;
             py::gil_scoped_release release;
             return s.solve(p, state, o);
           },
           py::arg("params"), py::arg("state"), py::arg("max_iterations") = SolveOptions{}.max_iterations,
           py::arg("tolerance") = SolveOptions{}.tolerance, py::arg("max_load_steps") = SolveOptions{}.max_load_steps,
           py::arg("convex_beyond_residual") = SolveOptions{}.convex_beyond_residual,
           py::arg("turn_edges") = SolveOptions{}.turn_edges,
           py::arg("round_off_factor") = SolveOptions{}.round_off_factor,
           py::arg("max_backtracks") = SolveOptions{}.max_backtracks,
           py::arg("check_stability") = SolveOptions{}.check_stability)
      .def("solve_with_hessian", &StaticSolver::solve_with_hessian);
}

}  // namespace bendit
