// agplan._core: the private extension module; python/agplan/__init__.py re-exports it.
#include <pybind11/pybind11.h>

namespace py = pybind11;

void init_world(py::module_& m);
void init_model(py::module_& m);
void init_planner(py::module_& m);

PYBIND11_MODULE(_core, m) {
  m.doc() = "agplan planner core (C++17, Eigen)";
  // std::invalid_argument maps to ValueError by pybind11's default translation.
  init_world(m);
  init_model(m);
  init_planner(m);
}
