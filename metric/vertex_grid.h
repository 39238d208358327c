// Uniform grid of vertex positions for the radius queries of the incremental
// trackers (which windows and curvature regions an edit reaches).
#pragma once

#include "metric/surface.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace msdm {

/// Radius queries are made a little larger than the regions they stand for
/// (the flood's inside test carries a relative margin of 1e-9, SPEC clip
/// quirks).
constexpr double kQueryReach = 1.0 + 1e-6;

inline bool same_box(const BoundingBox& a, const BoundingBox& b) { return a.min == b.min && a.max == b.max; }

/// Uniform grid of vertex positions for radius queries; cell lists are
/// doubly linked so that a move or a removal is O(1).
class VertexGrid {
 public:
  void build(const std::vector<Vec3>& points, const std::vector<char>& present, const BoundingBox& box,
             double cell) {
    origin_ = box.min;
    const Vec3 extent = box.max - box.min;
    // At most 2 cells per vertex (and ~4M): a query then walks cells held in
    // the caches. A grid much finer than the vertices (a coarse mesh, whose
    // windows hold a few vertices each) is mostly empty cells, and each
    // query's walk through them missed the caches (bimba: 1M cells for 8,857
    // vertices; a what-if's queries took a fifth of its time). Measured
    // (bimba simplify to 25 %, 1 thread): 32 cells per vertex 3.49-3.54 s,
    // 8: 3.39-3.44 s, 2: 3.22-3.30 s, 1: 3.22-3.24 s; the 112k dragon's
    // engine updates the same from 1 to 8.
    std::size_t n_present = 0;
    for (std::size_t v = 0; v < points.size(); ++v) n_present += present[v] != 0;
    const double volume_cells = std::min(4.0e6, std::max(4096.0, 2.0 * double(n_present)));
    double c = std::max(cell, 1e-300);
    for (;;) {
      for (int k = 0; k < 3; ++k) dims_[k] = std::max(1, int(std::ceil(extent[k] / c)) + 1);
      if (double(dims_[0]) * dims_[1] * dims_[2] <= volume_cells) break;
      c *= 1.5;
    }
    inv_cell_ = 1.0 / c;
    head_.assign(std::size_t(dims_[0]) * dims_[1] * dims_[2], -1);
    count_.assign(head_.size(), 0);
    next_.assign(points.size(), -1);
    prev_.assign(points.size(), -1);
    cell_.assign(points.size(), -1);
    for (std::size_t v = 0; v < points.size(); ++v)
      if (present[v]) insert(int(v), points[v]);
  }
  void insert(int v, const Vec3& p) {
    const int c = cell_of(p);
    cell_[v] = c;
    prev_[v] = -1;
    next_[v] = head_[c];
    if (head_[c] >= 0) prev_[head_[c]] = v;
    head_[c] = v;
    ++count_[c];
  }
  void erase(int v) {
    const int c = cell_[v];
    if (c < 0) return;
    if (prev_[v] >= 0) next_[prev_[v]] = next_[v];
    else head_[c] = next_[v];
    if (next_[v] >= 0) prev_[next_[v]] = prev_[v];
    --count_[c];
    cell_[v] = next_[v] = prev_[v] = -1;
  }
  bool contains(int v) const { return cell_[v] >= 0; }
  template <class F>
  void for_each_near(const Vec3& centre, double radius, const std::vector<Vec3>& points, F&& f) const {
    const double r2 = radius * radius;
    for_each_in_box(centre, centre, radius, [&](int v) {
      if ((points[v] - centre).squaredNorm() <= r2) f(v);
    });
  }

  /// f(v) for every vertex v that for_each_near(query(i), radius) gives for
  /// some i < n (once or more), `box` the queries' bounding box. Queries
  /// close together (what one edit reached) overlap almost wholly, so their
  /// cells are walked once for them all: a vertex farther than radius + rho
  /// from the box centre (rho: the farthest query from it), or farther than
  /// radius from the box, is near none of them, one within radius - rho of
  /// it near all (margins for the rounding of the norms), and the others are
  /// tested query by query, exactly as for_each_near() tests them. When the
  /// cells around them all hold more vertices than `own` (the candidates()
  /// of the queries, added up: scattered queries), each is answered alone.
  template <class Query, class F>
  void for_each_near_any(std::size_t n, Query&& query, const BoundingBox& box, double radius, std::size_t own,
                         const std::vector<Vec3>& points, F&& f) const {
    if (n == 0) return;
    if (n == 1 || candidates(box.min, box.max, radius) > own) {
      for (std::size_t i = 0; i < n; ++i) for_each_near(query(i), radius, points, f);
      return;
    }
    for_each_near_union(n, query, box, radius, points, f);
  }

  /// for_each_near_any()'s one walk of the cells for all the queries,
  /// whatever the cells hold (the caller knows they hold few).
  template <class Query, class F>
  void for_each_near_union(std::size_t n, Query&& query, const BoundingBox& box, double radius,
                           const std::vector<Vec3>& points, F&& f) const {
    if (n == 0) return;
    const Vec3 g = 0.5 * (box.min + box.max);
    double rho = 0.0;
    for (std::size_t i = 0; i < n; ++i) rho = std::max(rho, (query(i) - g).norm());
    const double r2 = radius * radius;
    const double far = (radius + rho) * (1.0 + 1e-9), far2 = far * far, beyond2 = r2 * (1.0 + 1e-9);
    const double inner = radius - rho - 1e-9 * (radius + rho), inner2 = inner > 0.0 ? inner * inner : -1.0;
    for_each_in_box(box.min, box.max, radius, [&](int v) {
      const Vec3& x = points[v];
      const double dg = (x - g).squaredNorm();
      if (dg > far2 || (x - x.cwiseMax(box.min).cwiseMin(box.max)).squaredNorm() > beyond2) return;
      if (dg <= inner2) {
        f(v);
        return;
      }
      for (std::size_t i = 0; i < n; ++i)
        if ((x - query(i)).squaredNorm() <= r2) {
          f(v);
          return;
        }
    });
  }

  /// How many vertices for_each_near(centre, radius) would test: those of
  /// the cells its box overlaps.
  std::size_t candidates(const Vec3& centre, double radius) const { return candidates(centre, centre, radius); }

  /// Every vertex of the cells that the box [lo - margin, hi + margin]
  /// overlaps (a superset of the vertices in it), and how many they are.
  template <class F>
  void for_each_in_box(const Vec3& lo, const Vec3& hi, double margin, F&& f) const {
    int a[3], b[3];
    cells_of(lo, hi, margin, a, b);
    for (int z = a[2]; z <= b[2]; ++z)
      for (int y = a[1]; y <= b[1]; ++y)
        for (int x = a[0]; x <= b[0]; ++x)
          for (int v = head_[(std::size_t(z) * dims_[1] + y) * dims_[0] + x]; v >= 0; v = next_[v]) f(v);
  }
  std::size_t candidates(const Vec3& lo, const Vec3& hi, double margin) const {
    int a[3], b[3];
    cells_of(lo, hi, margin, a, b);
    std::size_t n = 0;
    for (int z = a[2]; z <= b[2]; ++z)
      for (int y = a[1]; y <= b[1]; ++y)
        for (int x = a[0]; x <= b[0]; ++x) n += std::size_t(count_[(std::size_t(z) * dims_[1] + y) * dims_[0] + x]);
    return n;
  }

 private:
  void cells_of(const Vec3& lo, const Vec3& hi, double margin, int a[3], int b[3]) const {
    for (int k = 0; k < 3; ++k) {
      a[k] = clamp_index(k, (lo[k] - margin - origin_[k]) * inv_cell_);
      b[k] = clamp_index(k, (hi[k] + margin - origin_[k]) * inv_cell_);
    }
  }
  int clamp_index(int k, double t) const {
    if (!(t > 0.0)) return 0;
    if (t >= dims_[k] - 1) return dims_[k] - 1;
    return int(t);
  }
  int cell_of(const Vec3& p) const {
    const int x = clamp_index(0, (p[0] - origin_[0]) * inv_cell_);
    const int y = clamp_index(1, (p[1] - origin_[1]) * inv_cell_);
    const int z = clamp_index(2, (p[2] - origin_[2]) * inv_cell_);
    return int((std::size_t(z) * dims_[1] + y) * dims_[0] + x);
  }
  Vec3 origin_ = Vec3::Zero();
  double inv_cell_ = 1.0;
  int dims_[3] = {1, 1, 1};
  std::vector<int> head_, next_, prev_, cell_;
  std::vector<int> count_;  // vertices per cell
};

}  // namespace msdm
