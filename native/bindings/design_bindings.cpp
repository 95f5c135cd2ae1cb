// Design problems and the optimiser; optimisation runs without the GIL, progress is polled.
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/stl.h>

#include <memory>
#include <stdexcept>

#include "bindings/bindings.hpp"
#include "design/optimizer.hpp"

namespace py = pybind11;

namespace bendit {
namespace {

// A Python ValueError from a rest-shape callback (a user template whose expressions have no
// value at this point of its box) is a shape the model cannot hold: DesignProblem::evaluate
// rejects that step, as it does a zero-length edge. It had ended Stage 3 as "nlopt failure".
template <class Result>
std::function<Result(const Eigen::VectorXd&)> rejecting_value_errors(std::function<Result(const Eigen::VectorXd&)> f) {
  if (!f) return f;
  return [f = std::move(f)](const Eigen::VectorXd& values) -> Result {
    try {
      return f(values);
    } catch (py::error_already_set& e) {
      const py::gil_scoped_acquire gil;  // the optimiser runs without it
      if (!e.matches(PyExc_ValueError)) throw;
      throw std::invalid_argument(e.what());
    }
  };
}

}  // namespace

void register_design_bindings(py::module_& m) {
  py::class_<DesignPose>(m, "DesignPose")
      .def(py::init<>())
      .def_readwrite("base", &DesignPose::base)
      .def_readwrite("marker_nodes", &DesignPose::marker_nodes)
      .def_readwrite("targets", &DesignPose::targets)
      .def_readwrite("marker_partners", &DesignPose::marker_partners)
      .def_readwrite("marker_weights", &DesignPose::marker_weights);

  py::class_<DesignSettings>(m, "DesignSettings")
      .def(py::init<>())
      .def_readwrite("optimize_stiffness", &DesignSettings::optimize_stiffness)
      .def_readwrite("shared_stiffness", &DesignSettings::shared_stiffness)
      .def_readwrite("cable_weight", &DesignSettings::cable_weight)
      .def_readwrite("sparsity_weight", &DesignSettings::sparsity_weight)
      .def_readwrite("sparsity_alpha", &DesignSettings::sparsity_alpha)
      .def_readwrite("stiffness_lower", &DesignSettings::stiffness_lower)
      .def_readwrite("stress_limit", &DesignSettings::stress_limit)
      .def_readwrite("ks_rho", &DesignSettings::ks_rho)
      .def_readwrite("max_tension", &DesignSettings::max_tension)
      .def_readwrite("anchor_lo", &DesignSettings::anchor_lo)
      .def_readwrite("anchor_hi", &DesignSettings::anchor_hi)
      .def_readwrite("shape_lo", &DesignSettings::shape_lo)
      .def_readwrite("shape_hi", &DesignSettings::shape_hi)
      .def_readwrite("shape_initial", &DesignSettings::shape_initial)
      .def_readwrite("shape_step", &DesignSettings::shape_step)
      .def_readwrite("gravity", &DesignSettings::gravity)
      .def_property(
          "shape_rods", [](const DesignSettings& s) { return s.shape_rods; },
          [](DesignSettings& s, std::function<std::vector<Eigen::MatrixX3d>(const Eigen::VectorXd&)> f) {
            s.shape_rods = rejecting_value_errors(std::move(f));
          })
      .def_property(
          "shape_jacobian", [](const DesignSettings& s) { return s.shape_jacobian; },
          [](DesignSettings& s, std::function<std::vector<Eigen::MatrixXd>(const Eigen::VectorXd&)> f) {
            s.shape_jacobian = rejecting_value_errors(std::move(f));
          })
      .def(
          "set_solver",
          [](DesignSettings& s, int max_iterations, double tolerance, int max_load_steps,
             double convex_beyond_residual, bool turn_edges, double round_off_factor) {
            s.solve.max_iterations = max_iterations;
            s.solve.tolerance = tolerance;
            s.solve.max_load_steps = max_load_steps;
            s.solve.convex_beyond_residual = convex_beyond_residual;
            s.solve.turn_edges = turn_edges;
            s.solve.round_off_factor = round_off_factor;
          },
          py::arg("max_iterations"), py::arg("tolerance"),
          py::arg("max_load_steps") = SolveOptions{}.max_load_steps,
          py::arg("convex_beyond_residual") = SolveOptions{}.convex_beyond_residual,
          py::arg("turn_edges") = SolveOptions{}.turn_edges,
          py::arg("round_off_factor") = SolveOptions{}.round_off_factor)
      .def_readwrite("warm_max_iterations", &DesignSettings::warm_max_iterations)
      .def_readwrite("warm_max_load_steps", &DesignSettings::warm_max_load_steps)
      .def_readwrite("warm_max_backtracks", &DesignSettings::warm_max_backtracks);

  py::class_<DesignEvaluation>(m, "DesignEvaluation")
      .def_readonly("ok", &DesignEvaluation::ok)
      .def_readonly("objective", &DesignEvaluation::objective)
      .def_readonly("objective_gradient", &DesignEvaluation::objective_gradient)
      .def_readonly("constraints", &DesignEvaluation::constraints)
      .def_readonly("constraint_gradients", &DesignEvaluation::constraint_gradients)
      .def_readonly("max_stress_ratio", &DesignEvaluation::max_stress_ratio)
      .def_readonly("error_max", &DesignEvaluation::error_max)
      .def_readonly("error_mean", &DesignEvaluation::error_mean)
      .def_readonly("states", &DesignEvaluation::states)
      .def_readonly("newton_iterations", &DesignEvaluation::newton_iterations)
      .def_readonly("params", &DesignEvaluation::params);

  py::class_<DesignProblem>(m, "DesignProblem")
      .def(py::init<const Model&, std::vector<DesignPose>, DesignSettings>(), py::keep_alive<1, 2>())
      .def_property_readonly("num_variables", &DesignProblem::num_variables)
      .def("initial_point", &DesignProblem::initial_point)
      .def("pose_params", &DesignProblem::pose_params)
      .def("set_warm_states", &DesignProblem::set_warm_states)
      .def("accept", &DesignProblem::accept)
      .def_property("objective_scale", &DesignProblem::objective_scale, &DesignProblem::set_objective_scale)
      .def("shape_values", &DesignProblem::shape_values)
      .def("evaluate", [](DesignProblem& p, const Eigen::VectorXd& z, int threads) {
        py::gil_scoped_release release;
        return p.evaluate(z, threads);
      }, py::arg("z"), py::arg("threads") = 1);

  py::class_<DesignProgress>(m, "DesignProgress")
      .def_readonly("stage", &DesignProgress::stage)
      .def_readonly("iteration", &DesignProgress::iteration)
      .def_readonly("objective", &DesignProgress::objective)
      .def_readonly("error_max", &DesignProgress::error_max)
      .def_readonly("stress_ratio", &DesignProgress::stress_ratio);

  py::class_<DesignMonitor, std::shared_ptr<DesignMonitor>>(m, "DesignMonitor")
      .def(py::init<>())
      .def("request_cancel", &DesignMonitor::request_cancel)
      .def("cancelled", &DesignMonitor::cancelled)
      .def("snapshot", &DesignMonitor::snapshot);

  py::class_<OptimizerOptions>(m, "OptimizerOptions")
      .def(py::init<>())
      .def_readwrite("stage", &OptimizerOptions::stage)
      .def_readwrite("algorithm", &OptimizerOptions::algorithm)
      .def_readwrite("max_iterations", &OptimizerOptions::max_iterations)
      .def_readwrite("tolerance", &OptimizerOptions::tolerance)
      .def_readwrite("threads", &OptimizerOptions::threads)
      .def_readwrite("stall_evaluations", &OptimizerOptions::stall_evaluations)
      .def_readwrite("stall_tolerance", &OptimizerOptions::stall_tolerance)
      .def_readwrite("max_failed_in_a_row", &OptimizerOptions::max_failed_in_a_row);

  py::class_<OptimizerResult>(m, "OptimizerResult")
      .def_readonly("status", &OptimizerResult::status)
      .def_readonly("z", &OptimizerResult::z)
      .def_readonly("best", &OptimizerResult::best)
      .def_readonly("iterations", &OptimizerResult::iterations)
      .def_readonly("seconds", &OptimizerResult::seconds)
      .def_readonly("feasible", &OptimizerResult::feasible)
      .def_readonly("message", &OptimizerResult::message)
      .def_readonly("algorithm", &OptimizerResult::algorithm);

  m.def("optimize_design",
        [](DesignProblem& p, const Eigen::VectorXd& z0, const OptimizerOptions& o,
           std::shared_ptr<DesignMonitor> monitor) {
          py::gil_scoped_release release;
          return optimize_design(p, z0, o, monitor.get());
        },
        py::arg("problem"), py::arg("z0"), py::arg("options"), py::arg("monitor") = nullptr);
}

}  // namespace bendit
