// Closest points on a surface that is being edited (SPEC, MSDM2 step 1, on a
// working mesh whose vertices move and whose edges collapse).
#pragma once

#include "metric/closest_point.h"

#include <array>
#include <memory>
#include <vector>

namespace msdm {

/// Closest-point queries against the live triangles of a surface under edit:
/// a uniform grid of cells, each listing the triangles whose bounding box
/// overlaps it (a triangle whose box spans more than 64 cells, only the cells
/// it may meet), updated face by face (remove_face / insert_face cost the
/// cells the triangle is listed in).
///
/// closest() gives bit for bit the answer of a ClosestPointIndex built over the
/// live triangles with the same ClosestPointTolerance (face indices kept): the
/// same winner by the SPEC tie rule (detail::pick_tie_winner: lowest face index
/// within tie_tolerance of the minimum), the same point
/// (closest_point_on_triangle) and the same distance.
///
/// `points` and `triangles` are the caller's arrays, kept by reference (they
/// must outlive this object); the caller edits them between calls:
///   - remove_face(f) while triangles[f] and its points still hold the geometry
///     that was indexed (call it for every face around a vertex before moving it);
///   - insert_face(f) once triangles[f] and its points hold the new geometry.
/// Moving a vertex = remove its faces, move it, insert them again; collapsing
/// a halfedge v0 -> v1 = remove the faces of v0, rewrite them to v1 (two of
/// them die), insert the survivors.
class DynamicClosestPoint {
 public:
  /// Indexes the triangles f with alive[f] != 0 (`alive` empty: every
  /// triangle). `absolute_tolerance` and `slack` are the tie floor and the
  /// search margin (closest_point_tolerance of the initial surface is the
  /// usual choice; they stay fixed while the surface changes). The grid's cell
  /// size is twice the lower quartile of the edge lengths of the indexed
  /// triangles (of positive length; enlarged so that the grid has at most
  /// max(4096, 4 x face count) cells); vertices that
  /// later leave the initial bounding box fall in its outer cells, which extend
  /// to infinity, so any geometry stays correct (only slower if far outside).
  /// Throws Error when `alive` is neither empty nor of the triangles' size, an
  /// indexed triangle refers to a vertex out of range, or a tolerance is
  /// negative or not finite.
  DynamicClosestPoint(const std::vector<Vec3>& points, const std::vector<std::array<int, 3>>& triangles,
                      const std::vector<char>& alive, double absolute_tolerance, double slack);
  ~DynamicClosestPoint();
  DynamicClosestPoint(DynamicClosestPoint&&) noexcept;
  DynamicClosestPoint& operator=(DynamicClosestPoint&&) noexcept;

  /// Takes face f out of the index. Throws Error if f is not indexed.
  void remove_face(int f);
  /// Indexes face f with the current triangles[f] and points (f may be beyond
  /// the faces seen so far: the triangle array may grow). Throws Error if f is
  /// already indexed, out of the triangle array, or refers to a vertex out of range.
  void insert_face(int f);
  /// True when face f is indexed.
  bool indexed(int f) const;
  /// Number of indexed faces.
  int face_count() const;
  /// The bounding box of face f as it was indexed (its geometry at
  /// insert_face). Throws Error if f is not indexed.
  void face_box(int f, Vec3& lo, Vec3& hi) const;

  /// For a wide face (its box covers more than 64 grid cells, and it is listed
  /// only in the cells it may meet: spikes from vertices piled at one point),
  /// its corners as indexed, and true; false for any other face. Throws Error
  /// if f is not indexed.
  bool wide_corners(int f, std::array<Vec3, 3>& corners) const;

  /// The closest point of the indexed triangles to q (SPEC tie rule). No
  /// indexed triangle, or non-finite q with no finite distance: face -1,
  /// distance NaN, point q. Thread-safe for concurrent queries (not
  /// concurrently with edits); no allocation once a thread's scratch is warm.
  SurfacePoint closest(const Vec3& q) const;

  double absolute_tolerance() const;
  double slack() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A fixed set of query points (say the reference's vertices), each with the
/// distance of its current closest point on a changing surface: answers which
/// of them could see their closest point change when triangles change inside
/// a box.
///
/// Query i can change only if some changed triangle lies within
/// d_i + tie_tolerance(d_i) of it, d_i being its current closest distance: a
/// triangle farther than that can neither be the current winner nor enter the
/// tie set of the new minimum (which a change can only move within that
/// range). affected() returns every i with
///     dist(queries[i], box) <= d_i + tie_tolerance(d_i) + slack   (times 1 + 1e-9)
/// which is therefore a superset, as long as the box holds both the old and
/// the new geometry of every changed triangle. A distance never set is
/// infinite: such a query is always affected.
class QueryGrid {
 public:
  /// `queries` is kept by reference and must not change. `cell_size` <= 0:
  /// chosen from the bounding box so that there are about as many cells as
  /// queries. Throws Error on a non-finite query point or tolerance.
  QueryGrid(const std::vector<Vec3>& queries, double absolute_tolerance, double slack, double cell_size = 0.0);
  ~QueryGrid();
  QueryGrid(QueryGrid&&) noexcept;
  QueryGrid& operator=(QueryGrid&&) noexcept;

  /// Records d as the current closest distance of query i (NaN counts as
  /// infinite). O(1).
  void set_distance(int i, double d);
  double distance(int i) const;

  /// Replaces `out` by the affected queries (ascending indices) for triangles
  /// changed inside the box [lo, hi]. Cost: the cells within D of the box, D
  /// the largest distance ever set below twice the cell size, plus one test
  /// per query whose distance exceeds twice the cell size (so pass a cell size
  /// above most distances). No allocation once `out` has grown.
  void affected(const Vec3& lo, const Vec3& hi, std::vector<int>& out) const;
  /// The same for one changed triangle `t` (its geometry before or after the
  /// change; call it for both): the queries within the radius above of the
  /// triangle itself, found in the cells near it (a spike's box holds many
  /// queries it is far from, and many cells). Corners that are not all
  /// finite: the answer for their box.
  void affected(const std::array<Vec3, 3>& t, std::vector<int>& out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace msdm
