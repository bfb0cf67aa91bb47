// Picks the fastest compiled kernel variant this CPU runs; AGPLAN_KERNEL=generic|avx2|avx512
// forces one (benchmarks compare them side by side).
#include "agplan/model.hpp"
#include "kernel_fast.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace agplan::detail {

const FastKernels& kernels_generic();
#ifdef AGPLAN_HAVE_X86_VARIANTS
const FastKernels& kernels_avx2();
const FastKernels& kernels_avx512();
#endif

namespace {
const FastKernels& choose() {
  const char* want = std::getenv("AGPLAN_KERNEL");
#ifdef AGPLAN_HAVE_X86_VARIANTS
  __builtin_cpu_init();
  const bool has512 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                      __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw");
  const bool has2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (want && std::strcmp(want, "generic") == 0) return kernels_generic();
  if (want && std::strcmp(want, "avx2") == 0 && has2) return kernels_avx2();
  if (want && std::strcmp(want, "avx512") == 0 && has512) return kernels_avx512();
  if (has512) return kernels_avx512();
  if (has2) return kernels_avx2();
#else
  (void)want;
#endif
  return kernels_generic();
}
}  // namespace

const FastKernels& fast_kernels() {
  static const FastKernels& k = choose();
  return k;
}

}  // namespace agplan::detail

namespace agplan {

const char* kernel_isa() { return detail::fast_kernels().isa; }

namespace {
// F of n particles laid out in whole blocks: rollout(b, terms) simulates the block that
// starts at particle b; padding lanes are dropped.
template <class Rollout>
std::vector<double> block_F(std::size_t n, Rollout&& rollout) {
  using detail::kBlock;
  std::vector<double> F(n);
  float terms[detail::kNumTerms * kBlock];
  for (std::size_t b = 0; b < n; b += kBlock) {
    rollout(b, terms);
    for (std::size_t p = b; p < std::min(n, b + kBlock); ++p) F[p] = terms[detail::kF * kBlock + (p - b)];
  }
  return F;
}
}  // namespace

std::vector<double> evaluate_fast(const World& world, const Scenario& sc,
                                  const MatrixRM& controls, const Margins& margins) {
  using detail::kBlock;
  sc.validate();
  if (controls.cols() != kControlDim || controls.rows() % sc.N != 0) {
    std::ostringstream s;
    s << "controls must be (n*N) x 5 with N = " << sc.N << ", got " << controls.rows() << " x "
      << controls.cols();
    throw std::invalid_argument(s.str());
  }
  const std::size_t n = std::size_t(controls.rows() / sc.N);
  const std::size_t ld = (n + kBlock - 1) / kBlock * kBlock;
  const auto m = detail::make_params<float>(world, sc, margins, world.elevation_f().data(),
                                            world.edt_f().data(), world.sdf_f().data());
  const auto box = sc.limits.control_box();
  std::vector<float> X(std::size_t(sc.N) * kControlDim * ld, 0.0f);
  for (std::size_t p = 0; p < n; ++p)
    for (int i = 0; i < sc.N; ++i)
      for (int k = 0; k < kControlDim; ++k)
        X[(std::size_t(i) * kControlDim + k) * ld + p] =
            float(std::clamp(controls(Index(p) * sc.N + i, k), -box[k], box[k]));
  const auto& K = detail::fast_kernels();
  return block_F(n, [&](std::size_t b, float* terms) { K.evaluate(m, X.data() + b, ld, terms); });
}

std::vector<double> evaluate_tracker_fast(const World& world, const Scenario& sc,
                                          const Route& route, const TrackerConfig& cfg,
                                          const MatrixRM& knots, const Margins& margins,
                                          bool stop_early) {
  using detail::kBlock;
  sc.validate();
  cfg.validate();
  route.validate();
  const int Kn = cfg.knots;
  const std::size_t n = std::size_t(tracker_sets(cfg, knots));
  const std::size_t ld = (n + kBlock - 1) / kBlock * kBlock;
  const std::size_t D = std::size_t(Kn) * kTrackerChannels;
  const auto m = detail::make_params<float>(world, sc, margins, world.elevation_f().data(),
                                            world.edt_f().data(), world.sdf_f().data());
  const auto data = detail::make_tracker<float>(route, cfg, sc, m);
  const auto box = tracker_box(cfg, sc.limits, margins);
  // The swarm's layout (SwarmView::at); padding lanes repeat the last set.
  std::vector<float> X(D * ld);
  detail::SwarmView layout;
  layout.D = D;
  for (std::size_t p = 0; p < ld; ++p) {
    const Index q = Index(std::min(p, n - 1));
    for (int c = 0; c < kTrackerChannels; ++c)
      for (int j = 0; j < Kn; ++j)
        X[layout.at(std::size_t(c) * Kn + j, p)] =
            float(std::clamp(knots(q * Kn + j, c), box.lo[c], box.hi[c]));
  }
  const auto& K = detail::fast_kernels();
  return block_F(n, [&](std::size_t b, float* terms) {
    K.evaluate_tracker(m, data.params, X.data() + layout.block(b), terms, stop_early);
  });
}

}  // namespace agplan
