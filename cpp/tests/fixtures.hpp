// A small synthetic world for the C++ tests: a straight road along x through a valley,
// one no-fly square over it.
#pragma once

#include "agplan/problem.hpp"
#include "agplan/world.hpp"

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

}  // namespace agplan::test
