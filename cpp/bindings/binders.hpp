// Binding files outside cpp/bindings (the baselines) add themselves to _core here, so that
// a new planner needs no edit of module.cpp: a static Binder in its binding file is enough.
#pragma once

#include <pybind11/pybind11.h>

#include <functional>
#include <utility>
#include <vector>

namespace agplan_bindings {

using BindFn = std::function<void(pybind11::module_&)>;

inline std::vector<BindFn>& extra_binders() {
  static std::vector<BindFn> fns;
  return fns;
}

// Usage, at namespace scope of a binding file:
//   static agplan_bindings::Binder reg([](py::module_& m) { ... });
struct Binder {
  explicit Binder(BindFn fn) { extra_binders().push_back(std::move(fn)); }
};

}  // namespace agplan_bindings
