// The fleet's joint swarm (agplan/fleet.hpp): FleetSwarmPlanner and its output.
#include "agplan/fleet.hpp"

#include "binders.hpp"

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <tuple>

namespace py = pybind11;
using namespace agplan;

py::dict terms_dict(const Terms& t);

namespace {

py::dict metres_dict(const FleetMetres& m) {
  py::dict d;
  d["separation"] = m.separation;
  d["links"] = m.links;
  d["slack"] = m.slack;
  return d;
}

void bind_fleet(py::module_& m) {
  m.attr("FLEET_MAX_PAIRS") = kFleetMaxPairs;
  py::class_<FleetPlanOutput>(m, "FleetPlanOutput",
                              "A fleet swarm's plan: the knots (K x 5P), each pair's controls and "
                              "reported terms, and the metres charged between the pairs.")
      .def_readonly("status", &FleetPlanOutput::status)
      .def_readonly("message", &FleetPlanOutput::message)
      .def_readonly("knots", &FleetPlanOutput::knots)
      .def_readonly("controls", &FleetPlanOutput::controls)
      .def_property_readonly("pair_terms", [](const FleetPlanOutput& o) {
        py::list l;
        for (const Terms& t : o.pair_terms) l.append(terms_dict(t));
        return l;
      })
      .def_readonly("best_cost", &FleetPlanOutput::best_cost)
      .def_readonly("start_cost", &FleetPlanOutput::start_cost)
      .def_property_readonly("reported", [](const FleetPlanOutput& o) { return metres_dict(o.reported); })
      .def_property_readonly("metres", [](const FleetPlanOutput& o) { return metres_dict(o.metres); })
      .def_property_readonly("start_reported",
                             [](const FleetPlanOutput& o) { return metres_dict(o.start_reported); })
      .def_property_readonly("start_metres",
                             [](const FleetPlanOutput& o) { return metres_dict(o.start_metres); })
      .def_readonly("history", &FleetPlanOutput::history)
      .def_readonly("iterations", &FleetPlanOutput::iterations)
      .def_readonly("evaluations", &FleetPlanOutput::evaluations)
      .def_readonly("runtime_s", &FleetPlanOutput::runtime_s)
      .def_property_readonly("profile", [](const FleetPlanOutput& o) {
        py::dict d;
        for (const auto& [k, v] : o.profile) d[py::str(k)] = v;
        return d;
      });

  py::class_<FleetSwarmPlanner>(
      m, "FleetSwarmPlanner",
      "One swarm over every escort pair's tracker knots (pair k: the UAV, vehicle 2k, and its "
      "UGV, vehicle 2k + 1): the pairs' F plus penalty_weight per metre of separation "
      "shortfall, link excess and motion cut by a delay.")
      .def(py::init<>())
      .def(
          "plan",
          [](const FleetSwarmPlanner& self, const World& world, std::vector<Scenario> scenarios,
             std::vector<const Route*> routes, std::vector<TrackerConfig> trackers,
             std::vector<int> delays, const PsoConfig& config, const Margins& margins,
             std::vector<std::tuple<int, int, double>> links, double uav_separation_m,
             double ugv_separation_m, double separation_margin_m, double link_margin_m,
             double penalty_weight, std::vector<MatrixRM> initial, double jitter,
             double time_limit_s, Progress* progress) {
            FleetRequest req;
            req.world = &world;
            const std::size_t n = scenarios.size();
            if (routes.size() != n || trackers.size() != n || delays.size() != n) {
              FleetPlanOutput bad;
              bad.status = Status::kInvalidInput;
              bad.message = "scenarios, routes, trackers and delays must have one entry per pair";
              return bad;
            }
            for (std::size_t k = 0; k < n; ++k)
              req.pairs.push_back(FleetPair{scenarios[k], routes[k], trackers[k], delays[k]});
            for (const auto& [a, b, max_m] : links) req.links.push_back(FleetLink{a, b, max_m});
            req.swarm = config;
            req.margins = margins;
            req.uav_separation_m = uav_separation_m;
            req.ugv_separation_m = ugv_separation_m;
            req.separation_margin_m = separation_margin_m;
            req.link_margin_m = link_margin_m;
            req.penalty_weight = penalty_weight;
            req.initial = std::move(initial);
            req.jitter = jitter;
            req.time_limit_s = time_limit_s;
            req.progress = progress;
            py::gil_scoped_release release;  // only around the pure C++ solve
            return self.plan(req);
          },
          py::arg("world"), py::arg("scenarios"), py::arg("routes"), py::arg("trackers"),
          py::arg("delays"), py::arg("config"), py::arg("margins"),
          py::arg("links") = std::vector<std::tuple<int, int, double>>{},
          py::arg("uav_separation_m") = 10.0, py::arg("ugv_separation_m") = 10.0,
          py::arg("separation_margin_m") = 0.5, py::arg("link_margin_m") = 0.2,
          py::arg("penalty_weight") = 1e6, py::arg("initial") = std::vector<MatrixRM>{},
          py::arg("jitter") = 0.0,
          py::arg("time_limit_s") = std::numeric_limits<double>::infinity(),
          py::arg("progress") = nullptr);
}

agplan_bindings::Binder reg(bind_fleet);

}  // namespace
