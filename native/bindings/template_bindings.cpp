#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "bindings/bindings.hpp"
#include "templates/planar_polyline.hpp"

namespace py = pybind11;

namespace bendit {

void register_template_bindings(py::module_& m) {
  m.def("planar_corners",
        [](const Eigen::MatrixX2d& v, double min_turn_deg) {
          if (v.rows() < 1) throw py::value_error("planar_corners: the polyline has no vertex");
          PlanarCorners c = planar_corners(v, min_turn_deg);
          return py::make_tuple(c.points, c.angles, c.straights);
        },
        py::arg("vertices"), py::arg("min_turn_deg"),
        "Corners, bend angles and straights of a planar polyline, wire along +x beyond both ends");
  m.def("first_close_pair",
        [](const Eigen::MatrixX2d& path, double clearance, double touching) -> py::object {
          const std::optional<ClosePair> pair = first_close_pair(path, clearance, touching);
          if (!pair) return py::none();
          return py::make_tuple(pair->first, pair->second, pair->distance);
        },
        py::arg("path"), py::arg("clearance"), py::arg("touching"),
        "First pair of non-adjacent pieces of a path (empty steps dropped) closer than clearance "
        "(touching when one piece joins them), or None");
}

}  // namespace bendit
