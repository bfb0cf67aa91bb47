#include "agplan/planner.hpp"

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

namespace py = pybind11;
using namespace agplan;

void init_planner(py::module_& m) {
  py::enum_<Status>(m, "Status", "How a planner run ended (feasibility is the verifier's).")
      .value("solved", Status::kSolved)
      .value("timeout", Status::kTimeout)
      .value("interrupted", Status::kInterrupted)
      .value("invalid_input", Status::kInvalidInput)
      .value("no_solution", Status::kNoSolution);
  m.def("status_name", [](Status s) { return std::string(to_string(s)); });
  m.def("has_plan", &has_plan);

  py::class_<Progress>(m, "Progress", "Cancel flag and progress counters shared with a run.")
      .def(py::init<>())
      .def("cancel", [](Progress& p) { p.cancel.store(true); })
      .def_property_readonly("cancelled", [](const Progress& p) { return p.cancel.load(); })
      .def_property_readonly("iteration", [](const Progress& p) { return p.iteration.load(); })
      .def_property_readonly("best_cost", [](const Progress& p) { return p.best_cost.load(); });

  py::enum_<Encoding>(m, "Encoding", "What a swarm particle is: per-step controls or tracker knots.")
      .value("controls", Encoding::kControls)
      .value("tracker", Encoding::kTracker);

  py::class_<PsoConfig>(m, "PsoConfig")
      .def(py::init<>())
      .def_readwrite("particles", &PsoConfig::particles)
      .def_readwrite("iterations", &PsoConfig::iterations)
      .def_readwrite("c1", &PsoConfig::c1)
      .def_readwrite("c2", &PsoConfig::c2)
      .def_readwrite("w_max", &PsoConfig::w_max)
      .def_readwrite("w_min", &PsoConfig::w_min)
      .def_readwrite("adaptive_inertia", &PsoConfig::adaptive_inertia)
      .def_readwrite("w_fixed", &PsoConfig::w_fixed)
      .def_readwrite("velocity_clamp", &PsoConfig::velocity_clamp)
      .def_readwrite("encoding", &PsoConfig::encoding)
      .def_readwrite("tracker", &PsoConfig::tracker)
      .def_readwrite("exact_candidates", &PsoConfig::exact_candidates)
      .def_readwrite("swarm_terms", &PsoConfig::swarm_terms)
      .def_readwrite("threads", &PsoConfig::threads)
      .def_readwrite("seed", &PsoConfig::seed)
      .def("validate", &PsoConfig::validate);

  py::class_<PlanOutput>(m, "PlanOutput")
      .def_readonly("status", &PlanOutput::status)
      .def_readonly("controls", &PlanOutput::controls)
      .def_readonly("knots", &PlanOutput::knots)
      .def_readonly("best_cost", &PlanOutput::best_cost)
      .def_readonly("history", &PlanOutput::history)
      .def_readonly("swarm_terms", &PlanOutput::swarm_terms)
      .def_readonly("iterations", &PlanOutput::iterations)
      .def_readonly("evaluations", &PlanOutput::evaluations)
      .def_readonly("runtime_s", &PlanOutput::runtime_s)
      .def_readonly("message", &PlanOutput::message)
      .def_property_readonly("profile", [](const PlanOutput& o) {
        py::dict d;
        for (const auto& [k, v] : o.profile) d[py::str(k)] = v;
        return d;
      })
      .def("__repr__", [](const PlanOutput& o) {
        return std::string("<PlanOutput ") + to_string(o.status) + ", " +
               std::to_string(o.iterations) + " iterations, best " + std::to_string(o.best_cost) + ">";
      });

  py::class_<SwarmPlanner>(m, "SwarmPlanner", "AIWPSO, or standard PSO with adaptive_inertia=False.")
      .def(py::init<PsoConfig>(), py::arg("config"))
      .def_property_readonly("name", &SwarmPlanner::name)
      .def(
          "plan",
          [](SwarmPlanner& self, const World& world, const Scenario& sc, const Margins& margins,
             std::vector<MatrixRM> initial, double time_limit_s, Progress* progress,
             const Route* route) {
            PlanRequest req;
            req.route = route;
            req.world = &world;
            req.scenario = sc;
            req.margins = margins;
            req.initial = std::move(initial);
            req.time_limit_s = time_limit_s;
            req.progress = progress;
            py::gil_scoped_release release;  // only around the pure C++ solve
            return self.plan(req);
          },
          py::arg("world"), py::arg("scenario"), py::arg("margins"),
          py::arg("initial") = std::vector<MatrixRM>{},
          py::arg("time_limit_s") = std::numeric_limits<double>::infinity(),
          py::arg("progress") = nullptr, py::arg("route") = nullptr);
}
