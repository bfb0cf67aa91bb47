#include "agplan_baselines/astar.hpp"
#include "../../cpp/tests/fixtures.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

using namespace agplan;
using agplan::baselines::astar_cells;
using agplan::baselines::astar_ugv;
using agplan::baselines::Cell;

namespace {

// Brute force: relax every edge until nothing changes (Bellman-Ford), with A*'s move rules.
double brute_distance(const GridB& ok, Cell s, Cell t) {
  const Index rows = ok.rows(), cols = ok.cols();
  GridD d = GridD::Constant(rows, cols, std::numeric_limits<double>::infinity());
  d(s.r, s.c) = 0;
  for (bool changed = true; changed;) {
    changed = false;
    for (Index r = 0; r < rows; ++r)
      for (Index c = 0; c < cols; ++c) {
        if (!ok(r, c) || std::isinf(d(r, c))) continue;
        for (int dr = -1; dr <= 1; ++dr)
          for (int dc = -1; dc <= 1; ++dc) {
            const Index rr = r + dr, cc = c + dc;
            if ((dr == 0 && dc == 0) || rr < 0 || rr >= rows || cc < 0 || cc >= cols || !ok(rr, cc))
              continue;
            if (dr != 0 && dc != 0 && !(ok(r, cc) && ok(rr, c))) continue;
            const double nd = d(r, c) + ((dr != 0 && dc != 0) ? std::sqrt(2.0) : 1.0);
            if (nd < d(rr, cc) - 1e-12) {
              d(rr, cc) = nd;
              changed = true;
            }
          }
      }
  }
  return d(t.r, t.c);
}

double path_length(const std::vector<Cell>& p) {
  double L = 0;
  for (std::size_t k = 1; k < p.size(); ++k) {
    const Index dr = std::abs(p[k].r - p[k - 1].r), dc = std::abs(p[k].c - p[k - 1].c);
    EXPECT_LE(std::max(dr, dc), 1) << "a move of more than one cell at " << k;
    L += (dr && dc) ? std::sqrt(2.0) : 1.0;
  }
  return L;
}

GridB from_rows(const std::vector<std::string>& rows) {
  GridB g(Index(rows.size()), Index(rows[0].size()));
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (std::size_t c = 0; c < rows[0].size(); ++c) g(Index(r), Index(c)) = rows[r][c] == '.';
  return g;
}

}  // namespace

TEST(Astar, HandGridsMatchBruteForce) {
  const std::vector<std::vector<std::string>> grids = {
      {"....", "....", "...."},
      {".....", ".###.", ".#...", ".#.#.", "...#."},
      {"..#..", "..#..", "..#..", ".....", "#####", "....."},  // detour round a wall
      {".#", "#."},                                             // diagonal squeeze: no path
  };
  for (std::size_t k = 0; k < grids.size(); ++k) {
    const GridB ok = from_rows(grids[k]);
    const Cell s{0, 0}, t{ok.rows() - 1, ok.cols() - 1};
    const auto res = astar_cells(ok, s, t);
    const double ref = brute_distance(ok, s, t);
    if (std::isinf(ref)) {
      EXPECT_EQ(res.status, Status::kNoSolution) << "grid " << k;
      EXPECT_TRUE(res.cells.empty());
      continue;
    }
    ASSERT_EQ(res.status, Status::kSolved) << "grid " << k << ": " << res.message;
    EXPECT_NEAR(res.length_m, ref, 1e-9) << "grid " << k;
    EXPECT_NEAR(path_length(res.cells), ref, 1e-9);
    EXPECT_TRUE(res.cells.front() == s && res.cells.back() == t);
    for (const Cell& c : res.cells) EXPECT_TRUE(ok(c.r, c.c));
  }
}

TEST(Astar, RandomGridsAreOptimalAndDeterministic) {
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    std::mt19937_64 gen(seed);
    const Index rows = 4 + Index(gen() % 14), cols = 4 + Index(gen() % 14);
    GridB ok(rows, cols);
    for (Index r = 0; r < rows; ++r)
      for (Index c = 0; c < cols; ++c) ok(r, c) = gen() % 4 != 0;
    const Cell s{Index(gen() % rows), Index(gen() % cols)}, t{Index(gen() % rows), Index(gen() % cols)};
    ok(s.r, s.c) = ok(t.r, t.c) = true;
    const auto a = astar_cells(ok, s, t), b = astar_cells(ok, s, t);
    const double ref = brute_distance(ok, s, t);
    if (std::isinf(ref)) {
      EXPECT_EQ(a.status, Status::kNoSolution) << "seed " << seed;
      continue;
    }
    ASSERT_EQ(a.status, Status::kSolved) << "seed " << seed;
    EXPECT_NEAR(a.length_m, ref, 1e-9) << "seed " << seed;
    ASSERT_EQ(a.cells.size(), b.cells.size());
    for (std::size_t k = 0; k < a.cells.size(); ++k) EXPECT_TRUE(a.cells[k] == b.cells[k]);
  }
}

TEST(Astar, BadCellsAreInvalidInputNotACrash) {
  const GridB ok = from_rows({"...", ".#.", "..."});
  EXPECT_EQ(astar_cells(ok, {0, 0}, {5, 0}).status, Status::kInvalidInput);
  EXPECT_EQ(astar_cells(ok, {-1, 0}, {0, 0}).status, Status::kInvalidInput);
  const auto blocked = astar_cells(ok, {0, 0}, {1, 1});
  EXPECT_EQ(blocked.status, Status::kInvalidInput);
  EXPECT_NE(blocked.message.find("goal"), std::string::npos);
  const auto same = astar_cells(ok, {2, 2}, {2, 2});
  ASSERT_EQ(same.status, Status::kSolved);
  EXPECT_EQ(same.cells.size(), 1u);
  EXPECT_EQ(same.length_m, 0.0);
}

TEST(AstarUgv, FollowsTheValleyRoadInMetres) {
  const World w = test::valley_world();  // road |y - 60| <= 12, 2 m cells
  const auto res = astar_ugv(w, Vec2(20, 60), Vec2(300, 60), 5.0);
  ASSERT_EQ(res.status, Status::kSolved) << res.message;
  EXPECT_NEAR(res.length_m, 280.0, 1e-9);
  ASSERT_EQ(res.path.cols(), 2);
  EXPECT_DOUBLE_EQ(res.path(0, 0), 20.0);
  EXPECT_DOUBLE_EQ(res.path(res.path.rows() - 1, 0), 300.0);
  for (Index k = 0; k < res.path.rows(); ++k) EXPECT_GE(w.clearance(res.path(k, 0), res.path(k, 1)), 5.0);
}

TEST(AstarUgv, RejectsPointsOffTheRoadOrMap) {
  const World w = test::valley_world();
  const auto off_map = astar_ugv(w, Vec2(-50, 60), Vec2(300, 60), 5.0);
  EXPECT_EQ(off_map.status, Status::kInvalidInput);
  EXPECT_NE(off_map.message.find("start"), std::string::npos);
  const auto off_road = astar_ugv(w, Vec2(20, 60), Vec2(300, 10), 5.0);
  EXPECT_EQ(off_road.status, Status::kInvalidInput);
  EXPECT_NE(off_road.message.find("goal"), std::string::npos);
  EXPECT_EQ(astar_ugv(w, Vec2(NAN, 60), Vec2(300, 60), 5.0).status, Status::kInvalidInput);
  EXPECT_EQ(astar_ugv(w, Vec2(20, 60), Vec2(300, 60), -1.0).status, Status::kInvalidInput);
  // A clearance wider than the road leaves nothing passable: the start is rejected.
  EXPECT_EQ(astar_ugv(w, Vec2(20, 60), Vec2(300, 60), 20.0).status, Status::kInvalidInput);
}

TEST(AstarUgv, CutRoadIsNoSolution) {
  const int rows = 60, cols = 200;
  GridD H = GridD::Zero(rows, cols);
  GridB drv(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) drv(r, c) = std::abs(r * 2.0 - 60.0) <= 12.0 && (c < 90 || c > 100);
  const World w(H, drv, 2.0, Vec2(0, 0), {});
  const auto res = astar_ugv(w, Vec2(20, 60), Vec2(300, 60), 5.0);
  EXPECT_EQ(res.status, Status::kNoSolution);
  EXPECT_EQ(res.path.rows(), 0);
  EXPECT_FALSE(res.message.empty());
}
