// agplan._core: the private extension module; python/agplan/__init__.py re-exports it.
#include <pybind11/pybind11.h>

#include "binders.hpp"

namespace py = pybind11;

void init_world(py::module_& m);
void init_model(py::module_& m);
void init_route(py::module_& m);
void init_planner(py::module_& m);

PYBIND11_MODULE(_core, m) {
  m.doc() = "agplan planner core (C++17, Eigen)";
  // std::invalid_argument maps to ValueError by pybind11's default translation.
  init_world(m);
  init_model(m);
  init_route(m);
  init_planner(m);
  // Baselines, after the core types they take as arguments; their order does not matter.
  for (auto& fn : agplan_bindings::extra_binders()) fn(m);
}
