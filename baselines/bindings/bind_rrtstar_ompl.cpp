// agplan._core.RrtStarPlanner: the OMPL RRT* baseline (docs/model.md §7).
#include "agplan_baselines/rrtstar.hpp"

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "binders.hpp"

namespace py = pybind11;
using agplan::baselines::RrtStarConfig;
using agplan::baselines::RrtStarOutput;
using agplan::baselines::RrtStarPlanner;

static agplan_bindings::Binder reg([](py::module_& m) {
  py::class_<RrtStarConfig>(m, "RrtStarConfig", "Settings of the RRT* baseline.")
      .def(py::init<>())
      .def_readwrite("iterations", &RrtStarConfig::iterations)
      .def_readwrite("max_iterations", &RrtStarConfig::max_iterations)
      .def_readwrite("time_limit_s", &RrtStarConfig::time_limit_s)
      .def_readwrite("range", &RrtStarConfig::range)
      .def_readwrite("goal_bias", &RrtStarConfig::goal_bias)
      .def_readwrite("goal_tolerance", &RrtStarConfig::goal_tolerance)
      .def_readwrite("steps_per_edge", &RrtStarConfig::steps_per_edge)
      .def_readwrite("dt", &RrtStarConfig::dt)
      .def_readwrite("k_steer", &RrtStarConfig::k_steer)
      .def_readwrite("k_speed", &RrtStarConfig::k_speed)
      .def_readwrite("ugv_speed", &RrtStarConfig::ugv_speed)
      .def_readwrite("land_tolerance", &RrtStarConfig::land_tolerance)
      .def_readwrite("land_heading_tolerance", &RrtStarConfig::land_heading_tolerance)
      .def_readwrite("seed", &RrtStarConfig::seed)
      .def("validate", &RrtStarConfig::validate);

  py::class_<RrtStarOutput>(m, "RrtStarOutput")
      .def_readonly("status", &RrtStarOutput::status)
      .def_readonly("ugv_path", &RrtStarOutput::ugv_path)
      .def_readonly("ugv_length", &RrtStarOutput::ugv_length)
      .def_readonly("ugv_history", &RrtStarOutput::ugv_history)
      .def_readonly("ugv_iterations", &RrtStarOutput::ugv_iterations)
      .def_readonly("ugv_nodes", &RrtStarOutput::ugv_nodes)
      .def_readonly("ugv_runtime_s", &RrtStarOutput::ugv_runtime_s)
      .def_readonly("runtime_s", &RrtStarOutput::runtime_s)
      .def_readonly("message", &RrtStarOutput::message)
      .def("__repr__", [](const RrtStarOutput& o) {
        return std::string("<RrtStarOutput ") + agplan::to_string(o.status) + ": " + o.message + ">";
      });

  py::class_<RrtStarPlanner>(m, "RrtStarPlanner", "RRT* on OMPL: the UGV's path on the drivable cells.")
      // The constructor validates: std::invalid_argument -> ValueError naming the field.
      .def(py::init<RrtStarConfig>(), py::arg("config"))
      .def_property_readonly("name", &RrtStarPlanner::name)
      .def(
          "plan",
          [](const RrtStarPlanner& self, const agplan::World& world, const agplan::Scenario& sc,
             const agplan::Margins& margins, double time_limit_s, agplan::Progress* progress) {
            agplan::PlanRequest req;
            req.world = &world;
            req.scenario = sc;
            req.margins = margins;
            req.time_limit_s = time_limit_s;
            req.progress = progress;
            RrtStarOutput out;
            {
              py::gil_scoped_release release;  // only around the pure C++ solve
              try {
                out = self.plan(req);
              } catch (const std::exception& e) {  // never abort the interpreter
                out = RrtStarOutput{};
                out.status = agplan::Status::kInvalidInput;
                out.message = e.what();
              }
            }
            if (out.status == agplan::Status::kInvalidInput) throw py::value_error(out.message);
            return out;
          },
          py::arg("world"), py::arg("scenario"), py::arg("margins"),
          py::arg("time_limit_s") = std::numeric_limits<double>::infinity(),
          py::arg("progress") = nullptr);
});
