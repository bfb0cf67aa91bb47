// The one implementation of the discrete model (docs/discretisation.md), templated on the
// scalar type and written structure-of-arrays over a block of B particles so that the
// inner loops vectorise. Instantiated in double without fast-math (kernel_exact.cpp, the
// numbers we report) and in float with fast-math once per ISA (kernel_fast.cpp).
#pragma once

#include "agplan/problem.hpp"
#include "agplan/world.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <type_traits>
#include <utility>

namespace agplan::detail {

// Trigonometry of the float kernel, inline so that the vectorised loop keeps its registers
// (a libmvec call clobbers all of them): Cody-Waite reduction to |r| <= pi/4 and Taylor
// polynomials, error below 1e-7 for the angles the model sees (|x| < 1e3). The double
// instantiation, whose numbers are reported, keeps libm. Forced inline: GCC's heuristics
// left them calls in one tracker variant of the AVX2 build, and a call in the loop keeps
// the whole loop scalar (the AVX2 tracker was slower than the generic one).
#define AGPLAN_KINLINE __attribute__((always_inline)) inline
AGPLAN_KINLINE void k_sincos(float x, float& s, float& c) {
  const float t = x * 0.636619772f;                    // 2/pi
  const int q = static_cast<int>(t + (t >= 0.0f ? 0.5f : -0.5f));
  const float qf = static_cast<float>(q);
  const float r = (x - qf * 1.57079601f) - qf * 3.13916473e-07f;  // pi/2 in two parts
  const float r2 = r * r;
  const float sr = r + r * r2 * (-1.66666667e-1f + r2 * (8.33333333e-3f +
                   r2 * (-1.98412698e-4f + r2 * 2.75573192e-6f)));
  const float cr = 1.0f + r2 * (-0.5f + r2 * (4.16666667e-2f + r2 * (-1.38888889e-3f +
                   r2 * 2.48015873e-5f)));
  const bool swap = (q & 1) != 0;
  const float s0 = swap ? cr : sr, c0 = swap ? sr : cr;
  s = (q & 2) ? -s0 : s0;
  c = ((q + 1) & 2) ? -c0 : c0;
}
AGPLAN_KINLINE float k_tan(float x) {
  float s, c;
  k_sincos(x, s, c);
  return s / c;
}
AGPLAN_KINLINE float k_atan(float x) {
  const float ax = x < 0.0f ? -x : x;
  const bool inv = ax > 1.0f;
  const float t = inv ? 1.0f / ax : ax;                // [0, 1]
  const bool big = t > 0.414213562f;                   // tan(pi/8)
  const float u = big ? (t - 1.0f) / (t + 1.0f) : t;   // |u| <= tan(pi/8)
  const float u2 = u * u;
  const float p = u + u * u2 * (-3.33333333e-1f + u2 * (2.0e-1f + u2 * (-1.42857143e-1f +
                  u2 * (1.11111111e-1f + u2 * (-9.09090909e-2f + u2 * 7.69230769e-2f)))));
  const float a0 = big ? 0.785398163f + p : p;
  const float a = inv ? 1.57079633f - a0 : a0;
  return x < 0.0f ? -a : a;
}
AGPLAN_KINLINE float k_sqrt(float x) { return ::sqrtf(x); }
inline void k_sincos(double x, double& s, double& c) { s = ::sin(x); c = ::cos(x); }
inline double k_tan(double x) { return ::tan(x); }
inline double k_atan(double x) { return ::atan(x); }
inline double k_sqrt(double x) { return ::sqrt(x); }

// By value: std::min/max return references, which turns a clamp of a loaded value into
// control flow that stops the vectoriser.
template <class T> inline T vmin(T a, T b) { return a < b ? a : b; }
template <class T> inline T vmax(T a, T b) { return a > b ? a : b; }
template <class T> inline T vabs(T a) { return a < T(0) ? -a : a; }

template <class T>
struct GridView {
  const T* data = nullptr;
  int rows = 0, cols = 0;
  T ox = 0, oy = 0, inv_cs = 1;
};

template <class T>
inline T bilinear(const GridView<T>& g, T x, T y) {
  T fc = (x - g.ox) * g.inv_cs;
  T fr = (y - g.oy) * g.inv_cs;
  fc = vmin(vmax(fc, T(0)), T(g.cols - 1));
  fr = vmin(vmax(fr, T(0)), T(g.rows - 1));
  // fc, fr >= 0, so truncation is floor.
  const int c0 = vmin(static_cast<int>(fc), g.cols - 2);
  const int r0 = vmin(static_cast<int>(fr), g.rows - 2);
  const T tx = fc - T(c0), ty = fr - T(r0);
  const int k = r0 * g.cols + c0;
  const T a = g.data[k], b = g.data[k + 1], c = g.data[k + g.cols], d = g.data[k + g.cols + 1];
  return (T(1) - ty) * ((T(1) - tx) * a + tx * b) + ty * ((T(1) - tx) * c + tx * d);
}

// Everything the kernel reads, in the kernel's scalar type, with margins folded in.
template <class T>
struct ModelParams {
  int N = 0;
  T dt = 0, inv_dt = 0;
  double shift_x = 0, shift_y = 0;  // world position of the kernel frame's origin
  T x0[kUavStateDim] = {};  // UAV start state
  T g0[kUgvStateDim] = {};  // UGV start state
  T goal_uav[3] = {}, goal_ugv[2] = {};
  T uav_v_max = 0, ugv_v_max = 0, pitch_max = 0, steer_max = 0, inv_wheelbase = 0;
  T h_mid = 0, band_lo = 0, band_hi = 0;  // tightened band
  T uav_clr = 0, ugv_clr = 0, nofly_margin = 0, link_max = 0, lat_max = 0, bank_max = 0;
  T b[5] = {};
  T penalty = 0, terminal = 0;
  GridView<T> H, edt, sdf;
  // The float kernel measures no-fly distance to the zones' circles when every zone is a
  // circle (World::nofly_circular) and there are at most kMaxCircles of them: a few square
  // roots instead of a gathered SDF lookup. Unused slots sit far away. The exact double
  // path always uses the SDF, as the NumPy reference does.
  static constexpr int kMaxCircles = 8;
  bool circles = false;
  T cx[kMaxCircles] = {}, cy[kMaxCircles] = {}, cr[kMaxCircles] = {};
};

template <class T>
ModelParams<T> make_params(const World& w, const Scenario& sc, const Margins& m,
                           const T* H, const T* edt, const T* sdf) {
  ModelParams<T> p;
  const Limits& L = sc.limits;
  p.N = sc.N;
  p.dt = T(sc.dt);
  p.inv_dt = T(1.0 / sc.dt);
  // The float kernel works in a frame centred on the UGV's goal: near the goals, where the
  // final approach needs millimetres, float positions then keep about 1e-7 m instead of
  // the 1e-4 m they have at a kilometre from the map's origin.
  const double sx = std::is_same_v<T, float> ? sc.goal_ugv.x() : 0.0;
  const double sy = std::is_same_v<T, float> ? sc.goal_ugv.y() : 0.0;
  p.shift_x = sx; p.shift_y = sy;
  p.x0[0] = T(sc.start_uav.x() - sx); p.x0[1] = T(sc.start_uav.y() - sy);
  p.x0[2] = T(sc.start_uav.z());
  p.x0[3] = T(sc.speed_uav); p.x0[5] = T(sc.pitch_uav); p.x0[6] = T(sc.heading_uav);
  p.g0[0] = T(sc.start_ugv.x() - sx); p.g0[1] = T(sc.start_ugv.y() - sy);
  p.g0[2] = T(sc.speed_ugv); p.g0[3] = T(sc.heading_ugv); p.g0[4] = T(sc.steer_ugv);
  p.goal_uav[0] = T(sc.goal_uav.x() - sx); p.goal_uav[1] = T(sc.goal_uav.y() - sy);
  p.goal_uav[2] = T(sc.goal_uav.z());
  p.goal_ugv[0] = T(sc.goal_ugv.x() - sx); p.goal_ugv[1] = T(sc.goal_ugv.y() - sy);
  p.uav_v_max = T(L.uav_v_max); p.ugv_v_max = T(L.ugv_v_max);
  p.pitch_max = T(L.uav_pitch_max); p.steer_max = T(L.ugv_steer_max);
  p.inv_wheelbase = T(1.0 / L.wheelbase_m);
  p.h_mid = T(0.5 * (L.h_min_m + L.h_max_m));
  p.band_lo = T(L.h_min_m + m.band); p.band_hi = T(L.h_max_m - m.band);
  p.uav_clr = T(L.uav_clearance_m + m.clearance); p.ugv_clr = T(L.ugv_clearance_m + m.clearance);
  p.nofly_margin = T(m.nofly);
  p.link_max = T(L.link_max_m - m.link);
  // An infinite limit must stay infinite after subtracting its margin (max(0, x - inf) = 0).
  p.lat_max = T(std::isinf(L.ugv_lat_acc_max) ? L.ugv_lat_acc_max : L.ugv_lat_acc_max - m.lat);
  p.bank_max = T(std::isinf(L.uav_bank_max) ? L.uav_bank_max : L.uav_bank_max - m.bank);
  p.b[0] = T(sc.weights.b1); p.b[1] = T(sc.weights.b2); p.b[2] = T(sc.weights.b3);
  p.b[3] = T(sc.weights.b4); p.b[4] = T(sc.weights.b5);
  p.penalty = T(sc.penalty_weight);
  p.terminal = T(sc.terminal_weight);
  auto view = [&](const T* data) {
    GridView<T> g;
    g.data = data; g.rows = int(w.rows()); g.cols = int(w.cols());
    g.ox = T(w.origin().x() - sx); g.oy = T(w.origin().y() - sy); g.inv_cs = T(1.0 / w.cell_size());
    return g;
  };
  p.H = view(H); p.edt = view(edt); p.sdf = view(sdf);
  const auto& circ = w.nofly_circles();
  if (std::is_same_v<T, float> && w.nofly_circular() &&
      circ.size() <= std::size_t(ModelParams<T>::kMaxCircles)) {
    p.circles = true;
    for (int z = 0; z < ModelParams<T>::kMaxCircles; ++z) {
      const bool used = std::size_t(z) < circ.size();
      p.cx[z] = T(used ? circ[std::size_t(z)].centre.x() - sx : 1e9);
      p.cy[z] = T(used ? circ[std::size_t(z)].centre.y() - sy : 1e9);
      p.cr[z] = T(used ? circ[std::size_t(z)].radius : 0.0);
    }
  }
  return p;
}

// kSettled: the check step from which a plan stood still (its state and its control
// source's state repeat), N if never; its rollout ended there (the fast path only).
enum TermIndex {
  kF, kUavH, kUavE, kUavD, kUgvE, kUgvD, kPunUav, kPunUgv, kPunCon, kSettled, kNumTerms
};

// A control source that can tell whether its own state changed over a step (the tracker's
// progress and phases): `snapshot()` before the step, `unchanged(p)` after it. Sources
// without it (the per-step encoding, whose controls change every step) never settle.
template <class S, class = void> struct CanSettle : std::false_type {};
template <class S>
struct CanSettle<S, std::void_t<decltype(std::declval<S&>().snapshot())>> : std::true_type {};
constexpr int kSettleEvery = 8;

// Optional full output of one block (exact path only): row-major per particle.
template <class T>
struct Recorder {
  T* uav = nullptr;       // [B][N+1][7]
  T* ugv = nullptr;       // [B][N+1][5]
  T* controls = nullptr;  // [B][N][5] effective
  T* roll_rate = nullptr; // [B][N]
};

// The states of a block of B particles during a rollout, one array per state component.
template <class T, int B>
struct BlockState {
  alignas(64) T ux[B], uy[B], uz[B], uv[B], uroll[B], upitch[B], uyaw[B];
  alignas(64) T gx[B], gy[B], gv[B], gh[B], gs[B];
  // The UGV's clearance at state i (distance to undrivable ground, no margin), for control
  // sources that react to it; large before the first step.
  alignas(64) T gedt[B];
};

// Everything a block's rollout carries from one step to the next, so that a rollout can be
// stopped after any step and resumed, in another block (the swarm regroups the plans that
// still move, kernel_fast.cpp). done[p]: lane p's terms are final and written.
template <class T, int B>
struct Lanes {
  BlockState<T, B> st;
  alignas(64) T sH[B], sE[B], sD[B], tE[B], tD[B], pen[B], dU[B], dG[B];
  bool done[B];
};

template <class T, int B>
void start_lanes(const ModelParams<T>& m, Lanes<T, B>& L) {
  BlockState<T, B>& st = L.st;
  for (int p = 0; p < B; ++p) {
    st.ux[p] = m.x0[0]; st.uy[p] = m.x0[1]; st.uz[p] = m.x0[2]; st.uv[p] = m.x0[3];
    st.uroll[p] = 0; st.upitch[p] = m.x0[5]; st.uyaw[p] = m.x0[6];
    st.gx[p] = m.g0[0]; st.gy[p] = m.g0[1]; st.gv[p] = m.g0[2]; st.gh[p] = m.g0[3];
    st.gs[p] = m.g0[4];
    st.gedt[p] = T(1e30);
    L.sH[p] = L.sE[p] = L.sD[p] = L.tE[p] = L.tD[p] = L.pen[p] = L.dU[p] = L.dG[p] = 0;
    L.done[p] = false;
  }
}

// Lane p's terms into terms[t*B + p], with `rest` more steps that each add d[0..5] to the
// running sums (sH, sE, sD, tE, tD, pen) of a plan that stands still.
template <class T, int B>
void finish_lane(const ModelParams<T>& m, const Lanes<T, B>& L, int p, T rest, const T* d,
                 T settled, T* __restrict terms) {
  const T sH = L.sH[p] + rest * d[0], sE = L.sE[p] + rest * d[1], sD = L.sD[p] + rest * d[2];
  const T tE = L.tE[p] + rest * d[3], tD = L.tD[p] + rest * d[4], pen = L.pen[p] + rest * d[5];
  const T gv = L.st.gv[p];
  const T last_lat = vmax(T(0), gv * gv * vabs(k_tan(L.st.gs[p])) * m.inv_wheelbase - m.lat_max);
  const T pc = m.penalty * (pen + last_lat);
  const T pu = m.terminal * L.dU[p], pg = m.terminal * L.dG[p];
  terms[kUavH * B + p] = sH;
  terms[kUavE * B + p] = sE;
  terms[kUavD * B + p] = sD;
  terms[kUgvE * B + p] = tE;
  terms[kUgvD * B + p] = tD;
  terms[kPunUav * B + p] = pu;
  terms[kPunUgv * B + p] = pg;
  terms[kPunCon * B + p] = pc;
  terms[kSettled * B + p] = settled;
  terms[kF * B + p] = m.b[0] * sH + m.b[1] * sE + m.b[2] * sD + m.b[3] * tE + m.b[4] * tD +
                      pu + pg + pc;
}

// Where a rollout reads the commanded controls of step i: step(i, state)[k * stride() + p],
// called before step i is integrated, with the block's state i. This one reads a control
// array laid out [step][component][particle]; the swarm's update (kernel_fast.cpp) and the
// tracker (tracker_impl.hpp) compute each step's controls just before they are used.
template <class T>
struct StridedControls {
  const T* U;
  std::size_t ld;
  template <class State>
  const T* step(int i, const State&) const { return U + std::size_t(i) * kControlDim * ld; }
  std::size_t stride() const { return ld; }
};

// Steps i0 .. i1-1 of a block's rollout. A lane that stands still (float path, sources
// that can tell) is finished at the check where that is seen: the rest of its horizon
// repeats that step. At i1 == N every lane left is finished. Returns the steps run (fewer
// than i1 - i0 when every lane is done before). With Record, also writes every state (the
// exact path, which never stops early).
template <class T, int B, bool Record, class Source, bool Circles = false, bool StopEarly = true>
__attribute__((noinline)) int advance(const ModelParams<T>& m, Source& src, Lanes<T, B>& L, int i0, int i1,
            T* __restrict terms, const Recorder<T>& rec) {
  BlockState<T, B>& st = L.st;
  T* __restrict ux = st.ux; T* __restrict uy = st.uy; T* __restrict uz = st.uz;
  T* __restrict uv = st.uv; T* __restrict uroll = st.uroll; T* __restrict upitch = st.upitch;
  T* __restrict uyaw = st.uyaw;
  T* __restrict gx = st.gx; T* __restrict gy = st.gy; T* __restrict gv = st.gv;
  T* __restrict gh = st.gh; T* __restrict gs = st.gs;
  T* __restrict sH = L.sH; T* __restrict sE = L.sE; T* __restrict sD = L.sD;
  T* __restrict tE = L.tE; T* __restrict tD = L.tD; T* __restrict pen = L.pen;
  T* __restrict dU = L.dU; T* __restrict dG = L.dG;
  T* __restrict gedt_out = st.gedt;
  // Every parameter as a local value: loads through `m` inside the loop are not provably
  // invariant to GCC, and that alone stops the vectoriser.
  const int N = m.N;
  const T dt = m.dt, inv_dt = m.inv_dt, inv_g = T(1.0 / kGravity);
  const T uav_v_max = m.uav_v_max, ugv_v_max = m.ugv_v_max, pitch_max = m.pitch_max;
  const T steer_max = m.steer_max, inv_wb = m.inv_wheelbase, h_mid = m.h_mid;
  const T band_lo = m.band_lo, band_hi = m.band_hi, uav_clr = m.uav_clr, ugv_clr = m.ugv_clr;
  const T nofly_margin = m.nofly_margin, link_max = m.link_max, lat_max = m.lat_max;
  const T bank_max = m.bank_max;
  const T gu0 = m.goal_uav[0], gu1 = m.goal_uav[1], gu2 = m.goal_uav[2];
  const T gg0 = m.goal_ugv[0], gg1 = m.goal_ugv[1];
  const GridView<T> gridH = m.H, gridE = m.edt, gridS = m.sdf;
  constexpr int NC = ModelParams<T>::kMaxCircles;
  T zx[NC], zy[NC], zr[NC];
  for (int z = 0; z < NC; ++z) zx[z] = m.cx[z], zy[z] = m.cy[z], zr[z] = m.cr[z];
  const std::size_t ld = src.stride();
  // Standstill: once a plan's state and its source's state repeat over a step, every later
  // step repeats that step, terms included. The float path checks every kSettleEvery steps.
  constexpr bool Settle = !Record && StopEarly && CanSettle<Source>::value;
  alignas(64) T prev[12][B];
  alignas(64) T acc0[6][B];
  int i = i0;
  for (; i < i1; ++i) {
    const bool check = Settle && i % kSettleEvery == kSettleEvery - 1;
    if constexpr (Settle) {
      if (check) {
        src.snapshot();
        const T* cur[12] = {ux, uy, uz, uv, uroll, upitch, uyaw, gx, gy, gv, gh, gs};
        for (int c = 0; c < 12; ++c)
          for (int p = 0; p < B; ++p) prev[c][p] = cur[c][p];
        const T* acc[6] = {sH, sE, sD, tE, tD, pen};
        for (int c = 0; c < 6; ++c)
          for (int p = 0; p < B; ++p) acc0[c][p] = acc[c][p];
      }
    }
    const T* __restrict u = src.step(i, st);
    // The lateral limit counts states 1..N (docs/discretisation.md): state 0 is the given
    // start, which may be moving and steering when a plan continues another one.
    const T lat_on = i > 0 ? T(1) : T(0);
#pragma GCC ivdep
    for (int p = 0; p < B; ++p) {
      // UAV (Eq. 1) with speed and pitch kept in bounds by clamping the rates.
      const T v = uv[p], pitch = upitch[p], yaw = uyaw[p];
      const T a = vmin(vmax(u[p], -v * inv_dt), (uav_v_max - v) * inv_dt);
      const T q = vmin(vmax(u[ld + p], (-pitch_max - pitch) * inv_dt),
                           (pitch_max - pitch) * inv_dt);
      const T r = u[2 * ld + p];
      T cp, sp, cy, sy;
      k_sincos(pitch, sp, cp);
      k_sincos(yaw, sy, cy);
      const T roll = k_atan(v * r * cp * inv_g);  // coordinated turn
      const T roll_rate = (roll - uroll[p]) * inv_dt;
      if constexpr (Record) {
        const std::size_t o = (std::size_t(p) * (N + 1) + i) * kUavStateDim;
        rec.uav[o + 4] = roll;  // state i carries the roll held over segment i
        if (i == 0) {
          rec.uav[o + 0] = ux[p]; rec.uav[o + 1] = uy[p]; rec.uav[o + 2] = uz[p];
          rec.uav[o + 3] = v; rec.uav[o + 5] = pitch; rec.uav[o + 6] = yaw;
        }
      }
      uroll[p] = roll;
      ux[p] += v * cp * cy * dt;
      uy[p] += v * cp * sy * dt;
      uz[p] += v * sp * dt;
      uv[p] = v + a * dt;
      upitch[p] = pitch + q * dt;
      uyaw[p] = yaw + r * dt;
      sE[p] += a * a + roll_rate * roll_rate + q * q + r * r;  // Eq. (6)
      const T bank = vmax(T(0), vabs(roll) - bank_max);

      // UGV (Eq. 2), speed and steering kept in bounds the same way.
      const T w_v = gv[p], head = gh[p], steer = gs[p];
      const T ag = vmin(vmax(u[3 * ld + p], -w_v * inv_dt), (ugv_v_max - w_v) * inv_dt);
      const T om = vmin(vmax(u[4 * ld + p], (-steer_max - steer) * inv_dt),
                            (steer_max - steer) * inv_dt);
      const T ts = k_tan(steer);
      // Lateral acceleration of state i (i >= 1); the last state is added below.
      const T lat = lat_on * vmax(T(0), w_v * w_v * vabs(ts) * inv_wb - lat_max);
      T ch, sh;
      k_sincos(head, sh, ch);
      gx[p] += w_v * ch * dt;
      gy[p] += w_v * sh * dt;
      gh[p] = head + w_v * ts * inv_wb * dt;
      gv[p] = w_v + ag * dt;
      gs[p] = steer + om * dt;
      tE[p] += ag * ag + om * om;  // Eq. (11)

      // Terms of state i+1 (Eq. 5, 8, 13) and its constraint violations.
      const T hg = bilinear(gridH, gx[p], gy[p]);
      const T h = uz[p] - hg;
      sH[p] += (h - h_mid) * (h - h_mid);
      const T ex = ux[p] - gu0, ey = uy[p] - gu1, ez = uz[p] - gu2;
      const T du = k_sqrt(ex * ex + ey * ey + ez * ez);
      const T fx = gx[p] - gg0, fy = gy[p] - gg1;
      const T dg = k_sqrt(fx * fx + fy * fy);
      sD[p] += du; tD[p] += dg; dU[p] = du; dG[p] = dg;
      const T band = vmax(T(0), band_lo - h) + vmax(T(0), h - band_hi);
      const T clr = vmax(T(0), uav_clr - (uz[p] - bilinear(gridH, ux[p], uy[p])));
      const T gedt = bilinear(gridE, gx[p], gy[p]);
      gedt_out[p] = gedt;
      const T gclr = vmax(T(0), ugv_clr - gedt);
      T nfd;
      if constexpr (Circles) {
        nfd = T(1e30);
#pragma GCC unroll 8
        for (int z = 0; z < NC; ++z) {
          const T dx = ux[p] - zx[z], dy = uy[p] - zy[z];
          nfd = vmin(nfd, k_sqrt(dx * dx + dy * dy) - zr[z]);
        }
      } else {
        nfd = bilinear(gridS, ux[p], uy[p]);
      }
      const T nf = vmax(T(0), nofly_margin - nfd);
      const T lx = ux[p] - gx[p], ly = uy[p] - gy[p];
      const T link = vmax(T(0), k_sqrt(lx * lx + ly * ly + h * h) - link_max);
      pen[p] += band + clr + gclr + nf + link + lat + bank;
      if constexpr (Record) {
        const std::size_t o = (std::size_t(p) * (N + 1) + i + 1) * kUavStateDim;
        rec.uav[o + 0] = ux[p]; rec.uav[o + 1] = uy[p]; rec.uav[o + 2] = uz[p];
        rec.uav[o + 3] = uv[p]; rec.uav[o + 4] = roll; rec.uav[o + 5] = upitch[p];
        rec.uav[o + 6] = uyaw[p];
        const std::size_t og = (std::size_t(p) * (N + 1) + i + 1) * kUgvStateDim;
        if (i == 0) {
          const std::size_t o0 = std::size_t(p) * (N + 1) * kUgvStateDim;
          rec.ugv[o0 + 0] = m.g0[0]; rec.ugv[o0 + 1] = m.g0[1]; rec.ugv[o0 + 2] = m.g0[2];
          rec.ugv[o0 + 3] = m.g0[3]; rec.ugv[o0 + 4] = m.g0[4];
        }
        rec.ugv[og + 0] = gx[p]; rec.ugv[og + 1] = gy[p]; rec.ugv[og + 2] = gv[p];
        rec.ugv[og + 3] = gh[p]; rec.ugv[og + 4] = gs[p];
        const std::size_t oc = (std::size_t(p) * N + i) * kControlDim;
        rec.controls[oc + 0] = a; rec.controls[oc + 1] = q; rec.controls[oc + 2] = r;
        rec.controls[oc + 3] = ag; rec.controls[oc + 4] = om;
        rec.roll_rate[std::size_t(p) * N + i] = roll_rate;
      }
    }
    if constexpr (Settle) {
      if (check) {
        const T* cur[12] = {ux, uy, uz, uv, uroll, upitch, uyaw, gx, gy, gv, gh, gs};
        const T* acc[6] = {sH, sE, sD, tE, tD, pen};
        bool all = true;
        for (int p = 0; p < B; ++p) {
          if (L.done[p]) continue;
          bool still = src.unchanged(p);
          for (int c = 0; c < 12; ++c) still = still && cur[c][p] == prev[c][p];
          if (still) {
            T d[6];
            for (int c = 0; c < 6; ++c) d[c] = acc[c][p] - acc0[c][p];
            finish_lane(m, L, p, T(N - 1 - i), d, T(i), terms);
            L.done[p] = true;
          }
          all = all && L.done[p];
        }
        if (all) return i + 1 - i0;
      }
    }
  }
  if (i1 == N) {
    const T zero[6] = {};
    for (int p = 0; p < B; ++p)
      if (!L.done[p]) {
        finish_lane(m, L, p, T(0), zero, T(N), terms);
        L.done[p] = true;
      }
  }
  return i1 - i0;
}

// A whole rollout of B particles from the start: terms[t*B + p].
template <class T, int B, bool Record, class Source, bool Circles = false, bool StopEarly = true>
void rollout_block(const ModelParams<T>& m, Source& src, T* __restrict terms,
                   const Recorder<T>& rec) {
  Lanes<T, B> L;
  start_lanes(m, L);
  advance<T, B, Record, Source, Circles, StopEarly>(m, src, L, 0, m.N, terms, rec);
}

}  // namespace agplan::detail
