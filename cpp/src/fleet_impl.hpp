// The metres a fleet's pairs are charged for what they do to each other (agplan/fleet.hpp),
// in one template for both precisions: the swarm's float traces and the exact double
// rollouts measure the same quantities the same way (check/fleet_verify.py's).
#pragma once

#include "agplan/fleet.hpp"
#include "kernel_fast.hpp"

#include <cmath>
#include <vector>

namespace agplan::detail {

// Least distance within one step of two points moving linearly from a0 to a1 and from b0
// to b1 (the first `dims` coordinates): the relative position r(s) = r0 + s dr is closest
// at s = -r0.dr / dr.dr, clipped to [0, 1].
template <class T>
inline T closest_approach(const T* a0, const T* a1, const T* b0, const T* b1, int dims) {
  T r0[3] = {}, dr[3] = {};
  T rd = 0, dd = 0;
  for (int c = 0; c < dims; ++c) {
    r0[c] = a0[c] - b0[c];
    dr[c] = (a1[c] - b1[c]) - r0[c];
    rd += r0[c] * dr[c];
    dd += dr[c] * dr[c];
  }
  T s = dd > T(0) ? -rd / dd : T(0);
  s = s < T(0) ? T(0) : (s > T(1) ? T(1) : s);
  T d2 = 0;
  for (int c = 0; c < dims; ++c) {
    const T e = r0[c] + s * dr[c];
    d2 += e * e;
  }
  return std::sqrt(d2);
}

// What fleet_metres needs of a request, with the margins of one measure folded in.
struct FleetGeometry {
  int pairs = 0, N = 0;
  std::vector<int> delay;                 // per pair
  double uav_least = 0, ugv_least = 0;    // separation (+ margin)
  std::vector<FleetLink> links;           // max_m (- margin)
  std::vector<bool> ground;               // per vehicle: its z is read (a UGV in a link)

  FleetGeometry(const FleetRequest& r, bool with_margins)
      : pairs(int(r.pairs.size())), N(r.pairs.empty() ? 0 : r.pairs[0].scenario.N),
        uav_least(r.uav_separation_m + (with_margins ? r.separation_margin_m : 0.0)),
        ugv_least(r.ugv_separation_m + (with_margins ? r.separation_margin_m : 0.0)),
        links(r.links), ground(std::size_t(2 * pairs), false) {
    for (const auto& p : r.pairs) delay.push_back(p.delay);
    for (auto& l : links) {
      l.max_m -= with_margins ? r.link_margin_m : 0.0;
      for (const int v : {l.a, l.b})
        if (v % 2 == 1) ground[std::size_t(v)] = true;
    }
  }
};

// The metres of one fleet plan. pos(v, j, ground, xyz) gives vehicle v's position at its
// own state j in one frame for all vehicles (a UGV's z: the ground under it, needed only
// when `ground`); vehicle v of pair v / 2 waits delay states at its start, so at the
// fleet's state t it is at its own state max(0, t - delay).
template <class T, class Pos>
FleetMetres fleet_metres(const FleetGeometry& g, const Pos& pos) {
  const int V = 2 * g.pairs, N = g.N;
  constexpr int kMax = 2 * kFleetMaxPairs;
  T cur[kMax][3], nxt[kMax][3];
  auto at = [&](int v, int t, T* xyz) {
    const int j = t - g.delay[std::size_t(v / 2)];
    pos(v, j > 0 ? j : 0, bool(g.ground[std::size_t(v)]), xyz);
  };
  T sep = 0, link = 0, slack = 0;
  auto links_at = [&](T (*p)[3]) {
    for (const FleetLink& l : g.links) {
      const T dx = p[l.a][0] - p[l.b][0], dy = p[l.a][1] - p[l.b][1], dz = p[l.a][2] - p[l.b][2];
      const T d = std::sqrt(dx * dx + dy * dy + dz * dz) - T(l.max_m);
      link += d > T(0) ? d : T(0);
    }
  };
  for (int v = 0; v < V; ++v) at(v, 0, cur[v]);
  for (int t = 0; t < N; ++t) {
    for (int v = 0; v < V; ++v) at(v, t + 1, nxt[v]);
    links_at(cur);
    for (int kind = 0; kind < 2; ++kind) {  // UAVs (even vehicles) in 3-D, UGVs in 2-D
      const T least = T(kind == 0 ? g.uav_least : g.ugv_least);
      const int dims = kind == 0 ? 3 : 2;
      for (int a = kind; a < V; a += 2)
        for (int b = a + 2; b < V; b += 2) {
          const T d = closest_approach<T>(cur[a], nxt[a], cur[b], nxt[b], dims);
          sep += d < least ? least - d : T(0);
        }
    }
    for (int v = 0; v < V; ++v)
      for (int c = 0; c < 3; ++c) cur[v][c] = nxt[v][c];
  }
  links_at(cur);
  // A delay of k states cuts the last k: they must be where the plan ends.
  for (int v = 0; v < V; ++v) {
    const int k = g.delay[std::size_t(v / 2)];
    if (k == 0) continue;
    const int dims = v % 2 == 0 ? 3 : 2;
    T end[3], p[3];
    pos(v, N, false, end);
    for (int j = N - k; j < N; ++j) {
      pos(v, j, false, p);
      T d2 = 0;
      for (int c = 0; c < dims; ++c) d2 += (p[c] - end[c]) * (p[c] - end[c]);
      slack += std::sqrt(d2);
    }
  }
  return {double(sep), double(link), double(slack)};
}

}  // namespace agplan::detail
