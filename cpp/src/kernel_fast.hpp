// The optimiser's hot loops (float, vectorised), compiled once per instruction set and
// chosen at run time by fast_kernels().
#pragma once

#include "kernel_impl.hpp"

#include <cstddef>
#include <cstdint>

namespace agplan::detail {

// Particles per block: a multiple of every vector width, small enough for L1.
constexpr int kBlock = 32;

struct SwarmView {
  float* X = nullptr;  // positions  [d][ld]
  float* V = nullptr;  // velocities [d][ld]
  float* P = nullptr;  // personal bests [d][ld]
  const float* G = nullptr;   // global best [d]
  const float* w = nullptr;   // inertia per particle [ld]
  std::uint32_t* rng = nullptr;  // stream per particle [ld]
  float lo[5] = {}, hi[5] = {}, vmax[5] = {};
  float c1 = 2, c2 = 2;
  std::size_t D = 0, ld = 0;
};

struct FastKernels {
  const char* isa;
  // Terms of the kBlock particles starting at p0: terms[t*kBlock + p].
  void (*evaluate)(const ModelParams<float>& m, const float* X, std::size_t ld,
                   std::size_t p0, float* terms);
  // One iteration for the kBlock particles starting at p0: the swarm update (Eq. 24-25,
  // velocity clamping) fused with the evaluation of the moved particles.
  void (*iterate)(const ModelParams<float>& m, const SwarmView& s, std::size_t p0,
                  float* terms);
  // P <- X for the particles of the block whose mask is set.
  void (*keep_best)(const SwarmView& s, std::size_t p0, const std::uint8_t* improved);
};

const FastKernels& fast_kernels();

}  // namespace agplan::detail
