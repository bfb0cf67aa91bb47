// The double-precision instantiation of the model: every state agplan reports comes from
// here, judged by evaluate.cpp. Compiled without -ffast-math so that it matches the NumPy
// reference to 1e-9.
#include "agplan/model.hpp"
#include "kernel_impl.hpp"
#include "tracker_impl.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace agplan {

namespace {
constexpr int kExactBlock = 1;  // one sequence at a time: the exact path is not hot

// One rollout in double with every state recorded, whatever produces the controls: the
// kernel's own terms as optimiser_terms, and (when `judged`) the reported terms, the same
// states judged as the verifier measures them. Unjudged, terms = optimiser_terms (the
// swarm's exact ranking, which must be cheap and see the optimiser's margins).
template <class Source>
Rollout record(const World& world, const Scenario& sc, const Margins& margins,
               const detail::ModelParams<double>& m, Source& src, bool judged) {
  const int N = m.N;
  Rollout out;
  out.uav.resize(N + 1, kUavStateDim);
  out.ugv.resize(N + 1, kUgvStateDim);
  out.controls.resize(N, kControlDim);
  out.roll_rate.resize(N);
  detail::Recorder<double> rec{out.uav.data(), out.ugv.data(), out.controls.data(),
                               out.roll_rate.data()};
  double t[detail::kNumTerms * kExactBlock];
  detail::rollout_block<double, kExactBlock, true>(m, src, t, rec);
  Terms& k = out.optimiser_terms;
  k.F = t[detail::kF];
  k.F_UAV_H = t[detail::kUavH];
  k.F_UAV_E = t[detail::kUavE];
  k.F_UAV_D = t[detail::kUavD];
  k.F_UGV_E = t[detail::kUgvE];
  k.F_UGV_D = t[detail::kUgvD];
  k.punish_uav = t[detail::kPunUav];
  k.punish_ugv = t[detail::kPunUgv];
  k.punish_constraints = t[detail::kPunCon];
  k.F_plain_sum = k.F_UAV_H + k.F_UAV_E + k.F_UAV_D + k.F_UGV_E + k.F_UGV_D;
  out.terms = judged ? judge(world, sc, out.uav, out.ugv, out.controls, out.roll_rate,
                             margins, &out.excess)
                     : k;
  return out;
}
}  // namespace

Rollout simulate(const World& world, const Scenario& sc, const MatrixRM& controls,
                 const Margins& margins, bool judged) {
  sc.validate();  // a direct caller (C++ or agplan._core) gets the field named, not a crash
  if (controls.rows() != sc.N || controls.cols() != kControlDim) {
    std::ostringstream s;
    s << "controls must be N x 5 = " << sc.N << " x 5, got " << controls.rows() << " x "
      << controls.cols();
    throw std::invalid_argument(s.str());
  }
  const auto m = detail::make_params<double>(world, sc, margins, world.elevation().data(),
                                             world.edt().data(), world.sdf().data());
  const int N = sc.N;
  // Kernel layout: U[(i*5 + k)*ld + p] with ld = 1.
  // Commands outside the search box are clipped to it, as the optimiser's are.
  const auto box = sc.limits.control_box();
  std::vector<double> U(std::size_t(N) * kControlDim);
  for (int i = 0; i < N; ++i)
    for (int k = 0; k < kControlDim; ++k)
      U[std::size_t(i) * kControlDim + k] = std::clamp(controls(i, k), -box[k], box[k]);
  detail::StridedControls<double> src{U.data(), 1};
  return record(world, sc, margins, m, src, judged);
}

void check_knots(const Scenario& sc, const Route& route, const TrackerConfig& cfg,
                 const MatrixRM& knots) {
  sc.validate();
  cfg.validate();
  route.validate();
  if (knots.rows() != cfg.knots || knots.cols() != kTrackerChannels) {
    std::ostringstream s;
    s << "knots must be K x 5 = " << cfg.knots << " x 5, got " << knots.rows() << " x "
      << knots.cols();
    throw std::invalid_argument(s.str());
  }
}

Rollout simulate_tracker(const World& world, const Scenario& sc, const Route& route,
                         const TrackerConfig& cfg, const MatrixRM& knots,
                         const Margins& margins, bool judged) {
  check_knots(sc, route, cfg, knots);
  const auto m = detail::make_params<double>(world, sc, margins, world.elevation().data(),
                                             world.edt().data(), world.sdf().data());
  const auto data = detail::make_tracker<double>(route, cfg, sc, m);
  const auto box = tracker_box(cfg, sc.limits, margins);
  std::vector<double> kv(std::size_t(cfg.knots) * kTrackerChannels);
  for (int c = 0; c < kTrackerChannels; ++c)
    for (int j = 0; j < cfg.knots; ++j)
      kv[std::size_t(c) * cfg.knots + j] = std::clamp(knots(j, c), box.lo[c], box.hi[c]);
  detail::TrackerControls<double, 1> src(m, data.params, kv.data(), 1);
  return record(world, sc, margins, m, src, judged);
}

}  // namespace agplan
