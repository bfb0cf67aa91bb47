// A small synthetic world for the C++ tests: a straight road along x through a valley,
// one no-fly square over it.
#pragma once

#include "agplan/problem.hpp"
#include "agplan/route.hpp"
#include "agplan/world.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

namespace agplan::test {

inline World valley_world() {
  const int rows = 60, cols = 200;
  GridD H(rows, cols);
  GridB drv(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double y = r * 2.0;
      const double off = std::abs(y - 60.0);
      drv(r, c) = off <= 12.0;
      H(r, c) = off <= 12.0 ? 0.0 : 0.5 * (off - 12.0) * (off - 12.0) / 10.0;
    }
  Polygon sq;
  sq.vertices = {Vec2(180, 50), Vec2(200, 50), Vec2(200, 70), Vec2(180, 70)};
  return World(H, drv, 2.0, Vec2(0, 0), {sq});
}

inline Scenario valley_scenario(int N = 80) {
  Scenario sc;
  sc.start_uav = Vec3(20, 60, 20);
  sc.start_ugv = Vec2(20, 60);
  sc.goal_uav = Vec3(300, 60, 20);
  sc.goal_ugv = Vec2(300, 60);
  sc.N = N;
  return sc;
}

// Controls uniform in the search box, from a seeded generator.
inline MatrixRM random_controls(int N, std::uint64_t seed, const Limits& L = Limits{}) {
  std::mt19937_64 gen(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double b[5] = {L.uav_a_max, L.uav_pitch_rate_max, L.uav_yaw_rate_max, L.ugv_a_max,
                       L.ugv_steer_rate_max};
  MatrixRM U(N, 5);
  for (int i = 0; i < N; ++i)
    for (int k = 0; k < 5; ++k) U(i, k) = b[k] * u(gen);
  return U;
}

// A straight route along the valley road from the UGV's start to its goal (either way),
// the UAV's corridor bent round the no-fly square on its north side.
inline Route valley_route(const Scenario& sc) {
  Route r;
  r.ds = 1.0;
  const double x0 = sc.start_ugv.x(), dir = sc.goal_ugv.x() >= x0 ? 1.0 : -1.0;
  const int M = int(std::abs(sc.goal_ugv.x() - x0)) + 1;
  for (int k = 0; k < M; ++k) {
    const double x = x0 + dir * k;
    r.x.push_back(x); r.y.push_back(60.0); r.tx.push_back(dir); r.ty.push_back(0.0);
    r.v_limit.push_back(20.0); r.width_left.push_back(5.0); r.width_right.push_back(5.0);
    r.ground.push_back(0.0);
    // Past the square (x 180-200, y 50-70) on its north side, blended in and out.
    const double u = std::clamp(1.0 - std::abs(x - 190.0) / 70.0, 0.0, 1.0);
    const double t = std::min(1.0, 1.6 * u * u * (3 - 2 * u));
    r.uav_x.push_back(x); r.uav_y.push_back(60.0 + 25.0 * t);
    r.uav_ratio.push_back(1.0); r.uav_width_left.push_back(2.0); r.uav_width_right.push_back(2.0);
  }
  for (std::size_t k = 0; k < r.x.size(); ++k) {
    const std::size_t a = k == 0 ? 0 : k - 1, b = std::min(k + 1, r.x.size() - 1);
    const double dx = r.uav_x[b] - r.uav_x[a], dy = r.uav_y[b] - r.uav_y[a];
    const double n = std::hypot(dx, dy);
    r.uav_tx.push_back(dx / n); r.uav_ty.push_back(dy / n);
  }
  return r;
}

}  // namespace agplan::test
