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

// ----------------------------------------------------------------------------- the laws
// Each law below is one lane's, on scalars; TrackerControls::run calls them inside its
// loop over the lanes of a block. They are forced inline (AGPLAN_KINLINE) like the
// model's helpers: a call left in the loop keeps the whole loop scalar. Under the float
// kernel's -ffast-math the statements' order decides how products and sums are
// re-associated, so the laws keep the order in which they were first written (one body):
// reordering them moves every swarm result in its last bits.

// The phases of a lane, kept as T in the tracker's state (TrackerControls::state) so that
// the laws stay selects.
enum class UgvPhase {
  cruise = 0,   // on its road, by pure pursuit
  aligned = 1,  // put on its final straight line onto the goal, this step
  on_line = 2,  // driving that line, to a stop on the goal
  lost = 3,     // off its road: both vehicles stop and hold
};
enum class UavPhase {
  cruise = 0,   // following the corridor at the UGV's progress
  on_line = 1,  // flying its final straight line onto the goal
};
template <class T, class Phase>
constexpr T phase_value(Phase p) { return T(static_cast<int>(p)); }

// The laws' fixed shape constants. The tuned gains and bounds (speed, position, heading
// and height loops, braking, the fractions of the limits) are TrackerConfig's, carried in
// TrackerParams.
struct TrackerLawConstants {
  double lookahead_min = 4.0;          // m, UGV pure pursuit's look-ahead at rest
  double lookahead_per_speed = 0.45;   // s, its growth with speed
  double lookahead_max = 16.0;         // m
  double on_target_sq = 0.04;          // m^2: this near its pursuit point the UGV steers straight
  double end_taper = 40.0;             // m: offsets and the UAV's lead fade out over the last stretch
  double align_within = 25.0;          // m to go: the UGV may align on its final line
  double align_min_speed = 0.05;       // m/s
  double final_window = 45.0;          // m to go: align_within plus a step at top speed
  double uav_align_within = 30.0;      // m: the UAV may align on its final line
  double climb_max = 4.0;              // m/s, the height loop's bound
  double height_blend_from = 160.0;    // m to go: the UAV's height starts blending into the goal's
  double height_blend_over = 100.0;    // m of road over which it does
};
inline constexpr TrackerLawConstants kTrackerLaw{};

// What the laws of a step read, as locals of the step: loads through the tracker's
// members are not provably invariant to GCC, and the loop would reload them.
template <class T>
struct StepParams {
  T dt, inv_dt, inv_L, Lw, g;
  T gg0, gg1, gu0, gu1, gu2;          // the UGV's and the UAV's goals
  int Mmax, Kmax;                      // last route sample, last knot interval
  T ds, inv_ds, length, kscale;
  T a_g, a_u, stop_b, stop_u;
  T climb_gain;
  const T* __restrict ground;
  T lat_hard, lead_max, offset_max, lost_clearance, pitch_hard, pitch_rate;
  const T* __restrict px;
  const T* __restrict py;
  const T* __restrict qratio;
  const T* __restrict qtx;
  const T* __restrict qty;
  const T* __restrict qw2;
  const T* __restrict qx;
  const T* __restrict qy;
  T sin_pitch_hard, speed_gain, steer_rate, tan_bank, tan_steer;
  const T* __restrict tx;
  const T* __restrict ty;
  T uav_gain, uav_v_cmd, ugv_v_cmd;
  const T* __restrict vlim;
  const T* __restrict w2;
  T yaw_gain, yaw_rate;
};

template <class T>
AGPLAN_KINLINE StepParams<T> step_params(const ModelParams<T>& m, const TrackerParams<T>& t) {
  StepParams<T> c;
  c.dt = m.dt, c.inv_dt = m.inv_dt, c.inv_L = m.inv_wheelbase, c.Lw = T(1) / c.inv_L;
  c.g = T(kGravity);
  c.gg0 = m.goal_ugv[0], c.gg1 = m.goal_ugv[1];
  c.gu0 = m.goal_uav[0], c.gu1 = m.goal_uav[1], c.gu2 = m.goal_uav[2];
  c.Mmax = t.M - 1, c.Kmax = t.K - 2;
  c.ds = t.ds, c.inv_ds = t.inv_ds, c.length = t.length, c.kscale = t.knot_scale;
  c.a_g = t.ugv_acc, c.a_u = t.uav_acc, c.stop_b = t.stop_brake, c.stop_u = t.uav_stop_brake;
  c.climb_gain = t.climb_gain;
  c.ground = t.ground;
  c.lat_hard = t.lat_hard, c.lead_max = t.lead_max, c.offset_max = t.offset_max;
  c.lost_clearance = t.lost_clearance, c.pitch_hard = t.pitch_hard, c.pitch_rate = t.pitch_rate;
  c.px = t.px, c.py = t.py, c.qratio = t.qratio, c.qtx = t.qtx, c.qty = t.qty, c.qw2 = t.qw2;
  c.qx = t.qx, c.qy = t.qy;
  c.sin_pitch_hard = t.sin_pitch_hard, c.speed_gain = t.speed_gain, c.steer_rate = t.steer_rate;
  c.tan_bank = t.tan_bank, c.tan_steer = t.tan_steer;
  c.tx = t.tx, c.ty = t.ty;
  c.uav_gain = t.uav_gain, c.uav_v_cmd = t.uav_v_cmd, c.ugv_v_cmd = t.ugv_v_cmd;
  c.vlim = t.vlim, c.w2 = t.w2;
  c.yaw_gain = t.yaw_gain, c.yaw_rate = t.yaw_rate;
  return c;
}

template <class T>
AGPLAN_KINLINE int nearest_sample(const StepParams<T>& c, T s) {
  return vmax(vmin(static_cast<int>(s * c.inv_ds + T(0.5)), c.Mmax), 0);
}

// One lane's knots, linearly interpolated at its progress s1 (the knots are tens of metres
// apart).
template <class T>
struct KnotsAt {
  const T* __restrict kn;
  int K, ks, p, kj;
  T kt;
  AGPLAN_KINLINE T operator()(int channel) const {
    return kn[(channel * K + kj) * ks + p] * (T(1) - kt) + kn[(channel * K + kj + 1) * ks + p] * kt;
  }
};

template <class T>
AGPLAN_KINLINE KnotsAt<T> knots_at(const StepParams<T>& c, const T* __restrict kn, int K, int ks,
                                   int p, T s1) {
  const T ku = s1 * c.kscale;
  const int kj = vmax(vmin(static_cast<int>(ku), c.Kmax), 0);
  return {kn, K, ks, p, kj, ku - T(kj)};
}

// The UGV's state i+1, which this step's kinematics already fix, and where it is.
template <class T>
struct UgvAhead {
  T x1, y1, sh1, ch1;  // position, sine and cosine of the heading
  T s1;                // progress along the route
  int k0;              // the route sample nearest to it
  T rem;               // route to go
  T egx, egy, dist_g;  // to the goal
  T taper;             // 1, fading to 0 over the route's last end_taper metres
};

template <class T>
AGPLAN_KINLINE UgvAhead<T> ugv_ahead(const StepParams<T>& c, T gx, T gy, T gv, T gh, T gs) {
  UgvAhead<T> a;
  T sh, ch;
  k_sincos(gh, sh, ch);
  const T ts = k_tan(gs);
  a.x1 = gx + gv * ch * c.dt;
  a.y1 = gy + gv * sh * c.dt;
  const T h1 = gh + gv * ts * c.inv_L * c.dt;
  k_sincos(h1, a.sh1, a.ch1);
  return a;
}

// Where state i+1 is: its progress (the projection on the tangent line of the route
// sample nearest to where the last progress and the speed put it) and its way to go.
template <class T>
AGPLAN_KINLINE void ugv_progress(const StepParams<T>& c, UgvAhead<T>& a, T s_prev, T gv) {
  const T guess = vclamp(s_prev + gv * c.dt, T(0), c.length);
  const int k0 = nearest_sample(c, guess);
  a.k0 = k0;
  a.s1 = vclamp(T(k0) * c.ds + (a.x1 - c.px[k0]) * c.tx[k0] + (a.y1 - c.py[k0]) * c.ty[k0],
                T(0), c.length);
  a.rem = c.length - a.s1;
  a.egx = c.gg0 - a.x1;
  a.egy = c.gg1 - a.y1;
  a.dist_g = k_sqrt(a.egx * a.egx + a.egy * a.egy);
  a.taper = vclamp(a.rem * T(1.0 / kTrackerLaw.end_taper), T(0), T(1));
}

// The UGV's acceleration, its speed at state i+1, and the distance to go it brakes for.
template <class T>
struct UgvSpeed {
  T ag, v1, rem_g;
};

// UGV speed: the speed knot scales the route's limit (above 1 where a wide line allows
// it), with a braked stop at the goal.
template <class T>
AGPLAN_KINLINE UgvSpeed<T> ugv_speed_law(const StepParams<T>& c, const UgvAhead<T>& a,
                                         T v_scale, T gv) {
  UgvSpeed<T> v;
  v.rem_g = vmax(a.rem, a.dist_g);
  T vt = vmin(v_scale * c.vlim[a.k0], stop_speed(v.rem_g, c.stop_b, c.dt));
  vt = vmin(vt, c.ugv_v_cmd);
  const T dv = vt - gv;
  T ag = dv < T(0) ? dv * c.inv_dt : dv * c.speed_gain;
  v.ag = vclamp(ag, -c.a_g, c.a_g);
  v.v1 = gv + v.ag * c.dt;
  return v;
}

// UGV steering: pure pursuit of the line offset from the centreline by the offset knot,
// Ld ahead (the goal itself once it is nearer); the steering rate that turns to it.
template <class T>
AGPLAN_KINLINE T ugv_pursuit_law(const StepParams<T>& c, const UgvAhead<T>& a,
                                 const KnotsAt<T>& knot, T v1, T gs) {
  const TrackerLawConstants& k = kTrackerLaw;
  const T Ld = vclamp(T(k.lookahead_min) + T(k.lookahead_per_speed) * v1, T(k.lookahead_min),
                      T(k.lookahead_max));
  const T sL = vmin(a.s1 + Ld, c.length);
  // Route samples are 1 m apart: the tangent line of the nearest one is as good as an
  // interpolation and needs fewer lookups (gathers are most of the tracker's cost).
  const int kL = nearest_sample(c, sL);
  const T aL = sL - T(kL) * c.ds;
  const T cxL = c.px[kL] + aL * c.tx[kL];
  const T cyL = c.py[kL] + aL * c.ty[kL];
  // The offset knot at the vehicle's own progress.
  const T offL = vclamp(knot(kUgvOffset), -c.offset_max, c.offset_max) *
                 vclamp((c.length - sL) * T(1.0 / k.end_taper), T(0), T(1));
  const T dL = offL * c.w2[2 * kL + (offL > T(0) ? 0 : 1)];
  const T nLx = -c.ty[kL], nLy = c.tx[kL];
  const bool to_goal = (a.dist_g < Ld) | (a.s1 + Ld >= c.length);
  const T tgx = to_goal ? c.gg0 : cxL + dL * nLx;
  const T tgy = to_goal ? c.gg1 : cyL + dL * nLy;
  const T dx = tgx - a.x1, dy = tgy - a.y1;
  const T ld2 = dx * dx + dy * dy;
  T tan_des = T(2) * c.Lw * (a.ch1 * dy - a.sh1 * dx) / vmax(ld2, T(1e-4));
  tan_des = ld2 < T(k.on_target_sq) ? T(0) : tan_des;
  const T tmax = vmin(c.tan_steer, c.lat_hard * c.Lw / vmax(v1 * v1, T(1e-6)));
  const T steer_des = k_atan(vclamp(tan_des, -tmax, tmax));
  return vclamp((steer_des - gs) * c.inv_dt, -c.steer_rate, c.steer_rate);
}

// The UGV's controls and phase after its final-approach and lost-road laws (all T: a
// bool in it keeps the struct in memory and the loop scalar).
template <class T>
struct UgvFinal {
  T ag, om, phase;
};

// Whether the lane has failed: lost now (its clearance, of state i, from the model, is
// below lost_clearance: it has run off its road) or before.
template <class T>
AGPLAN_KINLINE bool ugv_failed(const StepParams<T>& c, T ph, T edt) {
  const bool lost = edt < c.lost_clearance;
  return (ph == phase_value<T>(UgvPhase::lost)) | ((ph == phase_value<T>(UgvPhase::cruise)) & lost);
}

// Final approach, exact. Once the heading of state i+2 can be put on the bearing from its
// position to the goal with a steering that can be zeroed in the next step, the UGV is
// aligned: from then on it drives a straight line onto the goal, its speed chosen so that
// the last hop ends on it (d / dt), and stops. Failed (ugv_failed): both vehicles brake
// to a stop and hold (such a plan is infeasible anyway, and a rollout at rest costs
// nothing more to finish).
template <class T>
AGPLAN_KINLINE UgvFinal<T> ugv_final_law(const StepParams<T>& c, const UgvAhead<T>& a,
                                         const UgvSpeed<T>& v, T ph, bool failed, T gv, T gs,
                                         T om) {
  const TrackerLawConstants& k = kTrackerLaw;
  const T cruise = phase_value<T>(UgvPhase::cruise), aligned = phase_value<T>(UgvPhase::aligned);
  const T dt = c.dt, inv_dt = c.inv_dt, a_g = c.a_g, v1 = v.v1;
  const T p2x = a.x1 + v1 * a.ch1 * dt, p2y = a.y1 + v1 * a.sh1 * dt;
  const T bx = c.gg0 - p2x, by = c.gg1 - p2y;
  const T b_along = a.ch1 * bx + a.sh1 * by;
  const T b_err = k_atan2(a.ch1 * by - a.sh1 * bx, b_along);
  const T tanA = b_err * c.Lw / vmax(v1 * dt, T(1e-6));
  const T phiA = k_atan(tanA);
  const T zero_step = c.steer_rate * dt;
  const bool align = !failed & (ph == cruise) & (v.rem_g < T(k.align_within)) &
                     (b_along > T(0)) & (v1 > T(k.align_min_speed)) &
                     (vabs(phiA - gs) <= zero_step) & (vabs(phiA) <= zero_step) &
                     (v1 * v1 * vabs(tanA) * c.inv_L <= c.lat_hard);
  om = align ? (phiA - gs) * inv_dt : om;
  om = ph >= aligned ? -gs * inv_dt : om;
  // Along the heading, not the distance: a rounding error past the goal must not be
  // driven to (that doubles it every step).
  const T d_line = vmax(T(0), a.egx * a.ch1 + a.egy * a.sh1);
  const T v_line = vmin(stop_speed(d_line, c.stop_b, dt), d_line * inv_dt);
  T ag = ph >= aligned ? vclamp((v_line - gv) * inv_dt, -a_g, a_g) : v.ag;
  ag = failed ? vclamp(-gv * inv_dt, -a_g, a_g) : ag;
  om = failed ? vclamp(-gs * inv_dt, -c.steer_rate, c.steer_rate) : om;
  const T next = failed ? phase_value<T>(UgvPhase::lost)
                        : (align ? aligned : (ph >= aligned ? phase_value<T>(UgvPhase::on_line) : ph));
  return {ag, om, next};
}

// The UAV's state i+1.
template <class T>
struct UavAhead {
  T sp, cp, sy, cy;  // sine and cosine of the pitch and the yaw of state i
  T ux1, uy1, uz1;
};

template <class T>
AGPLAN_KINLINE UavAhead<T> uav_ahead(const StepParams<T>& c, T ux, T uy, T uz, T uv, T pitch,
                                     T yaw) {
  UavAhead<T> u;
  k_sincos(pitch, u.sp, u.cp);
  k_sincos(yaw, u.sy, u.cy);
  u.ux1 = ux + uv * u.cp * u.cy * c.dt;
  u.uy1 = uy + uv * u.cp * u.sy * c.dt;
  u.uz1 = uz + uv * u.sp * c.dt;
  return u;
}

// The UAV's desired horizontal velocity.
template <class T>
struct UavVelocity {
  T vdx, vdy;
};

// UAV carrot: the corridor point `lead` ahead of the UGV's progress, offset sideways, with
// the UGV's speed carried over as feed-forward.
template <class T>
AGPLAN_KINLINE UavVelocity<T> uav_carrot_law(const StepParams<T>& c, const UavAhead<T>& u,
                                             const KnotsAt<T>& knot, T s1, T taper, T v1) {
  const T lead = vclamp(knot(kUavLead), -c.lead_max, c.lead_max) * taper;
  const T st = vclamp(s1 + lead, T(0), c.length);
  const int kq = nearest_sample(c, st);
  const T aq = st - T(kq) * c.ds;
  const T qtx = c.qtx[kq], qty = c.qty[kq];
  const T cqx = c.qx[kq] + aq * qtx, cqy = c.qy[kq] + aq * qty;
  const T uoff = vclamp(knot(kUavOffset), -c.offset_max, c.offset_max) * taper;
  const T e = uoff * c.qw2[2 * kq + (uoff > T(0) ? 0 : 1)];
  const T tqx = cqx - e * qty, tqy = cqy + e * qtx;
  const T ff = v1 * c.qratio[kq];
  return {ff * qtx + c.uav_gain * (tqx - u.ux1), ff * qty + c.uav_gain * (tqy - u.uy1)};
}

// The UAV's offset to its goal from state i+1.
template <class T>
struct UavGoal {
  T eux, euy, euz, dxy2, dist_u;
};

template <class T>
AGPLAN_KINLINE UavGoal<T> uav_goal(const StepParams<T>& c, const UavAhead<T>& u) {
  UavGoal<T> e;
  e.eux = c.gu0 - u.ux1, e.euy = c.gu1 - u.uy1, e.euz = c.gu2 - u.uz1;
  e.dxy2 = e.eux * e.eux + e.euy * e.euy;
  e.dist_u = k_sqrt(e.dxy2 + e.euz * e.euz);
  return e;
}

// UAV progress: the carrot's velocity, or once the UGV is on its final line (parked)
// straight for the UAV's own goal; its speed braked to a stop at the goal.
template <class T>
AGPLAN_KINLINE T uav_progress_law(const StepParams<T>& c, const UavGoal<T>& e,
                                  UavVelocity<T>& w, bool parked) {
  w.vdx = parked ? c.uav_gain * e.eux : w.vdx;
  w.vdy = parked ? c.uav_gain * e.euy : w.vdy;
  T vh = k_sqrt(w.vdx * w.vdx + w.vdy * w.vdy);
  vh = parked ? c.uav_gain * e.dist_u : vh;
  return vmin(vh, stop_speed(e.dist_u, c.stop_u, c.dt));
}

// UAV heading: the yaw rate that turns towards the desired velocity, within the yaw-rate
// and bank bounds.
template <class T>
AGPLAN_KINLINE T uav_heading_law(const StepParams<T>& c, const UavAhead<T>& u,
                                 const UavVelocity<T>& w, T uv) {
  // Heading error to the desired velocity, as an angle in (-pi, pi].
  const T herr = k_atan2(u.cy * w.vdy - u.sy * w.vdx, u.cy * w.vdx + u.sy * w.vdy);
  const T rbank = c.tan_bank * c.g / vmax(uv * u.cp, T(1e-6));
  const T rmax = vmin(c.yaw_rate, rbank);
  return vclamp(c.yaw_gain * herr, -rmax, rmax);
}

// UAV height target: the height knot over the ground under the UGV, blended into the
// goal's height well before the goal (the last hop can only climb as steeply as the pitch
// bound allows).
template <class T>
AGPLAN_KINLINE T uav_height_target(const StepParams<T>& c, const KnotsAt<T>& knot, T s1, int k0) {
  const TrackerLawConstants& k = kTrackerLaw;
  const T hk = knot(kUavHeight);
  const T wend = smoothstep((s1 - (c.length - T(k.height_blend_from))) *
                            T(1.0 / k.height_blend_over));
  return (c.ground[k0] + hk) * (T(1) - wend) + c.gu2 * wend;
}

// UAV cruise speed: the desired speed's component along the current heading.
template <class T>
AGPLAN_KINLINE T uav_cruise_speed(const StepParams<T>& c, const UavAhead<T>& u,
                                  const UavVelocity<T>& w, T vh) {
  const T cos_err = vmax(T(0), u.cy * w.vdx + u.sy * w.vdy) / vmax(vh, T(1e-6));
  return vmin(vh * cos_err, c.uav_v_cmd);
}

// The UAV's pitch rate, and the pitch of the straight line to its goal.
template <class T>
struct UavClimb {
  T q, pitch_f;
};

// UAV climb: the height loop's climb rate turned into a pitch, the pitch rate that turns
// to it; parked (Final), straight at the goal in 3-D.
template <bool Final, class T>
AGPLAN_KINLINE UavClimb<T> uav_climb_law(const StepParams<T>& c, const UavAhead<T>& u,
                                         const UavGoal<T>& e, T zt, T v_cmd, T uv, T pitch,
                                         bool parked) {
  const T cmax = T(kTrackerLaw.climb_max);
  const T climb = vclamp(c.climb_gain * (zt - u.uz1), -cmax, cmax);
  const T sin_cruise = vclamp(climb / vmax(vmax(v_cmd, uv), T(1)), -c.sin_pitch_hard,
                              c.sin_pitch_hard);
  const T pitch_cruise = k_atan(sin_cruise / k_sqrt(T(1) - sin_cruise * sin_cruise));
  T pitch_des = pitch_cruise;
  T pitch_f = T(0);
  if constexpr (Final) {
    pitch_f = k_atan2(e.euz, k_sqrt(e.dxy2));
    pitch_des = parked ? vclamp(pitch_f, -c.pitch_hard, c.pitch_hard) : pitch_cruise;
  }
  return {vclamp((pitch_des - pitch) * c.inv_dt, -c.pitch_rate, c.pitch_rate), pitch_f};
}

// UAV speed: the cruise speed over the cosine of the next pitch (the horizontal part is
// what keeps up), and the acceleration that drives to it.
template <class T>
AGPLAN_KINLINE T uav_speed_law(const StepParams<T>& c, T v_cmd, T uv, T pitch, T q) {
  const T cp1 = vmax(T(0.5), T(1) - T(0.5) * (pitch + q * c.dt) * (pitch + q * c.dt));
  v_cmd = vmin(v_cmd / cp1, c.uav_v_cmd);
  const T du = v_cmd - uv;
  const T au = du < T(0) ? du * c.inv_dt : du * c.speed_gain;
  return vclamp(au, -c.a_u, c.a_u);
}

// The UAV's controls and phase after its final-approach law.
template <class T>
struct UavFinal {
  T au, q, r, phase;
};

// Final approach, exact, as the UGV's: once the UGV is on its final line and the UAV can
// point state i+1 at its goal within its rate and bank bounds, it flies a straight line
// onto the goal and stops. The UGV lost its road (failed): stop, level off and hold.
template <class T>
AGPLAN_KINLINE UavFinal<T> uav_final_law(const StepParams<T>& c, const UavAhead<T>& u,
                                         const UavGoal<T>& e, T pu, T uv, T pitch, T pitch_f,
                                         bool parked, bool failed, T au, T q, T r) {
  const T dt = c.dt, inv_dt = c.inv_dt, a_u = c.a_u;
  const T on = phase_value<T>(UavPhase::on_line);
  const T e_along = u.cy * e.eux + u.sy * e.euy;
  const T dyaw = k_atan2(u.cy * e.euy - u.sy * e.eux, e_along);
  const T r_f = dyaw * inv_dt;
  const bool ufin = (pu == phase_value<T>(UavPhase::cruise)) & parked &
                    (e.dist_u < T(kTrackerLaw.uav_align_within)) & (e_along > T(0)) &
                    (vabs(r_f) <= c.yaw_rate) & (vabs(uv * r_f * u.cp) <= c.tan_bank * c.g) &
                    (vabs(pitch_f - pitch) <= c.pitch_rate * dt) & (vabs(pitch_f) <= c.pitch_hard);
  // Along the direction state i+1 will have: pitch_f and dyaw at alignment, the current
  // one on the line.
  const T du_line = vmax(T(0), ufin ? e.dist_u : (e_along * u.cp + e.euz * u.sp));
  const T vu_line = vmin(stop_speed(du_line, c.stop_u, dt), du_line * inv_dt);
  const bool on_line = ufin | (pu >= on);
  au = on_line ? vclamp((vu_line - uv) * inv_dt, -a_u, a_u) : au;
  q = ufin ? (pitch_f - pitch) * inv_dt : q;
  r = ufin ? r_f : r;
  q = pu >= on ? T(0) : q;
  r = pu >= on ? T(0) : r;
  const T next = on_line ? on : pu;
  au = failed ? vclamp(-uv * inv_dt, -a_u, a_u) : au;
  q = failed ? vclamp(-pitch * inv_dt, -c.pitch_rate, c.pitch_rate) : q;
  r = failed ? T(0) : r;
  return {au, q, r, next};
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
      s_[p] = 0;
      phase_g_[p] = phase_value<T>(UgvPhase::cruise);
      phase_u_[p] = phase_value<T>(UavPhase::cruise);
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
  // c = 0 progress along the route, 1 the UGV's phase (UgvPhase), 2 the UAV's (UavPhase).
  static constexpr int kStateDim = 3;
  T* state(int c) { return c == 0 ? s_ : c == 1 ? phase_g_ : phase_u_; }

  // The final approach's laws (and the lost road's) are only evaluated (vectorised,
  // branch-free) for blocks where some particle needs them; elsewhere they are compiled
  // out, which gives the same laws (up to float rounding under -ffast-math) for the lanes
  // that do not need them.
  template <class State>
  AGPLAN_KINLINE const T* step(int /*i*/, const State& st) {
    bool near = false;
    for (int p = 0; p < B; ++p) near = near | needs_final(t_, s_[p], phase_g_[p], st.gedt[p]);
    return near ? run<true>(st) : run<false>(st);
  }

  // Whether a lane at progress s, UGV phase `phase` and clearance `edt` needs the final
  // laws on its next step: near its goal (within final_window), on its final approach,
  // or lost (including a lane that has just lost its road).
  static bool needs_final(const TrackerParams<T>& t, T s, T phase, T edt) {
    return (phase != phase_value<T>(UgvPhase::cruise)) |
           (s > t.length - T(kTrackerLaw.final_window)) | (edt < t.lost_clearance);
  }

 private:
  // Inlined into the rollout: called out of line, the block's state escapes and the
  // rollout loop around it runs several times slower. Without Final every lane is
  // cruising, far from its goal and on its road.
  template <bool Final, class State>
  AGPLAN_KINLINE const T* run(const State& st) {
    const StepParams<T> c = step_params(m_, t_);
    T* __restrict out = buf_;
    T* __restrict sarr = s_;
    T* __restrict phg = phase_g_;
    T* __restrict phu = phase_u_;
    const T* __restrict kn = knots_;
    const int K = t_.K, ks = int(stride_);
#pragma GCC ivdep
    for (int p = 0; p < B; ++p) {
      // UGV
      const T gx = st.gx[p], gy = st.gy[p], gv = st.gv[p], gh = st.gh[p], gs = st.gs[p];
      UgvAhead<T> a = ugv_ahead(c, gx, gy, gv, gh, gs);
      ugv_progress(c, a, sarr[p], gv);
      sarr[p] = a.s1;
      const KnotsAt<T> knot = knots_at(c, kn, K, ks, p, a.s1);
      const UgvSpeed<T> v = ugv_speed_law(c, a, knot(kUgvSpeed), gv);
      T ag = v.ag;
      T om = ugv_pursuit_law(c, a, knot, v.v1, gs);
      T ph = phase_value<T>(UgvPhase::cruise);
      bool failed = false;
      if constexpr (Final) {
        ph = phg[p];
        failed = ugv_failed(c, ph, st.gedt[p]);
        const UgvFinal<T> g = ugv_final_law(c, a, v, ph, failed, gv, gs, om);
        ag = g.ag, om = g.om;
        phg[p] = g.phase;
      }
      // UAV
      const T ux = st.ux[p], uy = st.uy[p], uz = st.uz[p], uv = st.uv[p];
      const T pitch = st.upitch[p], yaw = st.uyaw[p];
      const UavAhead<T> u = uav_ahead(c, ux, uy, uz, uv, pitch, yaw);
      UavVelocity<T> w = uav_carrot_law(c, u, knot, a.s1, a.taper, v.v1);
      const UavGoal<T> e = uav_goal(c, u);
      const bool parked = (ph >= phase_value<T>(UgvPhase::aligned)) & !failed;
      const T vh = uav_progress_law(c, e, w, parked);
      T r = uav_heading_law(c, u, w, uv);
      const T zt = uav_height_target(c, knot, a.s1, a.k0);
      const T v_cmd = uav_cruise_speed(c, u, w, vh);
      const UavClimb<T> cl = uav_climb_law<Final>(c, u, e, zt, v_cmd, uv, pitch, parked);
      T q = cl.q;
      T au = uav_speed_law(c, v_cmd, uv, pitch, q);
      if constexpr (Final) {
        const UavFinal<T> f =
            uav_final_law(c, u, e, phu[p], uv, pitch, cl.pitch_f, parked, failed, au, q, r);
        au = f.au, q = f.q, r = f.r;
        phu[p] = f.phase;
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
