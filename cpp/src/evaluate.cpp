// The reported objective of finished states: Eq. (3)'s terms and a constraint penalty that
// measures every bound the way the independent verifier (Python agplan.verify) checks it:
// at every state and along every segment, no-fly zones against the exact polygons, each
// check counted once per step by its worst entry, every bound relaxed by the verifier's
// tolerance. A plan the verifier accepts therefore costs no penalty, and one it rejects
// (for anything but the goal, which the terminal terms charge) always does. Compiled
// without -ffast-math, like the rest of the exact path.
#include "agplan/model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace agplan {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The verifier's codes that carry a bound, in its order (verify.CONSTRAINTS).
enum Check {
  kFinite, kStart, kStartState, kUavMap, kUgvMap, kUavSpeed, kUgvSpeed, kUavTravelSpeed,
  kUgvTravelSpeed, kUavAcceleration, kUgvAcceleration, kUavPitch, kUavPitchRate, kUavYawRate,
  kUavBank, kUgvSteer, kUgvSteerRate, kUgvCurvature, kUgvLateralAcceleration, kUavConsistency,
  kUgvConsistency, kUgvHeadingConsistency, kUavRollConsistency, kBand, kUavClearance,
  kUgvClearance, kNofly, kLink, kNumChecks
};
constexpr const char* kCheckNames[kNumChecks] = {
  "finite", "start", "start_state", "uav_map", "ugv_map", "uav_speed", "ugv_speed",
  "uav_travel_speed", "ugv_travel_speed", "uav_acceleration", "ugv_acceleration", "uav_pitch",
  "uav_pitch_rate", "uav_yaw_rate", "uav_bank", "ugv_steer", "ugv_steer_rate", "ugv_curvature",
  "ugv_lateral_acceleration", "uav_consistency", "ugv_consistency", "ugv_heading_consistency",
  "uav_roll_consistency", "band", "uav_clearance", "ugv_clearance", "nofly", "link",
};

double wrap(double a) {  // to [-pi, pi), as (a + pi) mod 2 pi - pi with a floored mod
  double r = std::fmod(a + M_PI, 2.0 * M_PI);
  if (r < 0) r += 2.0 * M_PI;
  return r - M_PI;
}

double pos(double x) { return x > 0 ? x : 0.0; }

// How far value lies outside [lo, hi] (negative inside).
double outside(double value, double lo, double hi) { return std::max(lo - value, value - hi); }

// The verifier reports a check once per step, by its worst entry (the state and the samples
// of the segment that starts there); the penalty sums the same worst entries.
class StepWorst {
 public:
  explicit StepWorst(Index steps) : worst_(std::size_t(steps), 0.0) {}
  void note(Index step, double excess) {
    double& w = worst_[std::size_t(step)];
    if (excess > w) w = excess;
  }
  double sum() const {
    double s = 0;
    for (double w : worst_) s += w;
    return s;
  }

 private:
  std::vector<double> worst_;
};

struct Zone {
  const std::vector<Vec2>* vertices;
  double x0, x1, y0, y1;  // bounding box
};

std::vector<Zone> zones_of(const World& w) {
  std::vector<Zone> zones;
  for (const auto& poly : w.nofly()) {
    Zone z{&poly.vertices, kInf, -kInf, kInf, -kInf};
    for (const auto& v : poly.vertices) {
      z.x0 = std::min(z.x0, v.x()); z.x1 = std::max(z.x1, v.x());
      z.y0 = std::min(z.y0, v.y()); z.y1 = std::max(z.y1, v.y());
    }
    zones.push_back(z);
  }
  return zones;
}

double box_distance(const Zone& z, double x, double y) {
  const double dx = std::max({z.x0 - x, 0.0, x - z.x1});
  const double dy = std::max({z.y0 - y, 0.0, y - z.y1});
  return std::sqrt(dx * dx + dy * dy);
}

double edge_distance(const Vec2& a, const Vec2& b, double px, double py) {
  const double dx = b.x() - a.x(), dy = b.y() - a.y();
  const double len2 = dx * dx + dy * dy;
  const double rx = px - a.x(), ry = py - a.y();
  const double t = std::clamp((rx * dx + ry * dy) / (len2 > 0 ? len2 : 1.0), 0.0, 1.0);
  const double ex = rx - t * dx, ey = ry - t * dy;
  return std::sqrt(ex * ex + ey * ey);
}

// Signed distance to the no-fly zones: outside every zone the exact distance to the
// nearest boundary, inside the depth below the boundary of the deepest containing zone
// (negative), containment by the even-odd rule. A zone whose bounding box is farther than
// `reach` is skipped: it cannot contain the point, and a distance beyond `reach` costs
// nothing (+inf when every zone is that far).
double signed_nofly(const std::vector<Zone>& zones, double x, double y, double reach) {
  double d_out = kInf, d_in = -kInf;
  bool inside_any = false;
  for (const Zone& z : zones) {
    if (box_distance(z, x, y) > reach) continue;
    const auto& v = *z.vertices;
    double d = kInf;
    bool in = false;
    for (std::size_t k = 0, n = v.size(); k < n; ++k) {
      const Vec2& a = v[k];
      const Vec2& b = v[(k + 1) % n];
      d = std::min(d, edge_distance(a, b, x, y));
      if ((a.y() > y) != (b.y() > y)) {
        const double xc = a.x() + (y - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
        if (x < xc) in = !in;
      }
    }
    d_out = std::min(d_out, d);
    if (in) {
      inside_any = true;
      d_in = std::max(d_in, d);
    }
  }
  return inside_any ? -d_in : d_out;
}

double orient(double ax, double ay, double bx, double by, double cx, double cy) {
  return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
}

// Where the segment p -> q properly crosses zone edges (strictly opposite sides both ways:
// touching or running along an edge is contact, not entry), as fractions of the segment,
// with 0 and 1 added, sorted and unique. The midpoints of the pieces between them are the
// verifier's chord points: a piece inside a zone has its midpoint inside, however short.
void crossings(const std::vector<Zone>& zones, const Vec2& p, const Vec2& q,
               std::vector<double>& ts) {
  ts.assign({0.0, 1.0});
  const double sx0 = std::min(p.x(), q.x()), sx1 = std::max(p.x(), q.x());
  const double sy0 = std::min(p.y(), q.y()), sy1 = std::max(p.y(), q.y());
  for (const Zone& z : zones) {
    if (sx1 < z.x0 || sx0 > z.x1 || sy1 < z.y0 || sy0 > z.y1) continue;
    const auto& v = *z.vertices;
    for (std::size_t k = 0, n = v.size(); k < n; ++k) {
      const Vec2& a = v[k];
      const Vec2& b = v[(k + 1) % n];
      const double o1 = orient(a.x(), a.y(), b.x(), b.y(), p.x(), p.y());
      const double o2 = orient(a.x(), a.y(), b.x(), b.y(), q.x(), q.y());
      const double o3 = orient(p.x(), p.y(), q.x(), q.y(), a.x(), a.y());
      const double o4 = orient(p.x(), p.y(), q.x(), q.y(), b.x(), b.y());
      if (o1 * o2 < 0 && o3 * o4 < 0) ts.push_back(o1 / (o1 - o2));
    }
  }
  std::sort(ts.begin(), ts.end());
  ts.erase(std::unique(ts.begin(), ts.end()), ts.end());
}

void check_shapes(const Scenario& sc, const MatrixRM& uav, const MatrixRM& ugv) {
  if (uav.rows() != sc.N + 1 || uav.cols() != kUavStateDim || ugv.rows() != sc.N + 1 ||
      ugv.cols() != kUgvStateDim) {
    std::ostringstream s;
    s << "uav must be (N+1) x 7 and ugv (N+1) x 5 with N = scenario.N = " << sc.N << ", got "
      << uav.rows() << " x " << uav.cols() << " and " << ugv.rows() << " x " << ugv.cols();
    throw std::invalid_argument(s.str());
  }
}

// Sum of each check's excess beyond the verifier's tolerances, with the bounds tightened by
// `margins` (zero for reported numbers). States must be finite.
void measure(const World& world, const Scenario& sc, const MatrixRM& uav, const MatrixRM& ugv,
             const Margins& m, const Tolerances& tl, double* ex) {
  const Limits& L = sc.limits;
  const Index N = uav.rows() - 1;
  const double dt = sc.dt, tol = tl.bound;
  // One value per state or segment: the step's excess is the value's.
  auto charge = [&](Check c, double value, double lo, double hi) {
    ex[c] += pos(outside(value, lo, hi) - tol);
  };

  // Start: the first state is the scenario's.
  ex[kStart] += pos((uav.row(0).head<3>().transpose() - sc.start_uav).norm() - tl.start - tol);
  ex[kStart] += pos((ugv.row(0).head<2>().transpose() - sc.start_ugv).norm() - tl.start - tol);
  const double start_state[4][2] = {{uav(0, 3), sc.speed_uav}, {uav(0, 5), sc.pitch_uav},
                                    {ugv(0, 2), sc.speed_ugv}, {ugv(0, 4), sc.steer_ugv}};
  for (const auto& s : start_state)
    ex[kStartState] += pos(std::abs(s[0] - s[1]) - tl.start_state - tol);
  // The headings too, wrapped: a whole turn off is the same heading.
  ex[kStartState] += pos(std::abs(wrap(uav(0, 6) - sc.heading_uav)) - tl.start_state - tol);
  ex[kStartState] += pos(std::abs(wrap(ugv(0, 3) - sc.heading_ugv)) - tl.start_state - tol);

  // The map: how far outside the cell-centre bounds (the verifier allows no tolerance).
  const double cs = world.cell_size();
  const double xmin = world.origin().x(), xmax = xmin + double(world.cols() - 1) * cs;
  const double ymin = world.origin().y(), ymax = ymin + double(world.rows() - 1) * cs;
  auto off_map = [&](double x, double y) {
    return pos(std::max({xmin - x, x - xmax, ymin - y, y - ymax}));
  };
  for (Index i = 0; i <= N; ++i) {
    ex[kUavMap] += off_map(uav(i, 0), uav(i, 1));
    ex[kUgvMap] += off_map(ugv(i, 0), ugv(i, 1));
    charge(kUavSpeed, uav(i, 3), 0.0, L.uav_v_max);
    charge(kUgvSpeed, ugv(i, 2), 0.0, L.ugv_v_max);
    charge(kUavPitch, uav(i, 5), -L.uav_pitch_max, L.uav_pitch_max);
    charge(kUgvSteer, ugv(i, 4), -L.ugv_steer_max, L.ugv_steer_max);
  }

  // Rates by finite differences of the states, and the model's consistency.
  const double curvature_max = std::tan(L.ugv_steer_max) / L.wheelbase_m;
  const double bank_lo = -L.uav_bank_max + m.bank, bank_hi = L.uav_bank_max - m.bank;
  const double lat_hi = L.ugv_lat_acc_max - m.lat;
  for (Index i = 0; i < N; ++i) {
    const double v = uav(i, 3), pitch = uav(i, 5), yaw = uav(i, 6);
    const double dx = uav(i + 1, 0) - uav(i, 0), dy = uav(i + 1, 1) - uav(i, 1);
    const double dz = uav(i + 1, 2) - uav(i, 2);
    charge(kUavTravelSpeed, std::sqrt(dx * dx + dy * dy + dz * dz) / dt, -kInf, L.uav_v_max);
    charge(kUavAcceleration, (uav(i + 1, 3) - v) / dt, -L.uav_a_max, L.uav_a_max);
    charge(kUavPitchRate, (uav(i + 1, 5) - pitch) / dt, -L.uav_pitch_rate_max,
           L.uav_pitch_rate_max);
    const double yaw_rate = wrap(uav(i + 1, 6) - yaw) / dt;
    charge(kUavYawRate, yaw_rate, -L.uav_yaw_rate_max, L.uav_yaw_rate_max);
    const double bank = std::atan(v * yaw_rate * std::cos(pitch) / kGravity);
    charge(kUavBank, bank, bank_lo, bank_hi);
    const double cp = std::cos(pitch);
    const double ux = dx - v * dt * (cp * std::cos(yaw)), uy = dy - v * dt * (cp * std::sin(yaw));
    const double uz = dz - v * dt * std::sin(pitch);
    charge(kUavConsistency, std::sqrt(ux * ux + uy * uy + uz * uz), -kInf, tl.consistency);
    charge(kUavRollConsistency, std::abs(bank - uav(i, 4)), -kInf, tl.angle_consistency);

    const double gv = ugv(i, 2), head = ugv(i, 3), steer = ugv(i, 4);
    const double gx = ugv(i + 1, 0) - ugv(i, 0), gy = ugv(i + 1, 1) - ugv(i, 1);
    charge(kUgvTravelSpeed, std::sqrt(gx * gx + gy * gy) / dt, -kInf, L.ugv_v_max);
    charge(kUgvAcceleration, (ugv(i + 1, 2) - gv) / dt, -L.ugv_a_max, L.ugv_a_max);
    charge(kUgvSteerRate, (ugv(i + 1, 4) - steer) / dt, -L.ugv_steer_rate_max,
           L.ugv_steer_rate_max);
    const double dhead = std::abs(wrap(ugv(i + 1, 3) - head));
    if (gv > tl.parked_speed) charge(kUgvCurvature, dhead / (gv * dt), -kInf, curvature_max);
    charge(kUgvLateralAcceleration, gv * dhead / dt, -kInf, lat_hi);
    const double ex_g = gx - gv * dt * std::cos(head), ey_g = gy - gv * dt * std::sin(head);
    charge(kUgvConsistency, std::sqrt(ex_g * ex_g + ey_g * ey_g), -kInf, tl.consistency);
    const double turn = wrap((ugv(i + 1, 3) - head) - gv * std::tan(steer) / L.wheelbase_m * dt);
    charge(kUgvHeadingConsistency, std::abs(turn), -kInf, tl.angle_consistency);
  }

  // Geometry at every state and along every segment, both vehicles interpolated with the
  // same fraction, samples at most tl.substep apart for each.
  const double band_lo = L.h_min_m + m.band, band_hi = L.h_max_m - m.band;
  const double uav_clr = L.uav_clearance_m + m.clearance, ugv_clr = L.ugv_clearance_m + m.clearance;
  const double link_hi = L.link_max_m - m.link;
  const auto zones = zones_of(world);
  // Beyond the margin only the sign of a no-fly distance matters (and nothing that far
  // can contain the point); the 1 m is slack for the box test.
  const double reach = m.nofly + 1.0;
  StepWorst band(N + 1), uav_c(N + 1), ugv_c(N + 1), link(N + 1), nofly(N + 1);
  const long cap = std::max<long>(1, tl.max_samples / long(std::max<Index>(N, 1)));
  auto sample = [&](Index step, const Vec3& p, const Vec2& g) {
    const double h = p.z() - world.height(g.x(), g.y());
    band.note(step, outside(h, band_lo, band_hi) - tol);
    uav_c.note(step, uav_clr - (p.z() - world.height(p.x(), p.y())) - tol);
    ugv_c.note(step, ugv_clr - world.clearance(g.x(), g.y()) - tol);
    const double lx = p.x() - g.x(), ly = p.y() - g.y();
    link.note(step, std::sqrt(lx * lx + ly * ly + h * h) - link_hi - tol);
    if (!zones.empty()) nofly.note(step, m.nofly - signed_nofly(zones, p.x(), p.y(), reach) - tol);
  };
  std::vector<double> ts;
  for (Index i = 0; i <= N; ++i) {
    const Vec3 p0 = uav.row(i).head<3>().transpose();
    const Vec2 g0 = ugv.row(i).head<2>().transpose();
    if (i == N) {
      sample(i, p0, g0);
      break;
    }
    const Vec3 dp = uav.row(i + 1).head<3>().transpose() - p0;
    const Vec2 dg = ugv.row(i + 1).head<2>().transpose() - g0;
    const double need = std::ceil(std::max(dp.norm(), dg.norm()) / tl.substep);
    const long n = long(std::clamp(need, 1.0, double(cap)));
    for (long k = 0; k < n; ++k) {
      const double f = double(k) / double(n);
      sample(i, p0 + f * dp, g0 + f * dg);
    }
    if (zones.empty()) continue;
    const Vec2 q0 = p0.head<2>(), q1 = uav.row(i + 1).head<2>().transpose();
    crossings(zones, q0, q1, ts);
    for (std::size_t k = 0; k + 1 < ts.size() && ts.size() > 2; ++k) {
      const Vec2 c = q0 + 0.5 * (ts[k] + ts[k + 1]) * (q1 - q0);
      nofly.note(i, m.nofly - signed_nofly(zones, c.x(), c.y(), reach) - tol);
    }
  }
  ex[kBand] += band.sum();
  ex[kUavClearance] += uav_c.sum();
  ex[kUgvClearance] += ugv_c.sum();
  ex[kLink] += link.sum();
  ex[kNofly] += nofly.sum();
}

}  // namespace

Terms judge(const World& world, const Scenario& sc, const MatrixRM& uav, const MatrixRM& ugv,
            const MatrixRM& controls, const VectorD& roll_rate, const Margins& margins,
            Excess* excess) {
  check_shapes(sc, uav, ugv);
  const Index N = sc.N;
  if (controls.rows() != N || controls.cols() != kControlDim || roll_rate.size() != N)
    throw std::invalid_argument("controls must be N x 5 and roll_rate N long");
  double ex[kNumChecks] = {};
  Terms t;
  if (!uav.allFinite() || !ugv.allFinite()) {
    // Nothing else can be measured (a lookup at NaN has no cell); the verifier stops too.
    const double nan = std::numeric_limits<double>::quiet_NaN();
    t.F_UAV_H = t.F_UAV_E = t.F_UAV_D = t.F_UGV_E = t.F_UGV_D = t.F_plain_sum = nan;
    t.punish_uav = t.punish_ugv = nan;
    ex[kFinite] = kInf;
  } else {
    const Limits& L = sc.limits;
    const double h_mid = 0.5 * (L.h_min_m + L.h_max_m);
    for (Index i = 1; i <= N; ++i) {
      const double h = uav(i, 2) - world.height(ugv(i, 0), ugv(i, 1));
      t.F_UAV_H += (h - h_mid) * (h - h_mid);
      t.F_UAV_D += (uav.row(i).head<3>().transpose() - sc.goal_uav).norm();
      t.F_UGV_D += (ugv.row(i).head<2>().transpose() - sc.goal_ugv).norm();
    }
    for (Index i = 0; i < N; ++i) {
      const double a = controls(i, 0), q = controls(i, 1), r = controls(i, 2);
      t.F_UAV_E += a * a + roll_rate(i) * roll_rate(i) + q * q + r * r;
      t.F_UGV_E += controls(i, 3) * controls(i, 3) + controls(i, 4) * controls(i, 4);
    }
    t.punish_uav = sc.terminal_weight * (uav.row(N).head<3>().transpose() - sc.goal_uav).norm();
    t.punish_ugv = sc.terminal_weight * (ugv.row(N).head<2>().transpose() - sc.goal_ugv).norm();
    t.F_plain_sum = t.F_UAV_H + t.F_UAV_E + t.F_UAV_D + t.F_UGV_E + t.F_UGV_D;
    measure(world, sc, uav, ugv, margins, Tolerances{}, ex);
  }
  double total = 0;
  for (double e : ex) total += e;
  t.punish_constraints = sc.penalty_weight * total;
  if (std::isinf(total)) {
    t.punish_constraints = kInf;  // also with a zero penalty weight
    t.F = kInf;
  } else {
    const Weights& w = sc.weights;
    t.F = w.b1 * t.F_UAV_H + w.b2 * t.F_UAV_E + w.b3 * t.F_UAV_D + w.b4 * t.F_UGV_E +
          w.b5 * t.F_UGV_D + t.punish_uav + t.punish_ugv + t.punish_constraints;
  }
  if (excess) {
    excess->clear();
    for (int c = 0; c < kNumChecks; ++c) excess->emplace_back(kCheckNames[c], ex[c]);
  }
  return t;
}

StateEvaluation evaluate_states(const World& world, const Scenario& sc, const MatrixRM& uav,
                                const MatrixRM& ugv, const Margins& margins) {
  sc.validate();
  check_shapes(sc, uav, ugv);
  const Index N = sc.N;
  const double dt = sc.dt;
  const auto box = sc.limits.control_box();
  StateEvaluation out;
  out.controls.resize(N, kControlDim);
  out.roll_rate.resize(N);
  for (Index i = 0; i < N; ++i) {
    const double u[kControlDim] = {
        (uav(i + 1, 3) - uav(i, 3)) / dt, (uav(i + 1, 5) - uav(i, 5)) / dt,
        wrap(uav(i + 1, 6) - uav(i, 6)) / dt, (ugv(i + 1, 2) - ugv(i, 2)) / dt,
        (ugv(i + 1, 4) - ugv(i, 4)) / dt};
    for (int k = 0; k < kControlDim; ++k) out.controls(i, k) = std::clamp(u[k], -box[k], box[k]);
    out.roll_rate(i) = (uav(i, 4) - (i > 0 ? uav(i - 1, 4) : 0.0)) / dt;  // roll_{-1} = 0
  }
  out.terms = judge(world, sc, uav, ugv, out.controls, out.roll_rate, margins, &out.excess);
  return out;
}

}  // namespace agplan
