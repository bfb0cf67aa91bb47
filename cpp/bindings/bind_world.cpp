#include "agplan/world.hpp"

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

namespace py = pybind11;
using namespace agplan;

void init_world(py::module_& m) {
  py::class_<World>(m, "World",
                    "Elevation grid, drivable mask and no-fly polygons with their distance "
                    "fields (docs/discretisation.md).")
      .def(py::init([](const GridD& elevation, const GridB& drivable, double cell_size,
                       std::pair<double, double> origin, const std::vector<MatrixRM>& nofly) {
             std::vector<Polygon> polys;
             for (std::size_t i = 0; i < nofly.size(); ++i) {
               if (nofly[i].cols() != 2)
                 throw std::invalid_argument("nofly[" + std::to_string(i) + "] must be k x 2");
               Polygon p;
               for (Index r = 0; r < nofly[i].rows(); ++r) p.vertices.emplace_back(nofly[i](r, 0), nofly[i](r, 1));
               polys.push_back(std::move(p));
             }
             return World(elevation, drivable, cell_size, Vec2(origin.first, origin.second),
                          std::move(polys));
           }),
           py::arg("elevation"), py::arg("drivable"), py::arg("cell_size"), py::arg("origin"),
           py::arg("nofly"))
      .def_property_readonly("rows", &World::rows)
      .def_property_readonly("cols", &World::cols)
      .def_property_readonly("cell_size", &World::cell_size)
      .def_property_readonly("edt", &World::edt, "distance (m) to the nearest non-drivable cell")
      .def_property_readonly("sdf", &World::sdf, "signed distance (m) to the no-fly zones")
      .def("height", &World::height, py::arg("x"), py::arg("y"))
      .def("clearance", &World::clearance, py::arg("x"), py::arg("y"))
      .def("nofly_distance", &World::nofly_distance, py::arg("x"), py::arg("y"))
      .def("__repr__", [](const World& w) {
        return "<agplan._core.World " + std::to_string(w.rows()) + "x" + std::to_string(w.cols()) +
               " cells of " + std::to_string(w.cell_size()) + " m, " +
               std::to_string(w.nofly().size()) + " no-fly zones>";
      });
}
