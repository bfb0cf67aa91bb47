// agplan._core.astar_ugv: the APSO baseline's A* (baselines/include/agplan_baselines/astar.hpp).
#include "agplan_baselines/astar.hpp"
#include "binders.hpp"

#include <pybind11/eigen.h>
#include <pybind11/stl.h>

namespace py = pybind11;
using agplan::Status;
using agplan::World;
using agplan::baselines::AstarResult;

static agplan_bindings::Binder reg([](py::module_& m) {
  py::class_<AstarResult>(m, "AstarResult", "A cell path of the UGV's A* (metres).")
      .def_readonly("status", &AstarResult::status)
      .def_readonly("path", &AstarResult::path, "(k, 2) cell centres, start to goal")
      .def_readonly("length_m", &AstarResult::length_m)
      .def_readonly("expanded", &AstarResult::expanded)
      .def_readonly("message", &AstarResult::message)
      .def("__repr__", [](const AstarResult& r) {
        return std::string("<AstarResult ") + agplan::to_string(r.status) + ", " +
               std::to_string(r.path.rows()) + " cells, " + std::to_string(r.length_m) + " m>";
      });
  m.def(
      "astar_ugv",
      [](const World& world, std::pair<double, double> start, std::pair<double, double> goal,
         double clearance) {
        AstarResult out;
        {
          py::gil_scoped_release release;  // only around the pure C++ search
          out = agplan::baselines::astar_ugv(world, agplan::Vec2(start.first, start.second),
                                             agplan::Vec2(goal.first, goal.second), clearance);
        }
        return out;
      },
      py::arg("world"), py::arg("start"), py::arg("goal"), py::arg("clearance"),
      "8-connected A* for the UGV over drivable cells with EDT >= clearance (m); octile "
      "heuristic. status no_solution when the goal is cut off, invalid_input (with a "
      "message) for a start or goal off the map or off such a cell.");
});
