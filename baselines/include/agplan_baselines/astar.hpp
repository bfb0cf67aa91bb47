// A* over the world grid for the UGV: the first stage of the APSO baseline (Sec. 5.5 of
// the paper, after Huang et al. [41]), which turns the road into cooperative key points.
#pragma once

#include "agplan/types.hpp"
#include "agplan/world.hpp"

#include <string>
#include <vector>

namespace agplan::baselines {

// A grid cell (row, col).
struct Cell {
  Index r = 0, c = 0;
  bool operator==(const Cell& o) const { return r == o.r && c == o.c; }
};

struct AstarResult {
  Status status = Status::kNoSolution;  // kSolved, kNoSolution or kInvalidInput
  std::vector<Cell> cells;              // start cell ... goal cell (empty unless solved)
  MatrixRM path;                        // the cells' centres in metres, one row (x, y) each
  double length_m = 0;                  // octile length of the cell path
  long expanded = 0;                    // cells taken off the open list
  std::string message;
};

// Shortest 8-connected path on `passable` from `start` to `goal` (cells), in units of
// one cell: straight moves cost 1, diagonal moves sqrt(2), and a diagonal move is allowed
// only when both cells it passes between are passable (no squeezing between two blocked
// corners). Octile heuristic; ties are broken by (f, h, row-major index), so the result
// does not depend on anything but the input. Never throws for in-range cells.
AstarResult astar_cells(const GridB& passable, Cell start, Cell goal);

// The UGV's A*: passable cells are drivable with EDT >= clearance (m); start and goal
// (metres) are mapped to their nearest cell. Bad input (outside the map, not on such a
// cell, non-finite, clearance < 0) gives kInvalidInput with a message naming the point.
AstarResult astar_ugv(const World& world, const Vec2& start, const Vec2& goal, double clearance);

}  // namespace agplan::baselines
