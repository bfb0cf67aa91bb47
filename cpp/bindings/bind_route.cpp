// The route of a scenario, the tracker encoding's settings and its exact rollout.
#include "agplan/model.hpp"
#include "agplan/route.hpp"

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

namespace py = pybind11;
using namespace agplan;

py::dict terms_dict(const Terms& t);

void init_route(py::module_& m) {
  py::class_<Route>(m, "Route", "A scenario's route, sampled every ds metres (docs/tracker.md).")
      .def(py::init<>())
      .def_readwrite("ds", &Route::ds)
      .def_readwrite("x", &Route::x)
      .def_readwrite("y", &Route::y)
      .def_readwrite("tx", &Route::tx)
      .def_readwrite("ty", &Route::ty)
      .def_readwrite("v_limit", &Route::v_limit)
      .def_readwrite("width_left", &Route::width_left)
      .def_readwrite("width_right", &Route::width_right)
      .def_readwrite("ground", &Route::ground)
      .def_readwrite("uav_x", &Route::uav_x)
      .def_readwrite("uav_y", &Route::uav_y)
      .def_readwrite("uav_tx", &Route::uav_tx)
      .def_readwrite("uav_ty", &Route::uav_ty)
      .def_readwrite("uav_ratio", &Route::uav_ratio)
      .def_readwrite("uav_width_left", &Route::uav_width_left)
      .def_readwrite("uav_width_right", &Route::uav_width_right)
      .def_property_readonly("length", &Route::length)
      .def("__len__", [](const Route& r) { return r.x.size(); })
      .def("validate", &Route::validate);

  py::class_<TrackerConfig>(m, "TrackerConfig", "Knots and gains of the tracker encoding.")
      .def(py::init<>())
      .def_readwrite("knots", &TrackerConfig::knots)
      .def_readwrite("lead_max", &TrackerConfig::lead_max)
      .def_readwrite("offset_max", &TrackerConfig::offset_max)
      .def_readwrite("speed_min", &TrackerConfig::speed_min)
      .def_readwrite("accel_fraction", &TrackerConfig::accel_fraction)
      .def_readwrite("speed_max", &TrackerConfig::speed_max)
      .def_readwrite("stop_brake", &TrackerConfig::stop_brake)
      .def_readwrite("uav_stop_brake", &TrackerConfig::uav_stop_brake)
      .def_readwrite("lat_fraction", &TrackerConfig::lat_fraction)
      .def_readwrite("bank_fraction", &TrackerConfig::bank_fraction)
      .def_readwrite("speed_gain", &TrackerConfig::speed_gain)
      .def_readwrite("uav_gain", &TrackerConfig::uav_gain)
      .def_readwrite("yaw_gain", &TrackerConfig::yaw_gain)
      .def_readwrite("climb_gain", &TrackerConfig::climb_gain)
      .def_readwrite("lost_clearance", &TrackerConfig::lost_clearance)
      .def("validate", &TrackerConfig::validate);

  m.def(
      "tracker_box",
      [](const TrackerConfig& c, const Limits& l, const Margins& mg) {
        const TrackerBox b = tracker_box(c, l, mg);
        return py::make_tuple(b.lo, b.hi);
      },
      py::arg("config"), py::arg("limits"), py::arg("margins"),
      "(lo, hi) of each tracker channel: UGV speed, UGV offset, UAV lead, UAV offset, UAV height.");

  m.def(
      "simulate_tracker",
      [](const World& w, const Scenario& sc, const Route& route, const TrackerConfig& cfg,
         const MatrixRM& knots, const Margins& margins) {
        Rollout r;
        {
          py::gil_scoped_release release;
          r = simulate_tracker(w, sc, route, cfg, knots, margins);
        }
        py::dict d;
        d["uav"] = r.uav; d["ugv"] = r.ugv; d["controls"] = r.controls;
        d["roll_rate"] = r.roll_rate; d["terms"] = terms_dict(r.terms);
        d["optimiser_terms"] = terms_dict(r.optimiser_terms);
        return d;
      },
      py::arg("world"), py::arg("scenario"), py::arg("route"), py::arg("config"),
      py::arg("knots"), py::arg("margins") = Margins::zero(),
      "Exact (double) rollout of K x 5 knots through the tracker: states, controls, terms.");
  m.def(
      "evaluate_tracker_fast",
      [](const World& w, const Scenario& sc, const Route& route, const TrackerConfig& cfg,
         const MatrixRM& knots, const Margins& margins, bool stop_early) {
        py::gil_scoped_release release;
        return evaluate_tracker_fast(w, sc, route, cfg, knots, margins, stop_early);
      },
      py::arg("world"), py::arg("scenario"), py::arg("route"), py::arg("config"),
      py::arg("knots"), py::arg("margins"), py::arg("stop_early") = true,
      "F of n knot sets stacked as (n*K) x 5, by the swarm's float tracker rollout "
      "(stop_early=False: every step of the horizon integrated).");
  m.def(
      "evaluate_tracker_batch",
      [](const World& w, const Scenario& sc, const Route& route, const TrackerConfig& cfg,
         const MatrixRM& knots, const Margins& margins, int threads) {
        py::gil_scoped_release release;
        return evaluate_tracker_batch(w, sc, route, cfg, knots, margins, threads);
      },
      py::arg("world"), py::arg("scenario"), py::arg("route"), py::arg("config"),
      py::arg("knots"), py::arg("margins"), py::arg("threads") = 0,
      "F of n knot sets stacked as (n*K) x 5 by the swarm's own evaluation: passes with the "
      "sets still moving regrouped after each, on `threads` threads (0: every CPU); the same "
      "F on any number of threads.");
}
