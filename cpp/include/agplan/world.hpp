// The world a plan lives in: an elevation grid, the drivable mask, and no-fly polygons,
// with the distance fields the optimiser needs precomputed once (docs/discretisation.md).
#pragma once

#include "agplan/types.hpp"

#include <vector>

namespace agplan {

struct Polygon {
  std::vector<Vec2> vertices;  // implicitly closed
  bool contains(const Vec2& p) const;  // even-odd rule
};

// A no-fly polygon that is a regular polygon inscribed in this circle (e.g. the paper's
// cylinders); the circle contains the polygon, so distances to it are conservative.
struct Circle {
  Vec2 centre{0, 0};
  double radius = 0;
};

class World {
 public:
  // Throws std::invalid_argument naming the field on bad input.
  World(GridD elevation, GridB drivable, double cell_size, Vec2 origin,
        std::vector<Polygon> nofly);

  Index rows() const { return elevation_.rows(); }
  Index cols() const { return elevation_.cols(); }
  double cell_size() const { return cell_size_; }
  const Vec2& origin() const { return origin_; }
  const GridD& elevation() const { return elevation_; }
  const GridB& drivable() const { return drivable_; }
  const std::vector<Polygon>& nofly() const { return nofly_; }

  // Distance (m) from each cell centre to the nearest non-drivable cell centre; outside the
  // map counts as non-drivable.
  const GridD& edt() const { return edt_; }
  // Signed distance (m) to the no-fly zones: + outside, - inside; 1e6 when there are none.
  const GridD& sdf() const { return sdf_; }
  // Float copies for the vectorised kernel.
  const GridF& elevation_f() const { return elevation_f_; }
  const GridF& edt_f() const { return edt_f_; }
  const GridF& sdf_f() const { return sdf_f_; }

  // The circles of the no-fly zones when every zone is circular (vertex radii within 2%),
  // else empty with nofly_circular() false: the float kernel then uses the SDF grid.
  const std::vector<Circle>& nofly_circles() const { return nofly_circles_; }
  bool nofly_circular() const { return nofly_circular_; }

  double height(double x, double y) const { return bilinear(elevation_, x, y); }
  double clearance(double x, double y) const { return bilinear(edt_, x, y); }
  double nofly_distance(double x, double y) const { return bilinear(sdf_, x, y); }
  bool contains(double x, double y) const;
  bool in_nofly(double x, double y) const;
  double bilinear(const GridD& g, double x, double y) const;

 private:
  GridD elevation_;
  GridB drivable_;
  double cell_size_;
  Vec2 origin_;
  std::vector<Polygon> nofly_;
  GridD edt_, sdf_;
  GridF elevation_f_, edt_f_, sdf_f_;
  std::vector<Circle> nofly_circles_;
  bool nofly_circular_ = true;
};

// Exact Euclidean distance transform (Felzenszwalb & Huttenlocher): for every cell, the
// distance in cells to the nearest cell where `feature` is true (inf when there is none).
GridD distance_transform(const GridB& feature);

}  // namespace agplan
