// A compact A* of our own rather than Boost Graph's astar_search: on an 8-connected grid
// the neighbours are index arithmetic, so a flat cost array and a binary heap over cell
// indices do the whole job (a 600 x 500 grid in a few milliseconds) without building a
// graph object, property maps or a visitor to stop at the goal.
#include "agplan_baselines/astar.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <sstream>

namespace agplan::baselines {
namespace {

constexpr double kSqrt2 = 1.4142135623730951;

double octile(Index dr, Index dc) {
  const double a = double(std::abs(dr)), b = double(std::abs(dc));
  return std::max(a, b) + (kSqrt2 - 1.0) * std::min(a, b);
}

struct Open {
  double f, h;
  Index id;
  // std::priority_queue pops the largest: "greater" means worse.
  bool operator<(const Open& o) const {
    if (f != o.f) return f > o.f;
    if (h != o.h) return h > o.h;
    return id > o.id;
  }
};

AstarResult invalid(const std::string& msg) {
  AstarResult out;
  out.status = Status::kInvalidInput;
  out.message = msg;
  return out;
}

}  // namespace

AstarResult astar_cells(const GridB& passable, Cell start, Cell goal) {
  const Index rows = passable.rows(), cols = passable.cols();
  for (const auto& [what, p] : {std::pair{"start", start}, std::pair{"goal", goal}}) {
    if (p.r < 0 || p.r >= rows || p.c < 0 || p.c >= cols) {
      std::ostringstream s;
      s << what << " cell [" << p.r << ", " << p.c << "] is outside the " << rows << " x "
        << cols << " grid";
      return invalid(s.str());
    }
    if (!passable(p.r, p.c)) {
      std::ostringstream s;
      s << what << " cell [" << p.r << ", " << p.c << "] is not passable";
      return invalid(s.str());
    }
  }
  const Index n = rows * cols;
  std::vector<double> g(std::size_t(n), std::numeric_limits<double>::infinity());
  std::vector<Index> parent(std::size_t(n), -1);
  std::vector<char> closed(std::size_t(n), 0);
  const Index s_id = start.r * cols + start.c, g_id = goal.r * cols + goal.c;
  std::priority_queue<Open> open;
  g[s_id] = 0.0;
  const double h0 = octile(goal.r - start.r, goal.c - start.c);
  open.push({h0, h0, s_id});
  AstarResult out;
  static const int dr[8] = {-1, -1, -1, 0, 0, 1, 1, 1};
  static const int dc[8] = {-1, 0, 1, -1, 1, -1, 0, 1};
  while (!open.empty()) {
    const Open top = open.top();
    open.pop();
    if (closed[top.id]) continue;  // a stale entry: the cell was reached cheaper before
    closed[top.id] = 1;
    ++out.expanded;
    if (top.id == g_id) break;
    const Index r = top.id / cols, c = top.id % cols;
    for (int k = 0; k < 8; ++k) {
      const Index rr = r + dr[k], cc = c + dc[k];
      if (rr < 0 || rr >= rows || cc < 0 || cc >= cols || !passable(rr, cc)) continue;
      const bool diag = dr[k] != 0 && dc[k] != 0;
      if (diag && !(passable(r, cc) && passable(rr, c))) continue;
      const Index id = rr * cols + cc;
      if (closed[id]) continue;
      const double ng = g[top.id] + (diag ? kSqrt2 : 1.0);
      if (ng < g[id]) {
        g[id] = ng;
        parent[id] = top.id;
        const double h = octile(goal.r - rr, goal.c - cc);
        open.push({ng + h, h, id});
      }
    }
  }
  if (!closed[g_id]) {
    std::ostringstream s;
    s << "no passable 8-connected path joins start cell [" << start.r << ", " << start.c
      << "] to goal cell [" << goal.r << ", " << goal.c << "] (" << out.expanded
      << " cells reachable)";
    out.message = s.str();
    return out;
  }
  for (Index id = g_id; id != -1; id = parent[id]) out.cells.push_back({id / cols, id % cols});
  std::reverse(out.cells.begin(), out.cells.end());
  out.length_m = g[g_id];
  out.status = Status::kSolved;
  return out;
}

AstarResult astar_ugv(const World& world, const Vec2& start, const Vec2& goal, double clearance) {
  if (!(std::isfinite(clearance) && clearance >= 0)) {
    std::ostringstream s;
    s << "clearance must be finite and >= 0, got " << clearance;
    return invalid(s.str());
  }
  const double cs = world.cell_size();
  Cell cells[2];
  const Vec2* pts[2] = {&start, &goal};
  const char* names[2] = {"start", "goal"};
  for (int j = 0; j < 2; ++j) {
    const Vec2& p = *pts[j];
    std::ostringstream where;
    where << names[j] << " (" << p.x() << ", " << p.y() << ")";
    if (!p.allFinite()) return invalid(where.str() + " must be finite");
    const double fc = std::round((p.x() - world.origin().x()) / cs);
    const double fr = std::round((p.y() - world.origin().y()) / cs);
    if (fc < 0 || fr < 0 || fc > double(world.cols() - 1) || fr > double(world.rows() - 1))
      return invalid(where.str() + " is outside the map");
    cells[j] = {Index(fr), Index(fc)};
    const double edt = world.edt()(cells[j].r, cells[j].c);
    if (!world.drivable()(cells[j].r, cells[j].c) || edt < clearance) {
      std::ostringstream s;
      s << where.str() << " is not on a drivable cell with EDT >= " << clearance
        << " m (its cell [" << cells[j].r << ", " << cells[j].c << "] has EDT " << edt << " m)";
      return invalid(s.str());
    }
  }
  const GridB passable = world.drivable().array() && (world.edt().array() >= clearance);
  AstarResult out = astar_cells(passable, cells[0], cells[1]);
  out.length_m *= cs;
  if (out.status == Status::kSolved) {
    out.path.resize(Index(out.cells.size()), 2);
    for (std::size_t k = 0; k < out.cells.size(); ++k) {
      out.path(Index(k), 0) = world.origin().x() + double(out.cells[k].c) * cs;
      out.path(Index(k), 1) = world.origin().y() + double(out.cells[k].r) * cs;
    }
  }
  return out;
}

}  // namespace agplan::baselines
