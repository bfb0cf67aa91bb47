#include "agplan/model.hpp"

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

namespace py = pybind11;
using namespace agplan;

// Shared with bind_route.cpp.
py::dict terms_dict(const Terms& t) {
  py::dict d;
  for (const auto& f : kTermFields) d[f.key] = t.*f.value;
  return d;
}

py::dict excess_dict(const Excess& e) {
  py::dict d;
  for (const auto& [code, value] : e) d[py::str(code)] = value;
  return d;
}

void init_model(py::module_& m) {
  py::tuple keys(kTermFields.size());
  for (std::size_t k = 0; k < kTermFields.size(); ++k) keys[k] = kTermFields[k].key;
  m.attr("TERM_KEYS") = keys;
  m.attr("GRAVITY") = kGravity;

  py::class_<Limits>(m, "Limits")
      .def(py::init<>())
      .def_readwrite("uav_v_max", &Limits::uav_v_max)
      .def_readwrite("ugv_v_max", &Limits::ugv_v_max)
      .def_readwrite("uav_a_max", &Limits::uav_a_max)
      .def_readwrite("ugv_a_max", &Limits::ugv_a_max)
      .def_readwrite("h_min_m", &Limits::h_min_m)
      .def_readwrite("h_max_m", &Limits::h_max_m)
      .def_readwrite("uav_clearance_m", &Limits::uav_clearance_m)
      .def_readwrite("ugv_clearance_m", &Limits::ugv_clearance_m)
      .def_readwrite("link_max_m", &Limits::link_max_m)
      .def_readwrite("uav_pitch_rate_max", &Limits::uav_pitch_rate_max)
      .def_readwrite("uav_yaw_rate_max", &Limits::uav_yaw_rate_max)
      .def_readwrite("uav_pitch_max", &Limits::uav_pitch_max)
      .def_readwrite("ugv_steer_max", &Limits::ugv_steer_max)
      .def_readwrite("ugv_steer_rate_max", &Limits::ugv_steer_rate_max)
      .def_readwrite("wheelbase_m", &Limits::wheelbase_m)
      .def_readwrite("ugv_lat_acc_max", &Limits::ugv_lat_acc_max)
      .def_readwrite("uav_bank_max", &Limits::uav_bank_max)
      .def("validate", &Limits::validate)
      .def("control_box", &Limits::control_box,
           "Half-widths of the search box of (a_uav, pitch_rate, yaw_rate, a_ugv, steer_rate).");
  py::class_<Weights>(m, "Weights")
      .def(py::init<>())
      .def_readwrite("b1", &Weights::b1).def_readwrite("b2", &Weights::b2)
      .def_readwrite("b3", &Weights::b3).def_readwrite("b4", &Weights::b4)
      .def_readwrite("b5", &Weights::b5)
      .def("validate", &Weights::validate);
  py::class_<Margins>(m, "Margins")
      .def(py::init<>())
      .def_readwrite("band", &Margins::band).def_readwrite("clearance", &Margins::clearance)
      .def_readwrite("nofly", &Margins::nofly).def_readwrite("link", &Margins::link)
      .def_readwrite("lat", &Margins::lat).def_readwrite("bank", &Margins::bank)
      .def_static("zero", &Margins::zero)
      .def("validate", &Margins::validate);
  py::class_<Scenario>(m, "Scenario")
      .def(py::init<>())
      .def_readwrite("start_uav", &Scenario::start_uav)
      .def_readwrite("goal_uav", &Scenario::goal_uav)
      .def_readwrite("start_ugv", &Scenario::start_ugv)
      .def_readwrite("goal_ugv", &Scenario::goal_ugv)
      .def_readwrite("heading_uav", &Scenario::heading_uav)
      .def_readwrite("heading_ugv", &Scenario::heading_ugv)
      .def_readwrite("speed_uav", &Scenario::speed_uav)
      .def_readwrite("pitch_uav", &Scenario::pitch_uav)
      .def_readwrite("speed_ugv", &Scenario::speed_ugv)
      .def_readwrite("steer_ugv", &Scenario::steer_ugv)
      .def_readwrite("N", &Scenario::N)
      .def_readwrite("dt", &Scenario::dt)
      .def_readwrite("limits", &Scenario::limits)
      .def_readwrite("weights", &Scenario::weights)
      .def_readwrite("penalty_weight", &Scenario::penalty_weight)
      .def_readwrite("terminal_weight", &Scenario::terminal_weight)
      .def("validate", &Scenario::validate);

  py::class_<Tolerances>(m, "Tolerances")
      .def(py::init<>())
      .def_readonly("bound", &Tolerances::bound)
      .def_readonly("substep", &Tolerances::substep)
      .def_readonly("consistency", &Tolerances::consistency)
      .def_readonly("angle_consistency", &Tolerances::angle_consistency)
      .def_readonly("start", &Tolerances::start)
      .def_readonly("start_state", &Tolerances::start_state)
      .def_readonly("goal", &Tolerances::goal)
      .def_readonly("parked_speed", &Tolerances::parked_speed)
      .def_readonly("max_samples", &Tolerances::max_samples);

  m.def(
      "simulate",
      [](const World& w, const Scenario& sc, const MatrixRM& controls, const Margins& margins) {
        Rollout r;
        {
          py::gil_scoped_release release;
          r = simulate(w, sc, controls, margins);
        }
        py::dict d;
        d["uav"] = r.uav; d["ugv"] = r.ugv; d["controls"] = r.controls;
        d["roll_rate"] = r.roll_rate; d["terms"] = terms_dict(r.terms);
        d["optimiser_terms"] = terms_dict(r.optimiser_terms);
        d["excess"] = excess_dict(r.excess);
        return d;
      },
      py::arg("world"), py::arg("scenario"), py::arg("controls"), py::arg("margins") = Margins::zero(),
      "Exact (double) rollout of N x 5 controls: states, effective controls, the reported terms "
      "(penalty as the verifier measures it), the optimiser's terms and the excess per check.");
  m.def(
      "evaluate_states",
      [](const World& w, const Scenario& sc, const MatrixRM& uav, const MatrixRM& ugv,
         const Margins& margins) {
        StateEvaluation e;
        {
          py::gil_scoped_release release;
          e = evaluate_states(w, sc, uav, ugv, margins);
        }
        py::dict d;
        d["controls"] = e.controls; d["roll_rate"] = e.roll_rate;
        d["terms"] = terms_dict(e.terms); d["excess"] = excess_dict(e.excess);
        return d;
      },
      py::arg("world"), py::arg("scenario"), py::arg("uav"), py::arg("ugv"),
      py::arg("margins") = Margins::zero(),
      "The reported objective of finished states (N+1 x 7, N+1 x 5): controls by finite "
      "differences, terms, and the excess per verifier check.");
  m.def(
      "evaluate_fast",
      [](const World& w, const Scenario& sc, const MatrixRM& controls, const Margins& margins) {
        py::gil_scoped_release release;
        return evaluate_fast(w, sc, controls, margins);
      },
      py::arg("world"), py::arg("scenario"), py::arg("controls"), py::arg("margins"),
      "F of n sequences stacked as (n*N) x 5, by the optimiser's float kernel.");
  m.def("kernel_isa", &kernel_isa, "The vectorised kernel variant chosen for this CPU.");
}
