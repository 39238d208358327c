// Closest points on a surface under edit (SPEC, MSDM2 step 1).
//
// Grid. Cells of side h over the bounding box of the initial surface, indexed
// (i, j, k) in [0, n) per axis; the outer layer of cells extends to infinity
// (cell 0 covers (-inf, o + h), cell n-1 covers [o + (n-1) h, +inf)), so any
// later position belongs to exactly one cell. A triangle is listed in every
// cell of its cell range R_t (the cells of its bounding box's corners and all
// between).
//
// Query q, in cell c. The cells are visited by shells of Chebyshev radius
// r = 0, 1, 2, ... around c. A triangle met in several cells is evaluated once,
// in its canonical cell clamp(c, R_t) (per axis, the index of R_t nearest c):
// that cell lies in the first shell that meets R_t, and it is the cell of R_t
// nearest to q (moving a cell index towards c never increases the distance
// from q, which lies in cell c), so its distance to q bounds the triangle's.
// A cell farther than the current reach
//     reach = (best + tie_tolerance(best)) (1 + 1e-9) + slack + margin
// is skipped: its canonical triangles are all beyond reach. After shell r, the
// cells not yet visited lie beyond one of the six planes bounding the visited
// block; once the nearest of those planes is beyond reach, no unvisited
// triangle can be within the tie tolerance of the minimum and the search
// stops. `margin` absorbs the rounding of the cell boundaries.
//
// Every triangle within best + tie_tolerance(best) of q is thus evaluated with
// closest_point_on_triangle, exactly as ClosestPointIndex does, and the tie
// rule is the same function (detail::pick_tie_winner) over the same set, so
// the answers agree bit for bit.
//
// Wide faces. A face whose cell range spans more than kWideCells cells (a
// spike from vertices piled at one point to the rest of the surface: its box
// covers much of the grid though the face itself passes few cells) is listed
// only in the cells of its range that it may meet: those whose box, clipped
// to the face's box, has its centre within its half-diagonal of the face (a
// superset of the cells the face meets), found by halving the range. Such a
// face is evaluated in the first of its cells the query visits (a per-thread
// stamp per face), not in a canonical cell. The search stays exact: the
// face's closest point to q lies in a cell the face meets, whose distance to
// q bounds the face's, so every wide face within reach is met in a cell the
// walk visits.
//
// Far queries. A query far from the surface (outside the grid, or in a large
// empty region) would walk many empty shells. After kShellBudget cells the
// walk restarts best first over blocks of kBlock^3 cells instead: every
// non-empty block (each block counts the face entries of its cells) in order
// of its distance to q, its cells pruned as above, until the next block is
// beyond reach. The canonical-cell rule needs no visiting order (a face is
// evaluated in its canonical cell, whose distance to q bounds the face's), so
// both walks evaluate the same faces and give the same answer.
#include "metric/dynamic_closest_point.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

namespace msdm {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kBlock = 4;                 // cells per block side (far-query walk)
constexpr std::int64_t kShellBudget = 1024;  // cells the shell walk visits before the block walk
constexpr std::int64_t kWideCells = 64;      // a face of a larger cell range is listed where it passes
constexpr unsigned kWide = 64u;              // Entry::ends of a wide face (bits 0-5: range ends)

using Candidate = detail::ClosestCandidate;

void check_tolerance(double absolute_tolerance, double slack, const char* who) {
  if (!(absolute_tolerance >= 0.0 && absolute_tolerance < kInf && slack >= 0.0 && slack < kInf))
    throw Error(std::string(who) + ": the tolerance and the slack must be finite and non-negative");
}

// Per-axis distance from x to the interval [a, b] (a may be -inf, b +inf).
inline double interval_distance(double x, double a, double b) {
  if (x < a) return a - x;
  if (x > b) return x - b;
  return 0.0;
}

// Squared distance from q to the box [lo, hi].
inline double box_distance2(const Vec3& q, const double lo[3], const double hi[3]) {
  double s = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double d = interval_distance(q[k], lo[k], hi[k]);
    s += d * d;
  }
  return s;
}

// A block of cells: [lo[k], hi[k]] on each axis k.
struct CellBlock {
  int lo[3], hi[3];
};

// Calls emit(x, y, z) for every cell of the block `all` that may lie within
// `grow` of triangle t (a superset of those cells): a block is dropped when
// its centre is farther from t than its half-diagonal plus grow (rounded up:
// times 1 + 1e-9, plus `margin`), else halved along its longest side, down to
// single cells. bounds(k, i0, i1, x0, x1) gives the extent [x0, x1] of cells
// i0..i1 on axis k (finite: the caller clips outer cells). `stack` is scratch.
template <class Bounds, class Emit>
void cells_near_triangle(const CellBlock& all, const std::array<Vec3, 3>& t, double grow, double margin,
                         Bounds bounds, std::vector<CellBlock>& stack, Emit emit) {
  stack.assign(1, all);
  while (!stack.empty()) {
    const CellBlock k = stack.back();
    stack.pop_back();
    Vec3 centre;
    double half2 = 0.0;
    for (int i = 0; i < 3; ++i) {
      double x0, x1;
      bounds(i, k.lo[i], k.hi[i], x0, x1);
      centre[i] = 0.5 * (x0 + x1);
      half2 += 0.25 * (x1 - x0) * (x1 - x0);
    }
    const double reach = (std::sqrt(half2) + grow) * (1.0 + 1e-9) + margin;
    if (!((centre - closest_point_on_triangle(centre, t[0], t[1], t[2])).squaredNorm() <= reach * reach)) continue;
    int axis = 0;
    for (int i = 1; i < 3; ++i)
      if (k.hi[i] - k.lo[i] > k.hi[axis] - k.lo[axis]) axis = i;
    if (k.hi[axis] == k.lo[axis]) {  // one cell
      emit(k.lo[0], k.lo[1], k.lo[2]);
      continue;
    }
    const int mid = (k.lo[axis] + k.hi[axis]) / 2;
    CellBlock low = k, high = k;
    low.hi[axis] = mid;
    high.lo[axis] = mid + 1;
    stack.push_back(high);
    stack.push_back(low);
  }
}

}  // namespace

// ------------------------------------------------------------------ grid

struct DynamicClosestPoint::Impl {
  // A face as indexed: its bounding box and its cell range.
  struct FaceBox {
    double lo[3], hi[3];
    int cell_lo[3], cell_hi[3];
    int wide = -1;  // a wide face: its cells and corners in wides[wide]
  };

  const std::vector<Vec3>& points;
  const std::vector<std::array<int, 3>>& triangles;
  double absolute_tolerance = 0.0;
  double slack = 0.0;
  double margin = 0.0;  // rounding of cell boundaries (see the file comment)

  Vec3 origin = Vec3::Zero();
  double h = 1.0, inv_h = 1.0;
  int n[3] = {1, 1, 1};
  std::vector<std::int32_t> cell_bucket;  // per cell: index in `buckets`, or -1
  // A face listed in a cell, with 6 bits telling whether the cell is at the
  // low (bit k) or high (bit 3 + k) end of the face's cell range on axis k:
  // clamp(c, R_t) == cell exactly when, on every axis, c_k == x_k, or c_k < x_k
  // and the cell is at the low end, or c_k > x_k and it is at the high end.
  // The canonical test thus reads nothing but the entry.
  struct Entry {
    int face;
    unsigned ends;
  };
  std::vector<std::vector<Entry>> buckets;  // faces listed in a cell (any order)
  int nb[3] = {1, 1, 1};                  // blocks of kBlock^3 cells per axis
  std::vector<std::int32_t> block_count;  // face entries in the block's cells

  struct Wide {
    std::vector<std::int64_t> cells;  // the cells listing the face (ascending)
    Vec3 corners[3];                  // its geometry as indexed
  };
  std::vector<Wide> wides;
  std::vector<int> wide_free;  // unused entries of wides
  std::vector<FaceBox> boxes;    // per face (valid where indexed)
  std::vector<char> is_indexed;  // per face
  std::vector<int> live;         // indexed faces (any order), for scans
  std::vector<int> live_pos;     // per face: position in `live`

  Impl(const std::vector<Vec3>& p, const std::vector<std::array<int, 3>>& t) : points(p), triangles(t) {}

  int cell_coord(double x, int k) const {
    const double t = (x - origin[k]) * inv_h;
    if (!(t > 0.0)) return 0;  // also NaN
    if (!(t < double(n[k]))) return n[k] - 1;
    return std::min(int(t), n[k] - 1);
  }
  // Boundaries of cell index i on axis k (outer cells unbounded).
  double cell_lower(int i, int k) const { return i == 0 ? -kInf : origin[k] + double(i) * h; }
  double cell_upper(int i, int k) const { return i == n[k] - 1 ? kInf : origin[k] + double(i + 1) * h; }
  std::int64_t cell_index(int i, int j, int k) const { return (std::int64_t(k) * n[1] + j) * n[0] + i; }
  std::int64_t block_of(int i, int j, int k) const {
    return (std::int64_t(k / kBlock) * nb[1] + j / kBlock) * nb[0] + i / kBlock;
  }

  void check_face(int f) const {
    const int nv = int(points.size());
    for (int k = 0; k < 3; ++k) {
      const int v = triangles[f][k];
      if (v < 0 || v >= nv)
        throw Error("dynamic closest point: face " + std::to_string(f) + " refers to vertex " + std::to_string(v) +
                    ", out of range (" + std::to_string(nv) + " vertices)");
    }
  }

  void insert(int f);
  void remove(int f);
  void add_entry(std::int64_t cell, int x, int y, int z, int f, unsigned ends);
  std::vector<CellBlock> block_stack;  // wide_cells_of's
  void wide_cells_of(int f, const int lo[3], const int hi[3], std::vector<std::int64_t>& out);
  double reach(double best) const {
    if (!(best < kInf)) return kInf;
    return (best + tie_tolerance(best, absolute_tolerance)) * (1.0 + 1e-9) + slack + margin;
  }
  // Exact evaluation of face f, keeping it as a candidate when it may end
  // within the tie tolerance (best only decreases: best + tol(best) bounds
  // the final limit from above).
  void evaluate(int f, const Vec3& q, double& best, std::vector<Candidate>& candidates) const {
    const std::array<int, 3>& t = triangles[f];
    const Vec3 p = closest_point_on_triangle(q, points[t[0]], points[t[1]], points[t[2]]);
    const double d = (q - p).norm();
    if (d < best) best = d;
    if (d <= best + tie_tolerance(best, absolute_tolerance)) candidates.push_back({d, f, p});
  }
  // Per-thread scratch of a query.
  struct Scratch {
    std::vector<Candidate> candidates;
    std::vector<std::pair<double, std::int64_t>> blocks;  // (squared distance, block), a heap
    std::vector<std::uint32_t> seen;  // per face: the query that evaluated it (wide faces)
    std::uint32_t query = 0;
  };
  // A new stamp for the wide faces a walk evaluates.
  void begin_walk(Scratch& scratch) const {
    if (scratch.seen.size() < boxes.size()) scratch.seen.resize(boxes.size(), 0);
    if (++scratch.query == 0) {  // wrapped: no old stamp may match a later walk
      std::fill(scratch.seen.begin(), scratch.seen.end(), 0u);
      scratch.query = 1;
    }
  }
  // Evaluates the faces whose canonical cell for query cell c is (x, y, z).
  void visit_cell(int x, int y, int z, const Vec3& q, const int c[3], double& best, double& r,
                  Scratch& scratch) const {
    const std::int32_t slot = cell_bucket[cell_index(x, y, z)];
    if (slot < 0) return;
    // The ends this cell must be at, for a face to have it as canonical cell.
    const int at[3] = {x, y, z};
    unsigned need = 0;
    for (int k = 0; k < 3; ++k) need |= (c[k] < at[k] ? 1u << k : 0u) | (c[k] > at[k] ? 8u << k : 0u);
    for (const Entry& e : buckets[slot]) {
      const int f = e.face;
      if (e.ends & kWide) {
        if (scratch.seen[f] == scratch.query) continue;
        scratch.seen[f] = scratch.query;
      } else if ((e.ends & need) != need) {
        continue;
      }
      const FaceBox& b = boxes[f];
      if (r < kInf && box_distance2(q, b.lo, b.hi) > r * r) continue;
      evaluate(f, q, best, scratch.candidates);
      r = reach(best);
    }
  }
  double axis_gap(const Vec3& q, int i, int k) const {
    return interval_distance(q[k], cell_lower(i, k), cell_upper(i, k));
  }
  SurfacePoint scan(const Vec3& q, std::vector<Candidate>& candidates) const;
  SurfacePoint block_search(const Vec3& q, const int c[3], Scratch& scratch) const;
  SurfacePoint search(const Vec3& q, Scratch& scratch) const;
};

void DynamicClosestPoint::Impl::insert(int f) {
  if (f < 0 || f >= int(triangles.size()))
    throw Error("dynamic closest point: face " + std::to_string(f) + " is not in the triangle array (" +
                std::to_string(triangles.size()) + " faces)");
  if (f >= int(is_indexed.size())) {
    boxes.resize(triangles.size());
    is_indexed.resize(triangles.size(), 0);
    live_pos.resize(triangles.size(), -1);
  }
  if (is_indexed[f]) throw Error("dynamic closest point: face " + std::to_string(f) + " is already indexed");
  check_face(f);
  FaceBox& b = boxes[f];
  const std::array<int, 3>& t = triangles[f];
  for (int k = 0; k < 3; ++k) {
    const double x0 = points[t[0]][k], x1 = points[t[1]][k], x2 = points[t[2]][k];
    b.lo[k] = std::min({x0, x1, x2});
    b.hi[k] = std::max({x0, x1, x2});
    b.cell_lo[k] = cell_coord(b.lo[k], k);
    b.cell_hi[k] = std::max(b.cell_lo[k], cell_coord(b.hi[k], k));  // NaN coordinates: one cell
  }
  std::int64_t range = 1;
  bool finite = true;
  for (int k = 0; k < 3; ++k) {
    range *= b.cell_hi[k] - b.cell_lo[k] + 1;
    finite = finite && std::isfinite(b.lo[k]) && std::isfinite(b.hi[k]);
  }
  b.wide = -1;
  if (range > kWideCells && finite) {
    if (wide_free.empty()) {
      wide_free.push_back(int(wides.size()));
      wides.emplace_back();
    }
    b.wide = wide_free.back();
    wide_free.pop_back();
    Wide& w = wides[b.wide];
    for (int k = 0; k < 3; ++k) w.corners[k] = points[t[k]];
    std::vector<std::int64_t>& cells = w.cells;
    wide_cells_of(f, b.cell_lo, b.cell_hi, cells);
    for (std::int64_t cell : cells) {
      const int x = int(cell % n[0]), y = int((cell / n[0]) % n[1]), z = int(cell / (std::int64_t(n[0]) * n[1]));
      add_entry(cell, x, y, z, f, kWide);
    }
  } else {
    for (int z = b.cell_lo[2]; z <= b.cell_hi[2]; ++z)
      for (int y = b.cell_lo[1]; y <= b.cell_hi[1]; ++y)
        for (int x = b.cell_lo[0]; x <= b.cell_hi[0]; ++x) {
          const int at[3] = {x, y, z};
          unsigned ends = 0;
          for (int k = 0; k < 3; ++k)
            ends |= (at[k] == b.cell_lo[k] ? 1u << k : 0u) | (at[k] == b.cell_hi[k] ? 8u << k : 0u);
          add_entry(cell_index(x, y, z), x, y, z, f, ends);
        }
  }
  is_indexed[f] = 1;
  live_pos[f] = int(live.size());
  live.push_back(f);
}

void DynamicClosestPoint::Impl::add_entry(std::int64_t cell, int x, int y, int z, int f, unsigned ends) {
  std::int32_t& slot = cell_bucket[cell];
  if (slot < 0) {
    slot = std::int32_t(buckets.size());
    buckets.emplace_back();
  }
  buckets[slot].push_back({f, ends});
  ++block_count[block_of(x, y, z)];
}

// The cells of [lo, hi] (cell indices) that wide face f may meet (file
// comment; cells_near_triangle with no growth, the cells clipped to the
// face's box), ascending.
void DynamicClosestPoint::Impl::wide_cells_of(int f, const int lo[3], const int hi[3],
                                              std::vector<std::int64_t>& out) {
  out.clear();
  const FaceBox& b = boxes[f];
  const std::array<int, 3>& t = triangles[f];
  const std::array<Vec3, 3> corners = {points[t[0]], points[t[1]], points[t[2]]};
  // The cells' extents clipped to the face's box (finite: the face's is).
  auto bounds = [&](int k, int i0, int i1, double& x0, double& x1) {
    x0 = std::max(cell_lower(i0, k), b.lo[k]);
    x1 = std::min(cell_upper(i1, k), b.hi[k]);
  };
  cells_near_triangle(CellBlock{{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}}, corners, 0.0, margin, bounds,
                      block_stack, [&](int x, int y, int z) { out.push_back(cell_index(x, y, z)); });
  std::sort(out.begin(), out.end());
}

void DynamicClosestPoint::Impl::remove(int f) {
  if (f < 0 || f >= int(is_indexed.size()) || !is_indexed[f])
    throw Error("dynamic closest point: face " + std::to_string(f) + " is not indexed");
  FaceBox& b = boxes[f];
  auto drop = [&](int x, int y, int z) {
    std::vector<Entry>& list = buckets[cell_bucket[cell_index(x, y, z)]];
    auto it = std::find_if(list.begin(), list.end(), [f](const Entry& e) { return e.face == f; });
    *it = list.back();  // present: inserted in the same cells
    list.pop_back();
    --block_count[block_of(x, y, z)];
  };
  if (b.wide >= 0) {
    for (std::int64_t cell : wides[b.wide].cells)
      drop(int(cell % n[0]), int((cell / n[0]) % n[1]), int(cell / (std::int64_t(n[0]) * n[1])));
    wides[b.wide].cells.clear();
    wide_free.push_back(b.wide);
    b.wide = -1;
  } else {
    for (int z = b.cell_lo[2]; z <= b.cell_hi[2]; ++z)
      for (int y = b.cell_lo[1]; y <= b.cell_hi[1]; ++y)
        for (int x = b.cell_lo[0]; x <= b.cell_hi[0]; ++x) drop(x, y, z);
  }
  is_indexed[f] = 0;
  const int pos = live_pos[f];
  live[pos] = live.back();
  live_pos[live[pos]] = pos;
  live.pop_back();
  live_pos[f] = -1;
}

SurfacePoint DynamicClosestPoint::Impl::scan(const Vec3& q, std::vector<Candidate>& candidates) const {
  candidates.clear();
  double best = kInf;
  double r = reach(best);
  for (int f : live) {
    if (r < kInf && box_distance2(q, boxes[f].lo, boxes[f].hi) > r * r) continue;
    evaluate(f, q, best, candidates);
    r = reach(best);
  }
  return detail::pick_tie_winner(candidates, best, absolute_tolerance, q);
}

SurfacePoint DynamicClosestPoint::Impl::block_search(const Vec3& q, const int c[3], Scratch& scratch) const {
  std::vector<Candidate>& candidates = scratch.candidates;
  auto& heap = scratch.blocks;
  candidates.clear();
  heap.clear();
  begin_walk(scratch);  // the shell walk's evaluations are dropped: wide faces are met anew
  for (int bz = 0; bz < nb[2]; ++bz)
    for (int by = 0; by < nb[1]; ++by)
      for (int bx = 0; bx < nb[0]; ++bx) {
        const std::int64_t b = (std::int64_t(bz) * nb[1] + by) * nb[0] + bx;
        if (block_count[b] == 0) continue;
        const int first[3] = {bx * kBlock, by * kBlock, bz * kBlock};
        double d2 = 0.0;
        for (int k = 0; k < 3; ++k) {
          const int last = std::min(n[k], first[k] + kBlock) - 1;
          const double g = interval_distance(q[k], cell_lower(first[k], k), cell_upper(last, k));
          d2 += g * g;
        }
        heap.push_back({d2, b});
      }
  auto nearer = [](const auto& a, const auto& b) { return a.first > b.first || (a.first == b.first && a.second > b.second); };
  std::make_heap(heap.begin(), heap.end(), nearer);
  double best = kInf, r = kInf;
  while (!heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), nearer);
    const auto [d2, b] = heap.back();
    heap.pop_back();
    if (r < kInf && d2 > r * r) break;  // every later block is farther
    const int bx = int(b % nb[0]), by = int((b / nb[0]) % nb[1]), bz = int(b / (std::int64_t(nb[0]) * nb[1]));
    for (int z = bz * kBlock; z < std::min(n[2], (bz + 1) * kBlock); ++z) {
      const double gz = axis_gap(q, z, 2);
      if (gz * gz > r * r) continue;
      for (int y = by * kBlock; y < std::min(n[1], (by + 1) * kBlock); ++y) {
        const double gy = axis_gap(q, y, 1);
        const double gyz = gy * gy + gz * gz;
        if (gyz > r * r) continue;
        for (int x = bx * kBlock; x < std::min(n[0], (bx + 1) * kBlock); ++x) {
          const double gx = axis_gap(q, x, 0);
          if (gyz + gx * gx > r * r) continue;
          visit_cell(x, y, z, q, c, best, r, scratch);
        }
      }
    }
  }
  return detail::pick_tie_winner(candidates, best, absolute_tolerance, q);
}

SurfacePoint DynamicClosestPoint::Impl::search(const Vec3& q, Scratch& scratch) const {
  std::vector<Candidate>& candidates = scratch.candidates;
  if (!q.allFinite() || live.empty()) return scan(q, candidates);
  candidates.clear();
  begin_walk(scratch);
  const int c[3] = {cell_coord(q[0], 0), cell_coord(q[1], 1), cell_coord(q[2], 2)};
  std::int64_t visited = 0;
  double best = kInf;
  double r = kInf;
  for (int shell = 0;; ++shell) {
    const int x0 = std::max(0, c[0] - shell), x1 = std::min(n[0] - 1, c[0] + shell);
    const int y0 = std::max(0, c[1] - shell), y1 = std::min(n[1] - 1, c[1] + shell);
    const int z0 = std::max(0, c[2] - shell), z1 = std::min(n[2] - 1, c[2] + shell);
    for (int x = x0; x <= x1; ++x) {
      const double gx = axis_gap(q, x, 0);
      if (gx * gx > r * r) continue;
      const bool x_on = (x == c[0] - shell || x == c[0] + shell);
      for (int y = y0; y <= y1; ++y) {
        const double gy = axis_gap(q, y, 1);
        const double gxy = gx * gx + gy * gy;
        if (gxy > r * r) continue;
        const bool xy_on = x_on || y == c[1] - shell || y == c[1] + shell;
        // On the shell: every z if x or y is on it, else the two caps only.
        const int step = xy_on ? 1 : std::max(1, 2 * shell);
        for (int z = xy_on ? z0 : c[2] - shell; z <= z1; z += step) {
          if (z < z0) continue;
          ++visited;
          const double gz = axis_gap(q, z, 2);
          if (gxy + gz * gz > r * r) continue;
          visit_cell(x, y, z, q, c, best, r, scratch);
        }
      }
    }
    // Nearest plane bounding the unvisited cells.
    double bound = kInf;
    for (int k = 0; k < 3; ++k) {
      if (c[k] + shell + 1 <= n[k] - 1) bound = std::min(bound, std::max(0.0, cell_lower(c[k] + shell + 1, k) - q[k]));
      if (c[k] - shell - 1 >= 0) bound = std::min(bound, std::max(0.0, q[k] - cell_upper(c[k] - shell - 1, k)));
    }
    if (bound == kInf) break;  // the whole grid is visited
    if (r < kInf && bound > r) break;
    if (visited > kShellBudget) return block_search(q, c, scratch);
  }
  return detail::pick_tie_winner(candidates, best, absolute_tolerance, q);
}

DynamicClosestPoint::DynamicClosestPoint(const std::vector<Vec3>& points,
                                         const std::vector<std::array<int, 3>>& triangles,
                                         const std::vector<char>& alive, double absolute_tolerance, double slack)
    : impl_(std::make_unique<Impl>(points, triangles)) {
  check_tolerance(absolute_tolerance, slack, "dynamic closest point");
  if (!alive.empty() && alive.size() != triangles.size())
    throw Error("dynamic closest point: " + std::to_string(alive.size()) + " alive flags for " +
                std::to_string(triangles.size()) + " faces");
  Impl& m = *impl_;
  m.absolute_tolerance = absolute_tolerance;
  m.slack = slack;
  const int nf = int(triangles.size());
  m.boxes.resize(nf);
  m.is_indexed.assign(nf, 0);
  m.live_pos.assign(nf, -1);

  // Bounding box and lower quartile of the edge lengths of the indexed
  // triangles (of their edges of positive finite length): the mean would
  // follow spikes from vertices piled at one point, and cells that wide list
  // every face in a few cells; the median still follows them where a third
  // of the vertices are piled.
  Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);
  std::vector<double> edges;
  edges.reserve(3 * std::size_t(nf));
  std::int64_t count = 0;
  for (int f = 0; f < nf; ++f) {
    if (!alive.empty() && !alive[f]) continue;
    m.check_face(f);
    const std::array<int, 3>& t = triangles[f];
    for (int k = 0; k < 3; ++k) {
      const Vec3& p = points[t[k]];
      if (!p.allFinite()) continue;
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      const double e = (points[t[(k + 1) % 3]] - p).norm();
      if (e > 0.0 && e < kInf) edges.push_back(e);
    }
    ++count;
  }
  if (!(lo[0] <= hi[0])) {  // no finite indexed vertex: the finite points, or the unit cube
    for (const Vec3& p : points)
      if (p.allFinite()) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    if (!(lo[0] <= hi[0])) lo = Vec3::Zero(), hi = Vec3::Ones();
  }
  const Vec3 extent = hi - lo;
  double h = 0.0;
  if (!edges.empty()) {
    auto middle = edges.begin() + std::ptrdiff_t(edges.size() / 4);
    std::nth_element(edges.begin(), middle, edges.end());
    h = 2.0 * *middle;
  }
  if (!(h > 0.0 && h < kInf)) h = extent.maxCoeff();
  if (!(h > 0.0 && h < kInf)) h = 1.0;
  const double max_cells = std::max(4096.0, 4.0 * double(count));
  auto cells_for = [&](double s) {
    double total = 1.0;
    for (int k = 0; k < 3; ++k) total *= std::max(1.0, std::ceil(extent[k] / s));
    return total;
  };
  while (cells_for(h) > max_cells) h *= 1.25;
  m.origin = lo;
  m.h = h;
  m.inv_h = 1.0 / h;
  for (int k = 0; k < 3; ++k) m.n[k] = int(std::max(1.0, std::ceil(extent[k] / h)));
  // Cell boundaries o + i h carry a rounding error of a few ulp of their
  // magnitude; 1e-12 of it covers that many times over.
  const double magnitude = std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff()) + h;
  m.margin = 1e-12 * magnitude;
  m.cell_bucket.assign(std::size_t(m.n[0]) * m.n[1] * m.n[2], -1);
  for (int k = 0; k < 3; ++k) m.nb[k] = (m.n[k] + kBlock - 1) / kBlock;
  m.block_count.assign(std::size_t(m.nb[0]) * m.nb[1] * m.nb[2], 0);
  m.live.reserve(count);
  for (int f = 0; f < nf; ++f)
    if (alive.empty() || alive[f]) m.insert(f);
}

DynamicClosestPoint::~DynamicClosestPoint() = default;
DynamicClosestPoint::DynamicClosestPoint(DynamicClosestPoint&&) noexcept = default;
DynamicClosestPoint& DynamicClosestPoint::operator=(DynamicClosestPoint&&) noexcept = default;

void DynamicClosestPoint::remove_face(int f) { impl_->remove(f); }
void DynamicClosestPoint::insert_face(int f) { impl_->insert(f); }
bool DynamicClosestPoint::indexed(int f) const {
  return f >= 0 && f < int(impl_->is_indexed.size()) && impl_->is_indexed[f];
}
int DynamicClosestPoint::face_count() const { return int(impl_->live.size()); }
bool DynamicClosestPoint::wide_corners(int f, std::array<Vec3, 3>& corners) const {
  if (!indexed(f)) throw Error("dynamic closest point: face " + std::to_string(f) + " is not indexed");
  const Impl::FaceBox& b = impl_->boxes[f];
  if (b.wide < 0) return false;
  for (int k = 0; k < 3; ++k) corners[k] = impl_->wides[b.wide].corners[k];
  return true;
}
void DynamicClosestPoint::face_box(int f, Vec3& lo, Vec3& hi) const {
  if (!indexed(f)) throw Error("dynamic closest point: face " + std::to_string(f) + " is not indexed");
  const Impl::FaceBox& b = impl_->boxes[f];
  lo = Vec3(b.lo[0], b.lo[1], b.lo[2]);
  hi = Vec3(b.hi[0], b.hi[1], b.hi[2]);
}
double DynamicClosestPoint::absolute_tolerance() const { return impl_->absolute_tolerance; }
double DynamicClosestPoint::slack() const { return impl_->slack; }

SurfacePoint DynamicClosestPoint::closest(const Vec3& q) const {
  // One scratch buffer per thread: no allocation per query once warm.
  thread_local Impl::Scratch scratch;
  return impl_->search(q, scratch);
}

// ------------------------------------------------------------------ query grid

struct QueryGrid::Impl {
  const std::vector<Vec3>& queries;
  double absolute_tolerance = 0.0;
  double slack = 0.0;
  double margin = 0.0;               // rounding of the cell boundaries
  Vec3 origin = Vec3::Zero();
  double h = 1.0, inv_h = 1.0;
  int n[3] = {1, 1, 1};
  double near_limit = 0.0;           // queries with a larger distance are tested one by one
  double near_max = 0.0;             // largest distance ever set on a near query (an upper bound)
  // The queries in cell order (CSR: cell c holds slots cell_begin[c] ..
  // cell_begin[c+1]-1), with their position and distance stored by slot so
  // that a cell's tests read contiguous memory.
  std::vector<int> cell_begin;
  std::vector<int> slot_query;
  std::vector<Vec3> slot_point;
  std::vector<double> slot_distance;
  std::vector<int> slot_of;          // per query
  std::vector<double> cell_max;      // per cell: largest distance of its near queries (-1: none)
  std::vector<int> far;              // queries with distance > near_limit
  std::vector<int> far_pos;          // per query: position in `far`, or -1

  explicit Impl(const std::vector<Vec3>& q) : queries(q) {}

  int cell_coord(double x, int k) const {
    const double t = (x - origin[k]) * inv_h;
    if (!(t > 0.0)) return 0;
    if (!(t < double(n[k]))) return n[k] - 1;
    return std::min(int(t), n[k] - 1);
  }
  // Radius around a query of distance d within which a changed triangle may
  // change its closest point (class comment).
  double radius(double d) const { return (d + tie_tolerance(d, absolute_tolerance) + slack) * (1.0 + 1e-9); }
  bool hit(int slot, const double lo[3], const double hi[3]) const {
    const double d = slot_distance[slot];
    if (!(d < kInf)) return true;
    const double r = radius(d);
    return box_distance2(slot_point[slot], lo, hi) <= r * r;
  }
  void recompute_cell_max(std::int64_t c) {
    double m = -1.0;
    for (int j = cell_begin[c]; j < cell_begin[c + 1]; ++j)
      if (far_pos[slot_query[j]] < 0) m = std::max(m, slot_distance[j]);
    cell_max[c] = m;
  }
  std::int64_t cell_of_slot(int slot) const {
    return std::int64_t(std::upper_bound(cell_begin.begin(), cell_begin.end(), slot) - cell_begin.begin()) - 1;
  }
};

QueryGrid::QueryGrid(const std::vector<Vec3>& queries, double absolute_tolerance, double slack, double cell_size)
    : impl_(std::make_unique<Impl>(queries)) {
  check_tolerance(absolute_tolerance, slack, "query grid");
  Impl& m = *impl_;
  m.absolute_tolerance = absolute_tolerance;
  m.slack = slack;
  const int nq = int(queries.size());
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
  for (int i = 0; i < nq; ++i) {
    if (!queries[i].allFinite()) throw Error("query grid: query point " + std::to_string(i) + " is not finite");
    if (i == 0) lo = hi = queries[i];
    lo = lo.cwiseMin(queries[i]);
    hi = hi.cwiseMax(queries[i]);
  }
  const Vec3 extent = hi - lo;
  auto cells_for = [&](double s) {
    double total = 1.0;
    for (int k = 0; k < 3; ++k) total *= std::max(1.0, std::ceil(extent[k] / s));
    return total;
  };
  double h = cell_size;
  if (!(h > 0.0 && h < kInf)) {
    // About two cells per query over the box (a flat box: over its area).
    const double target = std::max(1.0, 2.0 * nq);
    h = std::max(extent.maxCoeff(), 1e-300);
    for (int it = 0; it < 400 && cells_for(0.9 * h) <= target; ++it) h *= 0.9;
  }
  while (cells_for(h) > std::max(4096.0, 8.0 * nq)) h *= 1.25;  // never more than 8 cells per query
  m.origin = lo;
  m.h = h;
  m.inv_h = 1.0 / h;
  for (int k = 0; k < 3; ++k) m.n[k] = int(std::max(1.0, std::ceil(extent[k] / h)));
  m.near_limit = 2.0 * h;
  m.margin = 1e-9 * h + 1e-12 * (std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff()) + h);
  const std::size_t cells = std::size_t(m.n[0]) * m.n[1] * m.n[2];
  std::vector<std::int64_t> cell_of(nq);
  m.cell_begin.assign(cells + 1, 0);
  for (int i = 0; i < nq; ++i) {
    const Vec3& q = queries[i];
    cell_of[i] = (std::int64_t(m.cell_coord(q[2], 2)) * m.n[1] + m.cell_coord(q[1], 1)) * m.n[0] + m.cell_coord(q[0], 0);
    ++m.cell_begin[cell_of[i] + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) m.cell_begin[c + 1] += m.cell_begin[c];
  m.slot_query.resize(nq);
  m.slot_point.resize(nq);
  m.slot_distance.assign(nq, kInf);
  m.slot_of.resize(nq);
  std::vector<int> fill(m.cell_begin.begin(), m.cell_begin.end() - 1);
  for (int i = 0; i < nq; ++i) {
    const int j = fill[cell_of[i]]++;  // ascending within a cell
    m.slot_query[j] = i;
    m.slot_point[j] = queries[i];
    m.slot_of[i] = j;
  }
  m.cell_max.assign(cells, -1.0);
  m.far.resize(nq);
  m.far_pos.resize(nq);
  for (int i = 0; i < nq; ++i) m.far[i] = i, m.far_pos[i] = i;  // distances unknown: all far
}

QueryGrid::~QueryGrid() = default;
QueryGrid::QueryGrid(QueryGrid&&) noexcept = default;
QueryGrid& QueryGrid::operator=(QueryGrid&&) noexcept = default;

void QueryGrid::set_distance(int i, double d) {
  Impl& m = *impl_;
  if (i < 0 || i >= int(m.slot_of.size()))
    throw Error("query grid: query " + std::to_string(i) + " out of range (" + std::to_string(m.slot_of.size()) +
                " queries)");
  if (!(d >= 0.0)) d = kInf;  // NaN (and nonsense) counts as unknown
  const int j = m.slot_of[i];
  const double old = m.slot_distance[j];
  const bool was_far = m.far_pos[i] >= 0;
  const bool is_far = !(d <= m.near_limit);
  m.slot_distance[j] = d;
  if (!is_far) m.near_max = std::max(m.near_max, d);
  if (is_far && !was_far) {
    m.far_pos[i] = int(m.far.size());
    m.far.push_back(i);
  } else if (!is_far && was_far) {
    const int pos = m.far_pos[i];
    m.far[pos] = m.far.back();
    m.far_pos[m.far[pos]] = pos;
    m.far.pop_back();
    m.far_pos[i] = -1;
  }
  // Keep the cell's maximum over its near queries exact.
  const std::int64_t c = m.cell_of_slot(j);
  if (!is_far && d >= m.cell_max[c])
    m.cell_max[c] = d;
  else if (!was_far && old >= m.cell_max[c])
    m.recompute_cell_max(c);  // the maximum may have gone down
}

double QueryGrid::distance(int i) const { return impl_->slot_distance[impl_->slot_of.at(i)]; }

void QueryGrid::affected(const Vec3& lo, const Vec3& hi, std::vector<int>& out) const {
  const Impl& m = *impl_;
  out.clear();
  const double blo[3] = {lo[0], lo[1], lo[2]}, bhi[3] = {hi[0], hi[1], hi[2]};
  // Near queries (distance <= min(near_limit, near_max)) affected by the box
  // lie within radius(that) of it; cell_coord is monotone, so the cells of
  // the grown box's corners bound theirs exactly.
  const double reach = m.radius(std::min(m.near_limit, m.near_max));
  int c0[3], c1[3];
  for (int k = 0; k < 3; ++k) {
    c0[k] = m.cell_coord(lo[k] - reach, k);
    c1[k] = m.cell_coord(hi[k] + reach, k);
    if (std::isnan(lo[k]) || std::isnan(hi[k])) c0[k] = 0, c1[k] = m.n[k] - 1;
  }
  for (int z = c0[2]; z <= c1[2]; ++z)
    for (int y = c0[1]; y <= c1[1]; ++y)
      for (int x = c0[0]; x <= c1[0]; ++x) {
        const std::int64_t c = (std::int64_t(z) * m.n[1] + y) * m.n[0] + x;
        if (m.cell_max[c] < 0.0) continue;  // no near query
        // The cell's box (its queries lie in it up to `margin`) against the
        // largest radius of its queries.
        double g2 = 0.0;
        const int idx[3] = {x, y, z};
        for (int k = 0; k < 3; ++k) {
          const double a = m.origin[k] + double(idx[k]) * m.h, b = a + m.h;
          const double g = std::max({0.0, blo[k] - b, a - bhi[k]});
          g2 += g * g;
        }
        const double r = m.radius(m.cell_max[c]) + m.margin;
        if (g2 > r * r) continue;
        for (int j = m.cell_begin[c]; j < m.cell_begin[c + 1]; ++j)
          if (m.far_pos[m.slot_query[j]] < 0 && m.hit(j, blo, bhi)) out.push_back(m.slot_query[j]);
      }
  for (int i : m.far)
    if (m.hit(m.slot_of[i], blo, bhi)) out.push_back(i);
  std::sort(out.begin(), out.end());
}

void QueryGrid::affected(const std::array<Vec3, 3>& t, std::vector<int>& out) const {
  const Vec3 lo = t[0].cwiseMin(t[1]).cwiseMin(t[2]), hi = t[0].cwiseMax(t[1]).cwiseMax(t[2]);
  if (!(t[0].allFinite() && t[1].allFinite() && t[2].allFinite())) return affected(lo, hi, out);
  const Impl& m = *impl_;
  out.clear();
  // The triangle's distance to a point is rounded by a few ulp of their
  // magnitudes: `margin` covers it.
  const double margin = m.margin + 1e-12 * std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff());
  auto reaches = [&](int slot) {
    const double d = m.slot_distance[slot];
    if (!(d < kInf)) return true;
    const Vec3& q = m.slot_point[slot];
    const double r = m.radius(d) + margin;
    return (q - closest_point_on_triangle(q, t[0], t[1], t[2])).squaredNorm() <= r * r;
  };
  // Near queries: in the cells within the largest near radius of the
  // triangle (of the box's cell range grown by it, as the box's answer).
  const double reach = m.radius(std::min(m.near_limit, m.near_max));
  CellBlock all;
  for (int k = 0; k < 3; ++k) {
    all.lo[k] = m.cell_coord(lo[k] - reach, k);
    all.hi[k] = m.cell_coord(hi[k] + reach, k);
  }
  auto bounds = [&](int k, int i0, int i1, double& x0, double& x1) {
    x0 = m.origin[k] + double(i0) * m.h;
    x1 = m.origin[k] + double(i1 + 1) * m.h;
  };
  thread_local std::vector<CellBlock> stack;
  cells_near_triangle(all, t, reach, m.margin, bounds, stack, [&](int x, int y, int z) {
    const std::int64_t c = (std::int64_t(z) * m.n[1] + y) * m.n[0] + x;
    if (m.cell_max[c] < 0.0) return;  // no near query
    for (int j = m.cell_begin[c]; j < m.cell_begin[c + 1]; ++j)
      if (m.far_pos[m.slot_query[j]] < 0 && reaches(j)) out.push_back(m.slot_query[j]);
  });
  for (int i : m.far)
    if (reaches(m.slot_of[i])) out.push_back(i);
  std::sort(out.begin(), out.end());
}

}  // namespace msdm
