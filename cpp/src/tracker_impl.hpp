// The tracker encoding's control source (docs/tracker.md): a closed-loop tracker that turns
// a particle's knots along the route into each step's controls, inside the rollout, so
// that every candidate is one rollout of the one model. Templated like the model kernel:
// double for the exact path, float (fast-math, per ISA) for the swarm.
//
// Every law is written branch-free over the B particles of a block (selects, no early
// exits) so that the loop vectorises; route and knot lookups are gathers.
#pragma once

#include "agplan/route.hpp"
#include "kernel_impl.hpp"

#include <vector>

namespace agplan::detail {

constexpr int kMaxKnots = 64;

// The route and the tracker's constants in the kernel's scalar type and frame.
template <class T>
struct TrackerParams {
  int K = 0, M = 0;              // knots per channel, route samples
  T ds = 1, inv_ds = 1, length = 0, knot_scale = 0, knot_spacing = 0;
  const T *px = nullptr, *py = nullptr, *tx = nullptr, *ty = nullptr, *vlim = nullptr;
  const T *w2 = nullptr, *ground = nullptr;  // widths interleaved: [2k] left, [2k+1] right
  const T *qx = nullptr, *qy = nullptr, *qtx = nullptr, *qty = nullptr, *qratio = nullptr;
  const T *qw2 = nullptr;
  T ugv_acc = 0, uav_acc = 0;              // commanded acceleration bounds (m/s^2)
  T stop_brake = 0, uav_stop_brake = 0;
  T tan_steer = 0, lat_hard = 0, steer_rate = 0, steer_hard = 0;
  T yaw_rate = 0, tan_bank = 0, pitch_rate = 0, pitch_hard = 0, sin_pitch_hard = 0;
  T ugv_v_cmd = 0, uav_v_cmd = 0;
  T speed_gain = 1, uav_gain = 0.5, yaw_gain = 2, climb_gain = 0.8;
  T lead_max = 40, offset_max = 0.9, lost_clearance = 1;
};

// Owns the route arrays converted to T and moved into the kernel's frame.
template <class T>
struct TrackerData {
  std::vector<T> px, py, tx, ty, vlim, w2, ground, qx, qy, qtx, qty, qratio, qw2;
  TrackerParams<T> params;
};

template <class T>
TrackerData<T> make_tracker(const Route& r, const TrackerConfig& c, const Scenario& sc,
                            const ModelParams<T>& m) {
  TrackerData<T> d;
  auto cv = [](const std::vector<double>& v, double shift) {
    std::vector<T> o(v.size());
    for (std::size_t k = 0; k < v.size(); ++k) o[k] = T(v[k] - shift);
    return o;
  };
  d.px = cv(r.x, m.shift_x); d.py = cv(r.y, m.shift_y);
  d.tx = cv(r.tx, 0); d.ty = cv(r.ty, 0); d.vlim = cv(r.v_limit, 0);
  auto interleave = [](const std::vector<double>& a, const std::vector<double>& b) {
    std::vector<T> o(2 * a.size());
    for (std::size_t k = 0; k < a.size(); ++k) o[2 * k] = T(a[k]), o[2 * k + 1] = T(b[k]);
    return o;
  };
  d.w2 = interleave(r.width_left, r.width_right); d.ground = cv(r.ground, 0);
  d.qx = cv(r.uav_x, m.shift_x); d.qy = cv(r.uav_y, m.shift_y);
  d.qtx = cv(r.uav_tx, 0); d.qty = cv(r.uav_ty, 0); d.qratio = cv(r.uav_ratio, 0);
  d.qw2 = interleave(r.uav_width_left, r.uav_width_right);
  TrackerParams<T>& p = d.params;
  const Limits& L = sc.limits;
  p.K = c.knots; p.M = int(r.size());
  p.ds = T(r.ds); p.inv_ds = T(1.0 / r.ds); p.length = T(r.length());
  p.knot_scale = T(double(c.knots - 1) / r.length());
  p.knot_spacing = T(r.length() / double(c.knots - 1));
  p.px = d.px.data(); p.py = d.py.data(); p.tx = d.tx.data(); p.ty = d.ty.data();
  p.vlim = d.vlim.data(); p.w2 = d.w2.data(); p.ground = d.ground.data();
  p.qx = d.qx.data(); p.qy = d.qy.data(); p.qtx = d.qtx.data(); p.qty = d.qty.data();
  p.qratio = d.qratio.data(); p.qw2 = d.qw2.data();
  p.ugv_acc = T(c.accel_fraction * L.ugv_a_max);
  p.uav_acc = T(c.accel_fraction * L.uav_a_max);
  p.stop_brake = T(c.stop_brake); p.uav_stop_brake = T(c.uav_stop_brake);
  p.steer_hard = T(0.97 * L.ugv_steer_max);
  p.tan_steer = T(std::tan(0.97 * L.ugv_steer_max));
  p.lat_hard = T(std::isinf(L.ugv_lat_acc_max) ? 1e6 : c.lat_fraction * L.ugv_lat_acc_max);
  p.steer_rate = T(0.97 * L.ugv_steer_rate_max);
  p.yaw_rate = T(0.97 * L.uav_yaw_rate_max);
  p.tan_bank = T(std::isinf(L.uav_bank_max) ? 1e6
                 : std::tan(std::min(c.bank_fraction * L.uav_bank_max, 1.5)));
  p.pitch_rate = T(0.97 * L.uav_pitch_rate_max);
  p.pitch_hard = T(0.95 * L.uav_pitch_max);
  p.sin_pitch_hard = T(std::sin(0.95 * L.uav_pitch_max));
  p.ugv_v_cmd = T(0.99 * L.ugv_v_max);
  p.uav_v_cmd = T(0.98 * L.uav_v_max);
  p.speed_gain = T(c.speed_gain); p.uav_gain = T(c.uav_gain);
  p.yaw_gain = T(c.yaw_gain); p.climb_gain = T(c.climb_gain);
  p.lead_max = T(c.lead_max); p.offset_max = T(c.offset_max);
  // Never above half the clearance limit: a plan that keeps its clearance is never lost.
  p.lost_clearance = T(std::min(c.lost_clearance, 0.5 * L.ugv_clearance_m));
  return d;
}

template <class T>
inline T k_atan2(T y, T x) {
  const T ax = vabs(x), ay = vabs(y);
  const T mx = vmax(ax, ay), mn = vmin(ax, ay);
  T a = k_atan(mn / vmax(mx, T(1e-30)));
  a = ay > ax ? T(1.57079632679489662) - a : a;
  a = x < T(0) ? T(3.14159265358979324) - a : a;
  return y < T(0) ? -a : a;
}
template <class T> inline T vclamp(T x, T lo, T hi) { return vmin(vmax(x, lo), hi); }
// The highest speed from which d metres can be covered by Euler hops whose speed drops by
// at most b*dt per step down to rest: the discrete counterpart of sqrt(2 b d), whose last
// hop would otherwise be too fast to stop from in one step.
template <class T> inline T stop_speed(T d, T b, T dt) {
  const T bdt = b * dt;
  return bdt * (k_sqrt(T(0.25) + T(2) * vmax(d, T(0)) / (bdt * dt)) - T(0.5));
}
template <class T> inline T smoothstep(T t) {
  t = vclamp(t, T(0), T(1));
  return t * t * (T(3) - T(2) * t);
}

// Knots of B particles: knot(c, j, p) = K_[(c*K + j)*stride + p] (a swarm block when
// stride = B, one particle's K x 5 knots when B = 1).
template <class T, int B>
class TrackerControls {
 public:
  TrackerControls(const ModelParams<T>& m, const TrackerParams<T>& tp, const T* knots,
                  std::size_t stride)
      : m_(m), t_(tp), knots_(knots), stride_(stride) {
    for (int p = 0; p < B; ++p) {
      s_[p] = 0; phase_g_[p] = 0; phase_u_[p] = 0;
    }
  }
  TrackerControls(const TrackerControls&) = delete;
  TrackerControls& operator=(const TrackerControls&) = delete;

  static constexpr std::size_t stride() { return B; }

  // The tracker's own state (progress and phases) before a step, and whether a lane's
  // came out of it unchanged: with an unchanged vehicle state, the lane then repeats.
  void snapshot() {
    for (int p = 0; p < B; ++p) s0_[p] = s_[p], pg0_[p] = phase_g_[p], pu0_[p] = phase_u_[p];
  }
  bool unchanged(int p) const {
    return s_[p] == s0_[p] && phase_g_[p] == pg0_[p] && phase_u_[p] == pu0_[p];
  }
  // The tracker's own state of a lane, for a rollout stopped and resumed elsewhere:
  // c = 0 progress along the route, 1 the UGV's phase, 2 the UAV's.
  static constexpr int kStateDim = 3;
  T* state(int c) { return c == 0 ? s_ : c == 1 ? phase_g_ : phase_u_; }

  // The final approach's laws (and the lost road's) are only evaluated (vectorised,
  // branch-free) for blocks where some particle needs them; elsewhere they are compiled
  // out, which gives the same laws (up to float rounding under -ffast-math) for the lanes
  // that do not need them.
  template <class State>
  __attribute__((always_inline)) inline const T* step(int /*i*/, const State& st) {
    bool near = false;
    for (int p = 0; p < B; ++p) near = near | needs_final(t_, s_[p], phase_g_[p], st.gedt[p]);
    return near ? run<true>(st) : run<false>(st);
  }

  // Whether a lane at progress s, UGV phase `phase` and clearance `edt` needs the final
  // laws on its next step: near its goal (> 25 m plus a step at top speed to go), on its
  // final approach, or lost (including a lane that has just lost its road).
  static bool needs_final(const TrackerParams<T>& t, T s, T phase, T edt) {
    return (phase != T(0)) | (s > t.length - T(45)) | (edt < t.lost_clearance);
  }

 private:
  // Inlined into the rollout: called out of line, the block's state escapes and the
  // rollout loop around it runs several times slower.
  template <bool Final, class State>
  __attribute__((always_inline)) inline const T* run(const State& st) {
    const TrackerParams<T>& t = t_;
    const T dt = m_.dt, inv_dt = m_.inv_dt, inv_L = m_.inv_wheelbase, Lw = T(1) / inv_L;
    const T gval = T(kGravity);
    const T gg0 = m_.goal_ugv[0], gg1 = m_.goal_ugv[1];
    const T gu0 = m_.goal_uav[0], gu1 = m_.goal_uav[1], gu2 = m_.goal_uav[2];
    const int K = t.K, Mmax = t.M - 1, Kmax = t.K - 2;
    const T ds = t.ds, inv_ds = t.inv_ds, length = t.length, kscale = t.knot_scale;
    const T a_g = t.ugv_acc, a_u = t.uav_acc, stop_b = t.stop_brake, stop_u = t.uav_stop_brake;
    T* __restrict out = buf_;
    T* __restrict sarr = s_;
    T* __restrict phg = phase_g_;
    T* __restrict phu = phase_u_;
    const T* __restrict kn = knots_;
    const int ks = int(stride_);
    // Every parameter as a local: loads through `t` are not provably invariant to GCC.
    const T t_climb_gain = t.climb_gain;
    const T* __restrict t_ground = t.ground;
    const T t_lat_hard = t.lat_hard;
    const T t_lead_max = t.lead_max;
    const T t_offset_max = t.offset_max;
    const T t_lost_clearance = t.lost_clearance;
    const T t_pitch_hard = t.pitch_hard;
    const T t_pitch_rate = t.pitch_rate;
    const T* __restrict t_px = t.px;
    const T* __restrict t_py = t.py;
    const T* __restrict t_qratio = t.qratio;
    const T* __restrict t_qtx = t.qtx;
    const T* __restrict t_qty = t.qty;
    const T* __restrict t_qw2 = t.qw2;
    const T* __restrict t_qx = t.qx;
    const T* __restrict t_qy = t.qy;
    const T t_sin_pitch_hard = t.sin_pitch_hard;
    const T t_speed_gain = t.speed_gain;
    const T t_steer_rate = t.steer_rate;
    const T t_tan_bank = t.tan_bank;
    const T t_tan_steer = t.tan_steer;
    const T* __restrict t_tx = t.tx;
    const T* __restrict t_ty = t.ty;
    const T t_uav_gain = t.uav_gain;
    const T t_uav_v_cmd = t.uav_v_cmd;
    const T t_ugv_v_cmd = t.ugv_v_cmd;
    const T* __restrict t_vlim = t.vlim;
    const T* __restrict t_w2 = t.w2;
    const T t_yaw_gain = t.yaw_gain;
    const T t_yaw_rate = t.yaw_rate;
#pragma GCC ivdep
    for (int p = 0; p < B; ++p) {
      // ------------------------------------------------------------------ UGV
      const T gx = st.gx[p], gy = st.gy[p], gv = st.gv[p], gh = st.gh[p], gs = st.gs[p];
      T sh, ch;
      k_sincos(gh, sh, ch);
      const T ts = k_tan(gs);
      // Position and heading of state i+1, which this step's kinematics already fix.
      const T x1 = gx + gv * ch * dt, y1 = gy + gv * sh * dt;
      const T h1 = gh + gv * ts * inv_L * dt;
      T sh1, ch1;
      k_sincos(h1, sh1, ch1);
      // Progress: projection on the tangent line of the nearest route sample.
      const T guess = vclamp(sarr[p] + gv * dt, T(0), length);
      const int k0 = vmax(vmin(static_cast<int>(guess * inv_ds + T(0.5)), Mmax), 0);
      const T s1 = vclamp(T(k0) * ds + (x1 - t_px[k0]) * t_tx[k0] + (y1 - t_py[k0]) * t_ty[k0],
                          T(0), length);
      sarr[p] = s1;
      const T rem = length - s1;
      const T egx = gg0 - x1, egy = gg1 - y1;
      const T dist_g = k_sqrt(egx * egx + egy * egy);
      const T end_taper = vclamp(rem * T(1.0 / 40.0), T(0), T(1));
      // Knot interpolation at s1.
      const T ku = s1 * kscale;
      const int kj = vmax(vmin(static_cast<int>(ku), Kmax), 0);
      const T kt = ku - T(kj);
      const T v_scale = kn[(kUgvSpeed * K + kj) * ks + p] * (T(1) - kt) +
                        kn[(kUgvSpeed * K + kj + 1) * ks + p] * kt;
      // Speed: the knots scale the route's limit (above 1 where a wide line allows it);
      // a braked stop at the goal.
      const T rem_g = vmax(rem, dist_g);
      T vt = vmin(v_scale * t_vlim[k0], stop_speed(rem_g, stop_b, dt));
      vt = vmin(vt, t_ugv_v_cmd);
      const T dv = vt - gv;
      T ag = dv < T(0) ? dv * inv_dt : dv * t_speed_gain;
      ag = vclamp(ag, -a_g, a_g);
      const T v1 = gv + ag * dt;
      // Steering: pure pursuit of the offset line, Ld ahead.
      const T Ld = vclamp(T(4) + T(0.45) * v1, T(4), T(16));
      const T sL = vmin(s1 + Ld, length);
      // Route samples are 1 m apart: the tangent line of the nearest one is as good as an
      // interpolation and needs fewer lookups (gathers are most of the tracker's cost).
      const int kL = vmax(vmin(static_cast<int>(sL * inv_ds + T(0.5)), Mmax), 0);
      const T aL = sL - T(kL) * ds;
      const T cxL = t_px[kL] + aL * t_tx[kL];
      const T cyL = t_py[kL] + aL * t_ty[kL];
      // The offset knot at the vehicle's own progress (the knots are tens of metres apart).
      const T offL = vclamp(kn[(kUgvOffset * K + kj) * ks + p] * (T(1) - kt) +
                                kn[(kUgvOffset * K + kj + 1) * ks + p] * kt,
                            -t_offset_max, t_offset_max) *
                     vclamp((length - sL) * T(1.0 / 40.0), T(0), T(1));
      const T dL = offL * t_w2[2 * kL + (offL > T(0) ? 0 : 1)];
      const T nLx = -t_ty[kL], nLy = t_tx[kL];
      const bool to_goal = (dist_g < Ld) | (s1 + Ld >= length);
      const T tgx = to_goal ? gg0 : cxL + dL * nLx;
      const T tgy = to_goal ? gg1 : cyL + dL * nLy;
      const T dx = tgx - x1, dy = tgy - y1;
      const T ld2 = dx * dx + dy * dy;
      T tan_des = T(2) * Lw * (ch1 * dy - sh1 * dx) / vmax(ld2, T(1e-4));
      tan_des = ld2 < T(0.04) ? T(0) : tan_des;
      const T tmax = vmin(t_tan_steer, t_lat_hard * Lw / vmax(v1 * v1, T(1e-6)));
      const T steer_des = k_atan(vclamp(tan_des, -tmax, tmax));
      T om = vclamp((steer_des - gs) * inv_dt, -t_steer_rate, t_steer_rate);

      // Final approach, exact. Once the heading of state i+2 can be put on the bearing
      // from its position to the goal with a steering that can be zeroed in the next step,
      // the UGV is aligned: from then on it drives a straight line onto the goal, its speed
      // chosen so that the last hop ends on it (d / dt), and stops.
      // Phases of the UGV: 0 cruise, 1 aligned on its final line (this step), 2 on it,
      // 3 lost. Without Final every lane is cruising, far from its goal and on its road.
      T ph = T(0);
      bool failed = false;
      if constexpr (Final) {
        ph = phg[p];
        // Lost: the UGV's clearance (of state i, from the model) is below lost_clearance,
        // it has run off its road. Both vehicles then brake to a stop and hold: such a plan
        // is infeasible anyway, and a rollout at rest costs nothing more to finish.
        const bool lost = st.gedt[p] < t_lost_clearance;
        failed = (ph == T(3)) | ((ph == T(0)) & lost);
        const T p2x = x1 + v1 * ch1 * dt, p2y = y1 + v1 * sh1 * dt;
        const T bx = gg0 - p2x, by = gg1 - p2y;
        const T b_along = ch1 * bx + sh1 * by;
        const T b_err = k_atan2(ch1 * by - sh1 * bx, b_along);
        const T tanA = b_err * Lw / vmax(v1 * dt, T(1e-6));
        const T phiA = k_atan(tanA);
        const T zero_step = t_steer_rate * dt;
        const bool align = !failed & (ph == T(0)) & (rem_g < T(25)) & (b_along > T(0)) & (v1 > T(0.05)) &
                           (vabs(phiA - gs) <= zero_step) & (vabs(phiA) <= zero_step) &
                           (v1 * v1 * vabs(tanA) * inv_L <= t_lat_hard);
        om = align ? (phiA - gs) * inv_dt : om;
        om = ph >= T(1) ? -gs * inv_dt : om;
        // Along the heading, not the distance: a rounding error past the goal must not be
        // driven to (that doubles it every step).
        const T d_line = vmax(T(0), egx * ch1 + egy * sh1);
        const T v_line = vmin(stop_speed(d_line, stop_b, dt), d_line * inv_dt);
        ag = ph >= T(1) ? vclamp((v_line - gv) * inv_dt, -a_g, a_g) : ag;
        ag = failed ? vclamp(-gv * inv_dt, -a_g, a_g) : ag;
        om = failed ? vclamp(-gs * inv_dt, -t_steer_rate, t_steer_rate) : om;
        phg[p] = failed ? T(3) : (align ? T(1) : (ph >= T(1) ? T(2) : ph));
      }

      // ------------------------------------------------------------------ UAV
      const T ux = st.ux[p], uy = st.uy[p], uz = st.uz[p], uv = st.uv[p];
      const T pitch = st.upitch[p], yaw = st.uyaw[p];
      T sp, cp, sy, cy;
      k_sincos(pitch, sp, cp);
      k_sincos(yaw, sy, cy);
      const T ux1 = ux + uv * cp * cy * dt, uy1 = uy + uv * cp * sy * dt, uz1 = uz + uv * sp * dt;
      // Target: the corridor point `lead` ahead of the UGV's progress, offset sideways.
      const T lead = vclamp(kn[(kUavLead * K + kj) * ks + p] * (T(1) - kt) +
                                kn[(kUavLead * K + kj + 1) * ks + p] * kt,
                            -t_lead_max, t_lead_max) * end_taper;
      const T st_ = vclamp(s1 + lead, T(0), length);
      const int kq = vmax(vmin(static_cast<int>(st_ * inv_ds + T(0.5)), Mmax), 0);
      const T aq = st_ - T(kq) * ds;
      const T qtx = t_qtx[kq], qty = t_qty[kq];
      const T cqx = t_qx[kq] + aq * qtx, cqy = t_qy[kq] + aq * qty;
      const T uoff = vclamp(kn[(kUavOffset * K + kj) * ks + p] * (T(1) - kt) +
                                kn[(kUavOffset * K + kj + 1) * ks + p] * kt,
                            -t_offset_max, t_offset_max) * end_taper;
      const T e = uoff * t_qw2[2 * kq + (uoff > T(0) ? 0 : 1)];
      const T tqx = cqx - e * qty, tqy = cqy + e * qtx;
      const T ff = v1 * t_qratio[kq];
      T vdx = ff * qtx + t_uav_gain * (tqx - ux1);
      T vdy = ff * qty + t_uav_gain * (tqy - uy1);
      const T eux = gu0 - ux1, euy = gu1 - uy1, euz = gu2 - uz1;
      const T dxy2 = eux * eux + euy * euy;
      const T dist_u = k_sqrt(dxy2 + euz * euz);
      // Once the UGV is on its final line the UAV heads for its own goal.
      const bool parked = (ph >= T(1)) & !failed;
      vdx = parked ? t_uav_gain * eux : vdx;
      vdy = parked ? t_uav_gain * euy : vdy;
      T vh = k_sqrt(vdx * vdx + vdy * vdy);
      vh = parked ? t_uav_gain * dist_u : vh;
      vh = vmin(vh, stop_speed(dist_u, stop_u, dt));
      // Heading error to the desired velocity, as an angle in (-pi, pi].
      const T herr = k_atan2(cy * vdy - sy * vdx, cy * vdx + sy * vdy);
      const T rbank = t_tan_bank * gval / vmax(uv * cp, T(1e-6));
      const T rmax = vmin(t_yaw_rate, rbank);
      T r = vclamp(t_yaw_gain * herr, -rmax, rmax);
      // Height: the knot over the ground under the UGV, blended into the goal's height.
      const T hk = kn[(kUavHeight * K + kj) * ks + p] * (T(1) - kt) +
                   kn[(kUavHeight * K + kj + 1) * ks + p] * kt;
      // The goal's height is reached well before the goal: the last hop can only climb as
      // steeply as the pitch bound allows.
      const T wend = smoothstep((s1 - (length - T(160))) * T(1.0 / 100.0));
      const T zt = (t_ground[k0] + hk) * (T(1) - wend) + gu2 * wend;
      const T cos_err = vmax(T(0), cy * vdx + sy * vdy) / vmax(vh, T(1e-6));
      T v_cmd = vmin(vh * cos_err, t_uav_v_cmd);
      const T climb = vclamp(t_climb_gain * (zt - uz1), T(-4), T(4));
      const T sin_cruise = vclamp(climb / vmax(vmax(v_cmd, uv), T(1)), -t_sin_pitch_hard,
                                  t_sin_pitch_hard);
      const T pitch_cruise = k_atan(sin_cruise / k_sqrt(T(1) - sin_cruise * sin_cruise));
      // Parked: fly straight at the goal in 3-D.
      T pitch_des = pitch_cruise;
      T pitch_f = T(0);
      if constexpr (Final) {
        pitch_f = k_atan2(euz, k_sqrt(dxy2));
        pitch_des = parked ? vclamp(pitch_f, -t_pitch_hard, t_pitch_hard) : pitch_cruise;
      }
      T q = vclamp((pitch_des - pitch) * inv_dt, -t_pitch_rate, t_pitch_rate);
      const T cp1 = vmax(T(0.5), T(1) - T(0.5) * (pitch + q * dt) * (pitch + q * dt));
      v_cmd = vmin(v_cmd / cp1, t_uav_v_cmd);
      const T du = v_cmd - uv;
      T au = du < T(0) ? du * inv_dt : du * t_speed_gain;
      au = vclamp(au, -a_u, a_u);

      // Final approach, exact, as the UGV's: once the UGV is on its final line and the
      // UAV can point state i+1 at its goal within its rate and bank bounds, it flies a
      // straight line onto the goal and stops.
      if constexpr (Final) {
        const T pu = phu[p];
        const T e_along = cy * eux + sy * euy;
        const T dyaw = k_atan2(cy * euy - sy * eux, e_along);
        const T r_f = dyaw * inv_dt;
        const bool ufin = (pu == T(0)) & parked & (dist_u < T(30)) & (e_along > T(0)) &
                          (vabs(r_f) <= t_yaw_rate) & (vabs(uv * r_f * cp) <= t_tan_bank * gval) &
                          (vabs(pitch_f - pitch) <= t_pitch_rate * dt) &
                          (vabs(pitch_f) <= t_pitch_hard);
        // Along the direction state i+1 will have: pitch_f and dyaw at alignment, the
        // current one on the line.
        const T du_line = vmax(T(0), ufin ? dist_u : (e_along * cp + euz * sp));
        const T vu_line = vmin(stop_speed(du_line, stop_u, dt), du_line * inv_dt);
        const bool on_line = ufin | (pu >= T(1));
        au = on_line ? vclamp((vu_line - uv) * inv_dt, -a_u, a_u) : au;
        q = ufin ? (pitch_f - pitch) * inv_dt : q;
        r = ufin ? r_f : r;
        q = pu >= T(1) ? T(0) : q;
        r = pu >= T(1) ? T(0) : r;
        phu[p] = on_line ? T(1) : pu;
        // The UGV lost its road: stop, level off and hold.
        au = failed ? vclamp(-uv * inv_dt, -a_u, a_u) : au;
        q = failed ? vclamp(-pitch * inv_dt, -t_pitch_rate, t_pitch_rate) : q;
        r = failed ? T(0) : r;
      }

      out[0 * B + p] = au;
      out[1 * B + p] = q;
      out[2 * B + p] = r;
      out[3 * B + p] = ag;
      out[4 * B + p] = om;
    }
    return buf_;
  }

  const ModelParams<T>& m_;
  const TrackerParams<T>& t_;
  const T* knots_;
  std::size_t stride_;
  alignas(64) T s_[B];
  alignas(64) T phase_g_[B];
  alignas(64) T phase_u_[B];
  alignas(64) T s0_[B], pg0_[B], pu0_[B];
  alignas(64) T buf_[kControlDim * B];
};

}  // namespace agplan::detail
