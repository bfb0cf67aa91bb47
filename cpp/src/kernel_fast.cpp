// Compiled once per ISA with -ffast-math confined to this file (CMakeLists.txt); the
// variant's namespace comes from AGPLAN_ISA. Nothing here may rely on NaN tests.
#include "kernel_fast.hpp"
#include "rng.hpp"

#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#include <type_traits>
#include <vector>

#ifndef AGPLAN_ISA
#define AGPLAN_ISA generic
#endif
#define AGPLAN_STR2(x) #x
#define AGPLAN_STR(x) AGPLAN_STR2(x)
#define AGPLAN_CAT2(a, b) a##b
#define AGPLAN_CAT(a, b) AGPLAN_CAT2(a, b)

namespace agplan::detail {

namespace {

// Denormal floats flushed to zero inside the kernel only. A plan coming to rest on its goal
// drives speeds, rates and errors into the denormal range, where every operation takes a
// microcode assist of about a hundred cycles: measured, a horizon with the vehicles parked
// cost 5x the same horizon moving. (-ffast-math does not set this for a shared library;
// the flags are restored on exit, so the caller's arithmetic is untouched.)
class FlushDenormals {
 public:
#if defined(__SSE__)
  FlushDenormals() : saved_(_mm_getcsr()) { _mm_setcsr(saved_ | 0x8040u); }  // FTZ | DAZ
  ~FlushDenormals() { _mm_setcsr(saved_); }
 private:
  unsigned saved_;
#endif
};

// Both no-fly variants are compiled; the choice is made once per block, outside the loop.
template <bool StopEarly = true, class Source>
void rollout(const ModelParams<float>& m, Source& src, float* terms) {
  const FlushDenormals ftz;
  if (m.circles)
    rollout_block<float, kBlock, false, Source, true, StopEarly>(m, src, terms, Recorder<float>{});
  else
    rollout_block<float, kBlock, false, Source, false, StopEarly>(m, src, terms, Recorder<float>{});
}

void evaluate(const ModelParams<float>& m, const float* U, std::size_t stride, float* terms) {
  StridedControls<float> src{U, stride};
  rollout(m, src, terms);
}

// Eq. (24)-(25) for one dimension of a block: velocity clamped to +-vm, position to its box,
// r1 then r2 drawn from each particle's own stream. With Copy, the new positions also go
// to `out` (the controls the fused rollout reads next).
template <bool Copy>
inline void move_dimension(float* __restrict x, float* __restrict v,
                           const float* __restrict pb, std::uint32_t* __restrict st,
                           const float* __restrict w, float g, float lo, float hi, float vm,
                           float c1, float c2, float* __restrict out) {
#pragma GCC ivdep
  for (int p = 0; p < kBlock; ++p) {
    std::uint32_t r = st[p];
    r ^= r << 13; r ^= r >> 17; r ^= r << 5;
    const float r1 = unit_float(r);
    r ^= r << 13; r ^= r >> 17; r ^= r << 5;
    const float r2 = unit_float(r);
    st[p] = r;
    float vel = w[p] * v[p] + c1 * r1 * (pb[p] - x[p]) + c2 * r2 * (g - x[p]);
    vel = vmin(vmax(vel, -vm), vm);
    v[p] = vel;
    const float xn = vmin(vmax(x[p] + vel, lo), hi);
    x[p] = xn;
    if constexpr (Copy) out[p] = xn;
  }
}

// The swarm update of Eq. (24)-(25) with velocity clamping, done step by step as the
// rollout reaches each step: the block's X, V and P are then read once per iteration and
// the updated controls go to the simulation from L1 instead of through memory again.
// Random numbers are drawn per particle in dimension order, r1 then r2, whatever the
// blocking, so the trajectory of the swarm does not depend on it.
class SwarmStep {
 public:
  SwarmStep(const SwarmView& s, std::size_t p0) : s_(s), p0_(p0), base_(s.block(p0)) {
    for (int p = 0; p < kBlock; ++p) {
      st_[p] = s.rng[p0 + p];
      w_[p] = s.w[p0 + p];
    }
  }
  ~SwarmStep() {
    for (int p = 0; p < kBlock; ++p) s_.rng[p0_ + p] = st_[p];
  }
  SwarmStep(const SwarmStep&) = delete;
  SwarmStep& operator=(const SwarmStep&) = delete;

  static constexpr std::size_t stride() { return kBlock; }

  template <class State>
  const float* step(int i, const State&) {
    const float c1 = s_.c1, c2 = s_.c2;
    for (int k = 0; k < kControlDim; ++k) {
      const std::size_t d = std::size_t(i) * kControlDim + k;
      const float lo = s_.lo[k], hi = s_.hi[k], vm = s_.vmax[k], g = s_.G[d];
      const std::size_t o = base_ + d * kBlock;
      float* __restrict x = s_.X + o;
      float* __restrict v = s_.V + o;
      const float* __restrict pb = s_.P + o;
      float* __restrict out = buf_ + k * kBlock;
      std::uint32_t* __restrict st = st_;
      const float* __restrict w = w_;
      move_dimension<true>(x, v, pb, st, w, g, lo, hi, vm, c1, c2, out);
    }
    return buf_;
  }

 private:
  const SwarmView& s_;
  std::size_t p0_, base_;
  alignas(64) std::uint32_t st_[kBlock];
  alignas(64) float w_[kBlock];
  alignas(64) float buf_[kControlDim * kBlock];
};

void iterate(const ModelParams<float>& m, const SwarmView& s, std::size_t p0, float* terms) {
  SwarmStep src(s, p0);
  rollout(m, src, terms);
}

void evaluate_tracker(const ModelParams<float>& m, const TrackerParams<float>& t,
                      const float* X, float* terms, bool stop_early) {
  // Without stop_early every rollout runs to the end of the horizon: the reference the
  // early finish is tested against.
  TrackerControls<float, kBlock> src(m, t, X, kBlock);
  if (stop_early)
    rollout<true>(m, src, terms);
  else
    rollout<false>(m, src, terms);
}

// In the tracker encoding a particle has a few dozen dimensions, so the whole block is
// moved first (Eq. 24-25, clamped as in the controls encoding), then simulated.
void move(const SwarmView& s, std::size_t p0) {
  alignas(64) std::uint32_t st[kBlock];
  alignas(64) float w[kBlock];
  for (int p = 0; p < kBlock; ++p) {
    st[p] = s.rng[p0 + p];
    w[p] = s.w[p0 + p];
  }
  const std::size_t base = s.block(p0);
  const float c1 = s.c1, c2 = s.c2;
  for (std::size_t d = 0; d < s.D; ++d) {
    const int k = s.channel(d);
    const float lo = s.lo[k], hi = s.hi[k], vm = s.vmax[k], g = s.G[d];
    float* __restrict x = s.X + base + d * kBlock;
    float* __restrict v = s.V + base + d * kBlock;
    const float* __restrict pb = s.P + base + d * kBlock;
    move_dimension<false>(x, v, pb, st, w, g, lo, hi, vm, c1, c2, nullptr);
  }
  for (int p = 0; p < kBlock; ++p) s.rng[p0 + p] = st[p];
}

// The tracker's controls, which also write each state's positions into a LaneStore's
// trace as the rollout reaches it (step i is asked for with state i).
class TracedTracker : public TrackerControls<float, kBlock> {
 public:
  TracedTracker(const ModelParams<float>& m, const TrackerParams<float>& t, const float* knots,
                const LaneStore& store, const std::uint32_t* slot, int count)
      : TrackerControls<float, kBlock>(m, t, knots, kBlock), store_(store), slot_(slot),
        count_(count), states_(std::size_t(m.N) + 1) {}
  template <class State>
  AGPLAN_KINLINE const float* step(int i, const State& st) {
    record(i, st);
    return TrackerControls<float, kBlock>::step(i, st);
  }
  template <class State>
  void record(int i, const State& st) const {
    const float* comp[LaneStore::kTraceComps] = {st.ux, st.uy, st.uz, st.gx, st.gy};
    for (int c = 0; c < LaneStore::kTraceComps; ++c) {
      float* row = store_.trace + (std::size_t(c) * states_ + std::size_t(i)) * store_.ld;
      for (int p = 0; p < count_; ++p) row[slot_[p]] = comp[c][p];
    }
  }
  // Lane p stood still from state s on (its terms count states s+1 .. N as state s).
  void hold(int p, int s) const {
    for (int c = 0; c < LaneStore::kTraceComps; ++c) {
      float* col = store_.trace + std::size_t(c) * states_ * store_.ld + slot_[p];
      const float v = col[std::size_t(s) * store_.ld];
      for (std::size_t j = std::size_t(s) + 1; j < states_; ++j) col[j * store_.ld] = v;
    }
  }

 private:
  const LaneStore& store_;
  const std::uint32_t* slot_;
  int count_;
  std::size_t states_;
};

// Steps i0 .. i1-1 of the lanes listed in `slot` (their knots already in `src`), resumed
// from `store` unless i0 == 0, and saved back to it.
template <class Source>
int run_pass(const ModelParams<float>& m, Source& src, const LaneStore& store,
             const std::uint32_t* slot, int count, int i0, int i1) {
  Lanes<float, kBlock> L;
  float* const comps[LaneStore::kComps] = {
      L.st.ux, L.st.uy, L.st.uz, L.st.uv, L.st.uroll, L.st.upitch, L.st.uyaw,
      L.st.gx, L.st.gy, L.st.gv, L.st.gh, L.st.gs, L.st.gedt,
      L.sH, L.sE, L.sD, L.tE, L.tD, L.pen, L.dU, L.dG,
      src.state(0), src.state(1), src.state(2)};
  const std::size_t ld = store.ld;
  if (i0 == 0) {
    start_lanes(m, L);
  } else {
    for (int c = 0; c < LaneStore::kComps; ++c)
      for (int p = 0; p < kBlock; ++p) comps[c][p] = store.lanes[c * ld + slot[p]];
    for (int p = 0; p < kBlock; ++p) L.done[p] = false;
  }
  alignas(64) float terms[kNumTerms * kBlock];
  const FlushDenormals ftz;
  const int steps =
      m.circles
          ? advance<float, kBlock, false, Source, true>(m, src, L, i0, i1, terms, {})
          : advance<float, kBlock, false, Source, false>(m, src, L, i0, i1, terms, {});
  for (int p = 0; p < count; ++p) {
    const std::size_t j = slot[p];
    store.done[j] = L.done[p];
    if (L.done[p]) {
      for (int k = 0; k < kNumTerms; ++k) store.terms[k * ld + j] = terms[k * kBlock + p];
    } else {
      for (int c = 0; c < LaneStore::kComps; ++c) store.lanes[c * ld + j] = comps[c][p];
    }
  }
  if constexpr (std::is_same_v<Source, TracedTracker>) {
    // The state the pass ended on (state N of a rollout that ran to the end), then the
    // rest of the horizon of every lane that stood still.
    if (i0 + steps == m.N) src.record(m.N, L.st);
    for (int p = 0; p < count; ++p)
      if (L.done[p] && terms[kSettled * kBlock + p] < float(m.N))
        src.hold(p, int(terms[kSettled * kBlock + p]));
  }
  return steps;
}

int tracker_pass(const ModelParams<float>& m, const TrackerParams<float>& t, const SwarmView& s,
                 const LaneStore& store, const std::uint32_t* slots, int count, int i0,
                 int i1) {
  // Lanes past `count` repeat the last slot and are not saved.
  std::uint32_t slot[kBlock];
  for (int p = 0; p < kBlock; ++p) slot[p] = slots[p < count ? p : count - 1];
  thread_local std::vector<float> kn;
  kn.resize(s.D * kBlock);
  for (std::size_t d = 0; d < s.D; ++d)
    for (int p = 0; p < kBlock; ++p) kn[d * kBlock + p] = s.X[s.at(d, slot[p])];
  if (store.trace) {
    TracedTracker src(m, t, kn.data(), store, slot, count);
    return run_pass(m, src, store, slot, count, i0, i1);
  }
  TrackerControls<float, kBlock> src(m, t, kn.data(), kBlock);
  return run_pass(m, src, store, slot, count, i0, i1);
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
    const std::size_t o = s.block(p0) + d * kBlock;
    const float* __restrict x = s.X + o;
    float* __restrict pb = s.P + o;
#pragma GCC ivdep
    for (int p = 0; p < kBlock; ++p) pb[p] = mask[p] > 0.5f ? x[p] : pb[p];
  }
}

}  // namespace

const FastKernels& AGPLAN_CAT(kernels_, AGPLAN_ISA)() {
  static const FastKernels k{AGPLAN_STR(AGPLAN_ISA), &evaluate, &iterate, &evaluate_tracker,
                             &move, &tracker_pass, &keep_best};
  return k;
}

}  // namespace agplan::detail
