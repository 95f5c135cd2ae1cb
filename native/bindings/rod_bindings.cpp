// Model assembly, states and pose parameters.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <stdexcept>
#include <tuple>

#include "bindings/bindings.hpp"
#include "model/energy.hpp"
#include "model/model.hpp"
#include "rod/cable_energy.hpp"
#include "rod/resample.hpp"
#include "solve/stress.hpp"

namespace py = pybind11;

namespace bendit {
namespace {

using JointTuple = std::tuple<int, bool, int, bool>;
using SupportTuple = std::tuple<int, int, std::string>;
using CablePointTuple = std::tuple<int, int, Eigen::Vector3d>;

Model make_model(const py::dict& material, const std::vector<Eigen::MatrixX3d>& rods,
                 const std::vector<JointTuple>& joints, const std::vector<SupportTuple>& supports,
                 const std::vector<std::vector<CablePointTuple>>& cables) {
  ModelInput in;
  in.material.youngs_modulus = material["youngs_modulus"].cast<double>();
  in.material.shear_modulus = material["shear_modulus"].cast<double>();
  in.material.yield_strength = material["yield_strength"].cast<double>();
  in.material.density = material["density"].cast<double>();
  in.material.radius = material["radius"].cast<double>();
  in.rods = rods;
  for (const auto& [ra, ea, rb, eb] : joints) in.joints.push_back({{ra, ea}, {rb, eb}});
  for (const auto& [rod, node, type] : supports) {
    if (type != "clamp" && type != "pin") throw std::invalid_argument("support type must be clamp or pin");
    in.supports.push_back({rod, node, type == "clamp" ? SupportType::Clamp : SupportType::Pin});
  }
  for (const auto& route : cables) {
    CableInput c;
    for (const auto& [rod, node, offset] : route) c.points.push_back({rod, node, offset});
    in.cables.push_back(c);
  }
  return Model(in);
}

}  // namespace

void register_rod_bindings(py::module_& m) {
  py::class_<PoseParams>(m, "PoseParams", "Loads, stiffness, tensions and anchors of one pose")
      .def_readwrite("node_forces", &PoseParams::node_forces)
      .def_readwrite("edge_stiffness", &PoseParams::edge_stiffness)
      .def_readwrite("tensions", &PoseParams::tensions)
      .def_readwrite("anchors", &PoseParams::anchors)
      .def("copy", [](const PoseParams& p) { return PoseParams(p); });

  py::class_<State>(m, "State", "Configuration with its reference frames")
      .def_readonly("q", &State::q)
      .def_readonly("ref_d1", &State::ref_d1, "reference director per edge (the material m1 at rest)")
      .def("copy", [](const State& s) { return State(s); })
      .def("positions", [](const State& s, int num_nodes) {
        return Eigen::MatrixX3d(Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(
            s.q.data(), num_nodes, 3));
      });

  py::class_<Model>(m, "Model", "Assembled wire model (see native/model/model.hpp)")
      .def(py::init(&make_model), py::arg("material"), py::arg("rods"), py::arg("joints"),
           py::arg("supports"), py::arg("cables"))
      .def_property_readonly("num_nodes", &Model::num_nodes)
      .def_property_readonly("num_edges", &Model::num_edges)
      .def_property_readonly("num_dofs", &Model::num_dofs)
      .def("rod_nodes", &Model::rod_nodes)
      .def("rod_edges", &Model::rod_edges)
      .def_property_readonly("rest_positions", &Model::rest_positions)
      .def_property_readonly("rest_edge_length", &Model::rest_edge_length)
      .def("default_stiffness", &Model::default_stiffness)
      .def("self_weight", &Model::self_weight)
      .def("default_params", &Model::default_params)
      .def("rest_state", &Model::rest_state)
      .def("moved_state", &Model::moved_state);

  m.def("gradient", &total_gradient, "Energy gradient over all dofs");
  m.def("node_stress_ratio", &node_stress_ratio, "Von Mises stress / yield per node");
  m.def("cable_lengths", &cable_lengths, "Route length per cable");
  m.def("resample_polyline",
        [](const Eigen::MatrixX3d& pts, double seg, double corner, const Eigen::VectorXd& locations,
           const Eigen::MatrixX3d& zones) {
          const ResampledPolyline r = resample_polyline(pts, seg, corner, locations, zones);
          return std::make_pair(r.points, r.s);
        },
        py::arg("points"), py::arg("segment_length"), py::arg("corner_angle"),
        py::arg("locations") = Eigen::VectorXd(), py::arg("zones") = Eigen::MatrixX3d(0, 3));
}

}  // namespace bendit
