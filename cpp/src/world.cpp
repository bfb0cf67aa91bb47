#include "agplan/world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace agplan {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Stands in for "no feature" so the parabola intersections stay finite; any real squared
// distance on a grid is far below it.
constexpr double kBig = 1e20;

// 1-D squared distance transform of a sampled function (lower envelope of parabolas).
void dt1d(const double* f, int n, double* d, int* v, double* z) {
  int k = 0;
  v[0] = 0;
  z[0] = -kInf;
  z[1] = kInf;
  for (int q = 1; q < n; ++q) {
    double s = ((f[q] + double(q) * q) - (f[v[k]] + double(v[k]) * v[k])) / (2.0 * (q - v[k]));
    while (s <= z[k]) {
      --k;
      s = ((f[q] + double(q) * q) - (f[v[k]] + double(v[k]) * v[k])) / (2.0 * (q - v[k]));
    }
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = kInf;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[k + 1] < q) ++k;
    const double dq = q - v[k];
    d[q] = dq * dq + f[v[k]];
  }
}

GridF to_float(const GridD& g) { return g.cast<float>(); }

}  // namespace

GridD distance_transform(const GridB& feature) {
  const int rows = int(feature.rows()), cols = int(feature.cols());
  GridD sq(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) sq(r, c) = feature(r, c) ? 0.0 : kBig;
  const int n = std::max(rows, cols);
  std::vector<double> f(n), d(n), z(n + 1);
  std::vector<int> v(n);
  for (int c = 0; c < cols; ++c) {
    for (int r = 0; r < rows; ++r) f[r] = sq(r, c);
    dt1d(f.data(), rows, d.data(), v.data(), z.data());
    for (int r = 0; r < rows; ++r) sq(r, c) = d[r];
  }
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) f[c] = sq(r, c);
    dt1d(f.data(), cols, d.data(), v.data(), z.data());
    for (int c = 0; c < cols; ++c) sq(r, c) = d[c] >= 0.5 * kBig ? kInf : std::sqrt(d[c]);
  }
  return sq;
}

bool Polygon::contains(const Vec2& p) const {
  bool inside = false;
  const std::size_t n = vertices.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2& a = vertices[i];
    const Vec2& b = vertices[j];
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double xc = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < xc) inside = !inside;
    }
  }
  return inside;
}

World::World(GridD elevation, GridB drivable, double cell_size, Vec2 origin,
             std::vector<Polygon> nofly)
    : elevation_(std::move(elevation)),
      drivable_(std::move(drivable)),
      cell_size_(cell_size),
      origin_(origin),
      nofly_(std::move(nofly)) {
  std::ostringstream err;
  if (elevation_.rows() < 2 || elevation_.cols() < 2) {
    err << "elevation must be at least 2 x 2, got " << elevation_.rows() << " x " << elevation_.cols();
  } else if (drivable_.rows() != elevation_.rows() || drivable_.cols() != elevation_.cols()) {
    err << "drivable has shape " << drivable_.rows() << " x " << drivable_.cols()
        << ", elevation " << elevation_.rows() << " x " << elevation_.cols();
  } else if (!(std::isfinite(cell_size_) && cell_size_ > 0)) {
    err << "cell_size must be finite and > 0, got " << cell_size_;
  } else if (!origin_.allFinite()) {
    err << "origin must be finite, got (" << origin_.x() << ", " << origin_.y() << ")";
  } else if (!elevation_.allFinite()) {
    err << "elevation has non-finite values";
  } else {
    for (std::size_t i = 0; i < nofly_.size(); ++i) {
      if (nofly_[i].vertices.size() < 3) {
        err << "nofly[" << i << "] has " << nofly_[i].vertices.size() << " vertices, needs >= 3";
        break;
      }
      for (const auto& v : nofly_[i].vertices)
        if (!v.allFinite()) {
          err << "nofly[" << i << "] has a non-finite vertex";
          break;
        }
      if (!err.str().empty()) break;
    }
  }
  if (!err.str().empty()) throw std::invalid_argument(err.str());

  const Index R = rows(), C = cols();
  // Outside the map counts as non-drivable: pad with one obstacle ring, then crop.
  GridB obstacle = GridB::Constant(R + 2, C + 2, true);
  obstacle.block(1, 1, R, C) = drivable_.unaryExpr([](bool b) { return !b; });
  edt_ = distance_transform(obstacle).block(1, 1, R, C) * cell_size_;

  if (nofly_.empty()) {
    sdf_ = GridD::Constant(R, C, 1e6);
  } else {
    GridB inside(R, C);
    for (Index r = 0; r < R; ++r)
      for (Index c = 0; c < C; ++c) {
        const Vec2 p(origin_.x() + c * cell_size_, origin_.y() + r * cell_size_);
        bool in = false;
        for (const auto& poly : nofly_) in = in || poly.contains(p);
        inside(r, c) = in;
      }
    const GridD to_inside = distance_transform(inside);
    const GridD to_outside = distance_transform(inside.unaryExpr([](bool b) { return !b; }));
    sdf_.resize(R, C);
    for (Index r = 0; r < R; ++r)
      for (Index c = 0; c < C; ++c) {
        const double d = inside(r, c) ? -to_outside(r, c) : to_inside(r, c);
        sdf_(r, c) = std::isfinite(d) ? d * cell_size_ : (d > 0 ? 1e6 : -1e6);
      }
  }
  for (const auto& poly : nofly_) {
    Vec2 c(0, 0);
    for (const auto& v : poly.vertices) c += v;
    c /= double(poly.vertices.size());
    double rmin = std::numeric_limits<double>::infinity(), rmax = 0;
    for (const auto& v : poly.vertices) {
      rmin = std::min(rmin, (v - c).norm());
      rmax = std::max(rmax, (v - c).norm());
    }
    if (poly.vertices.size() < 8 || !(rmax > 0) || rmax - rmin > 0.02 * rmax) {
      nofly_circular_ = false;
      nofly_circles_.clear();
      break;
    }
    nofly_circles_.push_back({c, rmax});
  }
  elevation_f_ = to_float(elevation_);
  edt_f_ = to_float(edt_);
  sdf_f_ = to_float(sdf_);
}

double World::bilinear(const GridD& g, double x, double y) const {
  double fc = (x - origin_.x()) / cell_size_;
  double fr = (y - origin_.y()) / cell_size_;
  fc = std::clamp(fc, 0.0, double(cols() - 1));
  fr = std::clamp(fr, 0.0, double(rows() - 1));
  const Index c0 = std::min<Index>(Index(std::floor(fc)), cols() - 2);
  const Index r0 = std::min<Index>(Index(std::floor(fr)), rows() - 2);
  const double tx = fc - c0, ty = fr - r0;
  return (1 - ty) * ((1 - tx) * g(r0, c0) + tx * g(r0, c0 + 1)) +
         ty * ((1 - tx) * g(r0 + 1, c0) + tx * g(r0 + 1, c0 + 1));
}

bool World::contains(double x, double y) const {
  const double x1 = origin_.x() + (cols() - 1) * cell_size_;
  const double y1 = origin_.y() + (rows() - 1) * cell_size_;
  return x >= origin_.x() && x <= x1 && y >= origin_.y() && y <= y1;
}

bool World::in_nofly(double x, double y) const {
  for (const auto& poly : nofly_)
    if (poly.contains(Vec2(x, y))) return true;
  return false;
}

}  // namespace agplan
