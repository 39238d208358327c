// Closest points on a triangle surface (SPEC, MSDM2 step 1).
#pragma once

#include "metric/surface.h"

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

namespace msdm {

/// A point on a surface: its position, the triangle holding it and its
/// distance to the query.
struct SurfacePoint {
  Vec3 point = Vec3::Zero();
  int face = -1;
  double distance = 0.0;
};

/// Exact closest point of triangle (a, b, c) to p (Voronoi regions of the
/// vertices, edges and interior; degenerate triangles handled).
Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

/// Distances within tie_tolerance(dmin, absolute_tolerance) of the minimum
/// dmin count as ties (SPEC tie rule, "1e-12 relative"): 1e-12 * d plus an
/// absolute floor, 1e-14 * the bounding-box diagonal of the surface's vertices
/// by default (closest_point_tolerance), for queries on the surface where the
/// tied distances are rounding noise of the coordinates. Shared by every
/// closest-point search (ClosestPointIndex, DynamicClosestPoint) so that they
/// pick the same triangle.
inline double tie_tolerance(double d, double absolute_tolerance) { return 1e-12 * d + absolute_tolerance; }

/// The two search constants of a closest-point search over a surface.
struct ClosestPointTolerance {
  double absolute_tolerance = 0.0;  ///< tie floor: 1e-14 * diagonal of the vertices used by the triangles
  double slack = 0.0;               ///< search margin: 1e-12 * largest |coordinate| of those vertices
};

/// The constants ClosestPointIndex(points, triangles) uses, computed over the
/// triangles f with alive[f] != 0 (`alive` empty: all triangles). Isolated
/// vertices do not count. Throws Error when no triangle counts or one refers
/// to a vertex out of range.
ClosestPointTolerance closest_point_tolerance(const std::vector<Vec3>& points,
                                              const std::vector<std::array<int, 3>>& triangles,
                                              const std::vector<char>& alive = {});

namespace detail {

/// Exact point-triangle tests made by ClosestPointIndex::closest on the
/// calling thread since it started (the tests bound the work per query).
std::uint64_t closest_point_tests();

/// A triangle a closest-point search evaluated: its distance to the query,
/// its face index and its closest point (closest_point_on_triangle).
struct ClosestCandidate {
  double distance;
  int face;
  Vec3 point;
};

/// SPEC tie rule over the evaluated triangles: the lowest face index among the
/// candidates within tie_tolerance(best) of `best` (the minimum distance). The
/// search must have kept every triangle within that limit. No candidate in the
/// limit (non-finite query or coordinates): face -1, distance NaN, point = q.
inline SurfacePoint pick_tie_winner(const std::vector<ClosestCandidate>& candidates, double best,
                                    double absolute_tolerance, const Vec3& q) {
  const double limit = best + tie_tolerance(best, absolute_tolerance);
  const ClosestCandidate* win = nullptr;
  for (const ClosestCandidate& c : candidates)
    if (c.distance <= limit && (!win || c.face < win->face)) win = &c;
  SurfacePoint out;
  if (win) {
    out.point = win->point;
    out.face = win->face;
    out.distance = win->distance;
  } else {
    out.point = q;
    out.face = -1;
    out.distance = std::numeric_limits<double>::quiet_NaN();
  }
  return out;
}

}  // namespace detail

/// Closest-point queries against one surface: a tree of boxes over the
/// triangles (four children a node, the triangles in Morton order; bounding
/// spheres at the leaves; trees of cones from shared corners where boxes and
/// spheres prune badly: spikes left by vertices moved onto one point), exact
/// point-triangle distance on the candidates. Correct also where the nearest
/// vertex does not belong to the nearest triangle.
///
/// Tie rule (SPEC): among the triangles whose distance is within 1e-12
/// (relative) of the minimum, the one with the lowest face index wins.
class ClosestPointIndex {
 public:
  /// Built with `threads` threads (<= 0: all cores; the index is the same).
  ClosestPointIndex(const std::vector<Vec3>& points, const std::vector<std::array<int, 3>>& triangles,
                    int threads = 0);
  explicit ClosestPointIndex(const Surface& surface, int threads = 0);
  /// Same, with the given search constants instead of
  /// closest_point_tolerance(points, triangles) (e.g. those of a larger
  /// surface this one is a part of). Throws Error as the constructor above,
  /// and on a negative or non-finite tolerance or slack.
  ClosestPointIndex(const std::vector<Vec3>& points, const std::vector<std::array<int, 3>>& triangles,
                    const ClosestPointTolerance& tolerance, int threads = 0);
  ~ClosestPointIndex();
  ClosestPointIndex(ClosestPointIndex&&) noexcept;
  ClosestPointIndex& operator=(ClosestPointIndex&&) noexcept;

  /// Thread-safe.
  SurfacePoint closest(const Vec3& query) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// closest() for every query, in parallel (threads <= 0: all cores); the result
/// does not depend on the thread count. The queries are taken in `order` (the
/// queries' Surface's locality, say) or, when it is null or of another size,
/// in a Morton order made of them; no result depends on it.
std::vector<SurfacePoint> closest_points(const ClosestPointIndex& index, const std::vector<Vec3>& queries,
                                         int threads = 0, const std::vector<int>* order = nullptr);

}  // namespace msdm
