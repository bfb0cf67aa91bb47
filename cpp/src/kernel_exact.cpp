// The double-precision instantiation of the model: every state agplan reports comes from
// here, judged by evaluate.cpp. Compiled without -ffast-math so that it matches the NumPy
// reference to 1e-9.
#include "agplan/model.hpp"
#include "kernel_impl.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace agplan {

namespace {
constexpr int kExactBlock = 1;  // one sequence at a time: the exact path is not hot
}

Rollout simulate(const World& world, const Scenario& sc, const MatrixRM& controls,
                 const Margins& margins) {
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
  Rollout out;
  out.uav.resize(N + 1, kUavStateDim);
  out.ugv.resize(N + 1, kUgvStateDim);
  out.controls.resize(N, kControlDim);
  out.roll_rate.resize(N);
  detail::Recorder<double> rec{out.uav.data(), out.ugv.data(), out.controls.data(),
                               out.roll_rate.data()};
  double t[detail::kNumTerms * kExactBlock];
  detail::StridedControls<double> src{U.data(), 1};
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
  // The reported terms: the same states and controls, the penalty as the verifier measures.
  out.terms = judge(world, sc, out.uav, out.ugv, out.controls, out.roll_rate, margins,
                    &out.excess);
  return out;
}

}  // namespace agplan
