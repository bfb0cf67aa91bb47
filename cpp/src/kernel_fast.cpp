// Compiled once per ISA with -ffast-math confined to this file (CMakeLists.txt); the
// variant's namespace comes from AGPLAN_ISA. Nothing here may rely on NaN tests.
#include "kernel_fast.hpp"
#include "rng.hpp"

#ifndef AGPLAN_ISA
#define AGPLAN_ISA generic
#endif
#define AGPLAN_STR2(x) #x
#define AGPLAN_STR(x) AGPLAN_STR2(x)
#define AGPLAN_CAT2(a, b) a##b
#define AGPLAN_CAT(a, b) AGPLAN_CAT2(a, b)

namespace agplan::detail {

namespace {

void evaluate(const ModelParams<float>& m, const float* X, std::size_t ld, std::size_t p0,
              float* terms) {
  rollout_block<float, kBlock, false>(m, X + p0, ld, terms, Recorder<float>{});
}

void update(const SwarmView& s, std::size_t p0) {
  alignas(64) std::uint32_t st[kBlock];
  alignas(64) float w[kBlock];
  for (int p = 0; p < kBlock; ++p) {
    st[p] = s.rng[p0 + p];
    w[p] = s.w[p0 + p];
  }
  const float c1 = s.c1, c2 = s.c2;
  for (std::size_t d = 0; d < s.D; ++d) {
    const int k = int(d % 5);
    const float lo = s.lo[k], hi = s.hi[k], vm = s.vmax[k], g = s.G[d];
    float* __restrict x = s.X + d * s.ld + p0;
    float* __restrict v = s.V + d * s.ld + p0;
    const float* __restrict pb = s.P + d * s.ld + p0;
#pragma GCC ivdep
    for (int p = 0; p < kBlock; ++p) {
      std::uint32_t r = st[p];
      r ^= r << 13; r ^= r >> 17; r ^= r << 5;
      const float r1 = unit_float(r);
      r ^= r << 13; r ^= r >> 17; r ^= r << 5;
      const float r2 = unit_float(r);
      st[p] = r;
      float vel = w[p] * v[p] + c1 * r1 * (pb[p] - x[p]) + c2 * r2 * (g - x[p]);
      vel = std::min(std::max(vel, -vm), vm);
      v[p] = vel;
      x[p] = std::min(std::max(x[p] + vel, lo), hi);
    }
  }
  for (int p = 0; p < kBlock; ++p) s.rng[p0 + p] = st[p];
}

void keep_best(const SwarmView& s, std::size_t p0, const std::uint8_t* improved) {
  alignas(64) float mask[kBlock];
  bool any = false;
  for (int p = 0; p < kBlock; ++p) {
    mask[p] = improved[p0 + p] ? 1.0f : 0.0f;
    any = any || improved[p0 + p];
  }
  if (!any) return;
  for (std::size_t d = 0; d < s.D; ++d) {
    const float* __restrict x = s.X + d * s.ld + p0;
    float* __restrict pb = s.P + d * s.ld + p0;
#pragma GCC ivdep
    for (int p = 0; p < kBlock; ++p) pb[p] = mask[p] > 0.5f ? x[p] : pb[p];
  }
}

}  // namespace

const FastKernels& AGPLAN_CAT(kernels_, AGPLAN_ISA)() {
  static const FastKernels k{AGPLAN_STR(AGPLAN_ISA), &evaluate, &update, &keep_best};
  return k;
}

}  // namespace agplan::detail
