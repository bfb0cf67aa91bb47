// The optimiser's hot loops (float, vectorised), compiled once per instruction set and
// chosen at run time by fast_kernels().
#pragma once

#include "kernel_impl.hpp"
#include "tracker_impl.hpp"

#include <cstddef>
#include <cstdint>

namespace agplan::detail {

// Particles per block: a multiple of every vector width, small enough for L1.
constexpr int kBlock = 32;
// Box channels a swarm may have: the tracker's 5 per escort pair, for up to kFleetMaxPairs
// pairs of a fleet (agplan/types.hpp); a single plan uses the first 5.
constexpr int kMaxBoxChannels = 5 * kFleetMaxPairs;

// X, V and P are stored block by block, [block][d][lane]: the data of one block is
// contiguous, so the once-per-iteration pass over it streams through memory and the
// hardware prefetchers keep up (a [d][particle] layout makes every step a fresh miss).
struct SwarmView {
  float* X = nullptr;  // positions      at(d, p)
  float* V = nullptr;  // velocities     at(d, p)
  float* P = nullptr;  // personal bests at(d, p)
  const float* G = nullptr;   // global best [d]
  const float* w = nullptr;   // inertia per particle [ld]
  std::uint32_t* rng = nullptr;  // stream per particle [ld]
  float lo[kMaxBoxChannels] = {}, hi[kMaxBoxChannels] = {}, vmax[kMaxBoxChannels] = {};
  float c1 = 2, c2 = 2;
  std::size_t D = 0, ld = 0;  // dimensions; particles padded to whole blocks
  // Dimension d belongs to box channel d % 5 in the controls encoding (knots == 0), to
  // channel d / knots in the tracker encoding (a fleet's pair k has channels 5k .. 5k+4).
  int knots = 0;
  int channel(std::size_t d) const { return knots ? int(d / std::size_t(knots)) : int(d % 5); }

  std::size_t block(std::size_t p0) const { return p0 / kBlock * D * kBlock; }
  std::size_t at(std::size_t d, std::size_t p) const {
    return block(p) + d * kBlock + p % kBlock;
  }
};

// The tracker encoding's rollouts run in passes of kPassSteps steps: after each pass the
// plans that still move are regrouped into full blocks, so that the ones that have stopped
// on their goals (or given up) leave the vector lanes to those that have not. LaneStore
// keeps, per slot, what a rollout carries from one pass to the next.
constexpr int kPassSteps = 32;
struct LaneStore {
  // 13 state components (BlockState), 8 running sums (Lanes), 3 of the tracker, in the
  // order tracker_pass lists them.
  static constexpr int kComps = 13 + 8 + TrackerControls<float, kBlock>::kStateDim;
  static constexpr int kEdt = 12, kProgress = 21, kPhaseUgv = 22;
  float* lanes = nullptr;         // [kComps][ld]
  float* terms = nullptr;         // [kNumTerms][ld], final once done
  std::uint8_t* done = nullptr;   // [ld]
  std::size_t ld = 0;
  // Optional (a fleet's joint objective): every state's positions, in the kernel's frame,
  // trace[(c * (N+1) + i) * ld + slot] for c = 0 .. 4: UAV x, y, z, UGV x, y. A rollout
  // that stood still from state s on has its states s+1 .. N set to state s, as its terms
  // count them.
  float* trace = nullptr;
  static constexpr int kTraceComps = 5;
};

// Whether the rollout saved in slot p needs the tracker's final laws on its next step
// (TrackerControls::step): the same test, on the saved state.
inline bool needs_final(const TrackerParams<float>& t, const LaneStore& store, std::size_t p) {
  const auto at = [&](int c) { return store.lanes[std::size_t(c) * store.ld + p]; };
  return TrackerControls<float, kBlock>::needs_final(t, at(LaneStore::kProgress),
                                                     at(LaneStore::kPhaseUgv), at(LaneStore::kEdt));
}

struct FastKernels {
  const char* isa;
  // Terms of kBlock particles whose controls are U[(i*5 + k)*stride + p]: terms[t*kBlock + p].
  void (*evaluate)(const ModelParams<float>& m, const float* U, std::size_t stride,
                   float* terms);
  // One iteration for the kBlock particles starting at p0: the swarm update (Eq. 24-25,
  // velocity clamping) fused with the evaluation of the moved particles.
  void (*iterate)(const ModelParams<float>& m, const SwarmView& s, std::size_t p0,
                  float* terms);
  // The tracker encoding, a block whose knots are X[(c*K + j)*kBlock + p]; stop_early
  // finishes a plan once it stands still, as the swarm's passes do.
  void (*evaluate_tracker)(const ModelParams<float>& m, const TrackerParams<float>& t,
                           const float* X, float* terms, bool stop_early);
  // The swarm update (Eq. 24-25, velocity clamping) of the block starting at p0.
  void (*move)(const SwarmView& s, std::size_t p0);
  // Steps i0 .. i1-1 of the rollouts of the `count` (<= kBlock) slots listed, knots read
  // from s.X; started afresh when i0 == 0, else resumed from `store`, and saved back to
  // it (terms and done flag of every slot whose rollout ended). Returns the steps run.
  int (*tracker_pass)(const ModelParams<float>& m, const TrackerParams<float>& t,
                      const SwarmView& s, const LaneStore& store, const std::uint32_t* slots,
                      int count, int i0, int i1);
  // P <- X for the particles of the block whose mask is set.
  void (*keep_best)(const SwarmView& s, std::size_t p0, const std::uint8_t* improved);
};

const FastKernels& fast_kernels();

}  // namespace agplan::detail
