// Closest points on a triangle surface (SPEC, MSDM2 step 1).
//
// Search structure: a tree of boxes (BoxTree), four children a node, over
// the triangles in Morton order of their centroids, cut where the Morton
// curve crosses octree cells; a leaf's triangles are also bounded by their
// bounding spheres. For a query q, once some triangle at distance `best` is
// known, a box or a sphere farther than best + tol(best) cannot hold a
// better triangle (or a tie), and is skipped; the bound is conservative, so
// the result is exact: the same triangle and the same distance as a
// brute-force loop over all triangles. (It replaced nanoflann kd-trees over
// the spheres' centres, one per class of radii: on the 112k dragon pair, 2
// threads, the build takes 18 ms instead of 36-43 and the 112k queries 47 ms
// instead of 77, with 6.6 exact triangle tests per query instead of 7.6;
// bench/RESULTS.md.)
//
// One kind of surface defeats boxes and spheres alike: the long spikes a
// mesh gets when many of its vertices are moved onto one point (a writer
// that left them at the origin) have mostly empty bounds that overlap
// everywhere. A query that needs more than kSearchBudget exact tests (sound
// meshes need at most a few hundred) starts again in the fallback trees over
// the same triangles (Fallback, built on the first such query; every later
// query goes there directly): for the triangles with a corner at a position
// shared by hundreds of them, cones from that corner (the cow with 30 % of
// its vertices moved onto one point: 932 tests per query from the cow's
// surface became 30), and a box tree for the others.
//
// Tie rule (SPEC): the winner is the lowest face index among the triangles
// whose distance is <= dmin + tol(dmin), with
//     tol(d) = 1e-12 * d + 1e-14 * diagonal,
// `diagonal` being the bounding-box diagonal of the vertices used by the
// triangles. The relative part is the SPEC's "1e-12 relative"; the absolute
// floor covers queries on the surface itself (dmin ~ 0), where the distances
// to the triangles sharing the touched edge or vertex are rounding noise of
// the coordinates' magnitude rather than relative to dmin. To apply the rule,
// the search evaluates every triangle that could lie within the tolerance
// (the pruning bound includes tol), not only the first minimum it meets.
#include "metric/closest_point.h"
#include "metric/morton.h"
#include "metric/parallel.h"
#include "metric/radix_sort.h"

#include <Eigen/Geometry>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <mutex>
#include <numeric>
#include <string>
#include <unordered_map>
#include <unordered_set>

namespace msdm {

namespace {

Vec3 closest_on_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  if (!(len2 > 0.0)) return a;
  const double t = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return a + t * ab;
}

// Closest point of the three edges, for triangles without a usable plane.
Vec3 closest_on_edges(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 q0 = closest_on_segment(p, a, b);
  const Vec3 q1 = closest_on_segment(p, b, c);
  const Vec3 q2 = closest_on_segment(p, c, a);
  const double d0 = (p - q0).squaredNorm(), d1 = (p - q1).squaredNorm(), d2 = (p - q2).squaredNorm();
  if (d0 <= d1 && d0 <= d2) return q0;
  return d1 <= d2 ? q1 : q2;
}

// |ab x ac| (n) below ~64 ulp of |ab| |ac| is rounding noise: the triangle
// is a segment or a point (zero area, collinear or repeated vertices). Its
// inradius |n| / perimeter is then below 1e-14 of its size, so the closest
// point of its edges is the closest point of the triangle.
inline bool flat(const Vec3& ab, const Vec3& ac, double nn) {
  constexpr double kNoise = 64.0 * std::numeric_limits<double>::epsilon();
  return !(nn > kNoise * kNoise * ab.squaredNorm() * ac.squaredNorm());
}

// The body of closest_point_on_triangle, inlined into the search loop.
inline Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a;
  const Vec3 ac = c - a;
  const Vec3 n = ab.cross(ac);
  const double nn = n.squaredNorm();
  if (flat(ab, ac, nn)) return closest_on_edges(p, a, b, c);

  // Voronoi regions of the vertices, edges and interior (Ericson, Real-Time
  // Collision Detection, 5.1.5).
  const Vec3 ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;

  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;

  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;  // d1 - d3 = |ab|^2 > 0

  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;

  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;  // d2 - d6 = |ac|^2 > 0

  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));  // denominator |bc|^2 > 0
    return b + w * (c - b);
  }
  // Interior: orthogonal projection on the plane (better conditioned on thin
  // triangles than recombining barycentric coordinates).
  return p - n * (n.dot(ap) / nn);
}

}  // namespace

Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  return closest_on_triangle(p, a, b, c);
}

// ------------------------------------------------------------------ index

namespace {

struct Triangle {
  Vec3 a, b, c;
};

// Hash of a point's coordinates (equal points, -0 written as 0, hash alike).
struct PointHash {
  std::size_t operator()(const Vec3& p) const {
    std::size_t h = 0;
    for (int k = 0; k < 3; ++k) h = h * 0x9E3779B97F4A7C15ULL ^ std::hash<double>()(p[k]);
    return h;
  }
};

// A triangle's corners in order, and their hash (equal corners alike).
struct Corners {
  Vec3 a, b, c;
  bool operator==(const Corners& o) const { return a == o.a && b == o.b && c == o.c; }
};
struct CornersHash {
  std::size_t operator()(const Corners& t) const {
    const PointHash h;
    return (h(t.a) * 0x9E3779B97F4A7C15ULL ^ h(t.b)) * 0x9E3779B97F4A7C15ULL ^ h(t.c);
  }
};

// A triangle of the index: its corners (indices into the index's own copy of
// the points: 16 bytes a member instead of 80 with the corners inline) and
// its face index.
struct Member {
  std::array<int, 3> v;
  int face;
};

// tie_tolerance (closest_point.h) bounds the ties; the tie rule itself is
// detail::pick_tie_winner, shared with DynamicClosestPoint.
using Candidate = detail::ClosestCandidate;

// How far a bound (of a box, a sphere or a cone that holds a triangle) may
// be from the query and still matter: best + tol(best), with margins for the
// rounding of distances and bounds: relative, and absolute (slack) for
// coordinates far from the origin.
inline double search_reach(double best, double absolute_tolerance, double slack) {
  return (best + tie_tolerance(best, absolute_tolerance)) * (1.0 + 1e-9) + slack;
}

// The exact test of one triangle: lowers best, and keeps the triangle as a
// candidate if it may end within the tolerance of the final minimum (best
// only decreases, so best + tol(best) bounds that limit from above). True
// when best went down.
inline bool test_triangle(const Vec3& q, const std::vector<Vec3>& pts, const Member& m, double absolute_tolerance,
                          double& best, std::vector<Candidate>& candidates) {
  const Vec3 p = closest_on_triangle(q, pts[m.v[0]], pts[m.v[1]], pts[m.v[2]]);
  const double d = (q - p).norm();
  const bool lower = d < best;
  if (lower) best = d;
  if (d <= best + tie_tolerance(best, absolute_tolerance)) candidates.push_back({d, m.face, p});
  return lower;
}

// Smallest enclosing ball of a triangle: the midpoint of the longest edge for
// a right, obtuse or degenerate triangle, the circumcentre otherwise. The
// radius is re-measured from the centre, so rounding in the centre cannot make
// the sphere miss a vertex (up to the last ulp, covered by the search margin).
void bounding_sphere(const Triangle& t, Vec3* centre, double* radius) {
  const Vec3 ab = t.b - t.a, ac = t.c - t.a, bc = t.c - t.b;
  Vec3 o;
  if (ab.dot(ac) <= 0.0) {
    o = 0.5 * (t.b + t.c);  // angle at a is >= 90 degrees: bc is the longest edge
  } else if (-ab.dot(bc) <= 0.0) {
    o = 0.5 * (t.a + t.c);  // angle at b
  } else if (ac.dot(bc) <= 0.0) {
    o = 0.5 * (t.a + t.b);  // angle at c
  } else {
    const Vec3 n = ab.cross(ac);
    const double nn = n.squaredNorm();
    o = t.a + (ac.squaredNorm() * n.cross(ab) + ab.squaredNorm() * ac.cross(n)) / (2.0 * nn);
    if (!o.allFinite()) o = (t.a + t.b + t.c) / 3.0;
  }
  *centre = o;
  *radius = std::max({(t.a - o).norm(), (t.b - o).norm(), (t.c - o).norm()});
}

// The index's search tree: boxes, four children a node (BoxTree). The
// members go in Morton order of their centroids, and a node's range of
// members is cut where the Morton curve crosses from one octree cell to the
// next (the highest bit in which the range's first and last codes differ,
// as in a linear BVH), the largest part first, into up to four parts: a leaf
// of up to kLeaf members, or a node of its own. So a node's boxes follow the
// octree and stay tight (cuts at fixed positions along the curve made boxes
// straddling two distant cells: twice the time per query). A node stores its
// children's boxes side by side, in floats rounded outwards (a box still
// holds its triangles), so the four distances to them are made at once; a
// leaf's members are also bounded by their own bounding spheres before the
// exact test. Searched depth first, the nearer children first, a box or a
// sphere skipped when farther than best + tol(best) (search_reach): a
// skipped triangle is beyond the final minimum's tie limit, so every
// triangle within that limit is tested and kept (test_triangle), the same
// answer as a scan of all triangles.
class BoxTree {
 public:
  static constexpr int kWidth = 4;  // children a node
  static constexpr int kLeaf = 4;   // most members a leaf

  BoxTree() = default;
  /// Over `list` (any order), in the Morton order of the box [lo, lo + extent].
  BoxTree(const std::vector<Vec3>& points, std::vector<Member> list, const Vec3& lo, const Vec3& extent,
          int threads) {
    const std::int64_t n = std::int64_t(list.size());
    if (n == 0) return;
    // Sort keys: the Morton code's high bits, then the member's position in
    // `list`, packed in one integer (distinct).
    int index_bits = 1;
    while ((std::int64_t(1) << index_bits) < n) ++index_bits;
    std::vector<std::uint64_t> keys(static_cast<std::size_t>(n));
#pragma omp parallel for num_threads(threads) schedule(static)
    for (std::int64_t i = 0; i < n; ++i) {
      const Member& m = list[std::size_t(i)];
      const Vec3 centroid = (points[m.v[0]] + points[m.v[1]] + points[m.v[2]]) / 3.0;
      keys[std::size_t(i)] = (morton_code(centroid, lo, extent) >> index_bits << index_bits) | std::uint64_t(i);
    }
    // Stable, so sorting by the Morton bits alone keeps equal codes in `list`'s order.
    radix_sort(keys, 64 - index_bits, [index_bits](std::uint64_t k) { return k >> index_bits; });
    const std::uint64_t index_mask = (std::uint64_t(1) << index_bits) - 1;
    members_.resize(std::size_t(n));
    spheres_.resize(std::size_t(n));
#pragma omp parallel for num_threads(threads) schedule(static)
    for (std::int64_t i = 0; i < n; ++i) {
      const Member& m = list[std::size_t(keys[std::size_t(i)] & index_mask)];
      members_[std::size_t(i)] = m;
      const Triangle t{points[m.v[0]], points[m.v[1]], points[m.v[2]]};
      Vec3 centre;
      double r;
      bounding_sphere(t, &centre, &r);
      // The centre rounded to floats, the radius grown by the most that
      // rounding moves it (2^-24 of each coordinate, or 2^-150 below the
      // normal floats) and rounded up: the sphere still holds the triangle.
      // (Not by reading the floats back: GCC 12 at -O3 vectorised that
      // into c - c, taking the centre before its rounding.)
      std::array<float, 4>& sp = spheres_[std::size_t(i)];
      for (int k = 0; k < 3; ++k) sp[k] = float(centre[k]);
      sp[3] = round_up((r + 0x1p-24 * centre.norm() + 0x1p-148) * (1.0 + 1e-6));
      // Corners that are not finite, or a sphere beyond the floats' range
      // (tested on the doubles, for the same reason): never skipped.
      if (!(t.a.allFinite() && t.b.allFinite() && t.c.allFinite() && centre.cwiseAbs().maxCoeff() <= 1e38 &&
            r <= 1e38))
        sp = {0.0f, 0.0f, 0.0f, std::numeric_limits<float>::infinity()};
    }
    std::vector<Member>().swap(list);
    keys_ = keys.data();
    points_ = &points;
    nodes_.reserve(std::size_t(n / 5 + 16));  // about n / 6 on the scans (a leaf holds 3 members on average)
    nodes_.emplace_back();
    fill(0, 0, int(n));
    keys_ = nullptr;
    points_ = nullptr;
  }

  const std::vector<Member>& members() const { return members_; }

  /// Tests (test_triangle) every member within reach of q, the reach
  /// shrinking with best. Stops, returning false, before the test that
  /// would be the budget's + 1; `tests` counts them.
  bool search(const Vec3& q, const std::vector<Vec3>& points, double absolute_tolerance, double slack, double& best,
              std::vector<Candidate>& candidates, std::uint64_t budget, std::uint64_t& tests) const {
    if (members_.empty()) return true;
    double reach = std::numeric_limits<double>::infinity(), reach2 = reach;
    auto lowered = [&] {
      reach = search_reach(best, absolute_tolerance, slack);
      reach2 = reach * reach;
    };
    if (best < std::numeric_limits<double>::infinity()) lowered();
    struct Entry {
      int ref, count;  // count 0: node `ref`; else members ref .. ref + count - 1
      double d2;       // squared distance to its box
    };
    Entry stack[(kWidth - 1) * kMaxDepth + 2];  // pending siblings: at most kWidth - 1 per level
    int top = 0;
    stack[top++] = {0, 0, 0.0};
    while (top > 0) {
      const Entry e = stack[--top];
      if (e.d2 > reach2) continue;
      if (e.count > 0) {
        for (int i = e.ref, end = e.ref + e.count; i < end; ++i) {
          const float* sp = spheres_[std::size_t(i)].data();
          const double sx = q[0] - double(sp[0]), sy = q[1] - double(sp[1]), sz = q[2] - double(sp[2]);
          const double sr = reach + double(sp[3]);
          if (sx * sx + sy * sy + sz * sz > sr * sr) continue;
          if (tests == budget) return false;
          ++tests;
          if (test_triangle(q, points, members_[std::size_t(i)], absolute_tolerance, best, candidates)) lowered();
        }
        continue;
      }
      const Node& node = nodes_[std::size_t(e.ref)];
      double d2[kWidth];
      box_distances(node, q, d2);
      // The children within reach, nearest first (insertion sort), pushed
      // farthest first so that the nearest is searched next.
      int order[kWidth];
      int m = 0;
      for (int c = 0; c < node.children; ++c) {
        if (!(d2[c] <= reach2)) continue;
        int at = m++;
        while (at > 0 && d2[order[at - 1]] > d2[c]) {
          order[at] = order[at - 1];
          --at;
        }
        order[at] = c;
      }
      for (int i = m - 1; i >= 0; --i) stack[top++] = {node.child[order[i]], node.count[order[i]], d2[order[i]]};
    }
    return true;
  }

 private:
  static constexpr int kMaxDepth = 64;  // a node's parts share one more key bit than the node: <= 64 levels
  struct FBox {
    float lo[3], hi[3];
  };
  struct Node {
    float lo[3][kWidth], hi[3][kWidth];  // child c's box: lo[k][c] .. hi[k][c] along axis k
    int child[kWidth];                   // a node's index, or a leaf's first member
    int count[kWidth];                   // 0: a node; else the leaf's number of members
    int children;
  };

  // Squared distances from q to the node's four boxes (0 inside), in double
  // arithmetic on the floats' exact values.
  static void box_distances(const Node& node, const Vec3& q, double* out) {
#if defined(__SSE2__)
    __m128d s01 = _mm_setzero_pd(), s23 = _mm_setzero_pd();
    const __m128d zero = _mm_setzero_pd();
    for (int k = 0; k < 3; ++k) {
      const __m128d qk = _mm_set1_pd(q[k]);
      const __m128 lo = _mm_loadu_ps(node.lo[k]), hi = _mm_loadu_ps(node.hi[k]);
      const __m128d lo01 = _mm_cvtps_pd(lo), lo23 = _mm_cvtps_pd(_mm_movehl_ps(lo, lo));
      const __m128d hi01 = _mm_cvtps_pd(hi), hi23 = _mm_cvtps_pd(_mm_movehl_ps(hi, hi));
      // max(lo - q, q - hi, 0) per box (a NaN difference gives 0: never skipped)
      const __m128d d01 = _mm_max_pd(_mm_max_pd(_mm_sub_pd(lo01, qk), _mm_sub_pd(qk, hi01)), zero);
      const __m128d d23 = _mm_max_pd(_mm_max_pd(_mm_sub_pd(lo23, qk), _mm_sub_pd(qk, hi23)), zero);
      s01 = _mm_add_pd(s01, _mm_mul_pd(d01, d01));
      s23 = _mm_add_pd(s23, _mm_mul_pd(d23, d23));
    }
    _mm_storeu_pd(out, s01);
    _mm_storeu_pd(out + 2, s23);
#else
    for (int c = 0; c < kWidth; ++c) {
      double s = 0.0;
      for (int k = 0; k < 3; ++k) {
        const double below = double(node.lo[k][c]) - q[k], above = q[k] - double(node.hi[k][c]);
        const double d = below > above ? below : above;
        const double d0 = d > 0.0 ? d : 0.0;
        s += d0 * d0;
      }
      out[c] = s;
    }
#endif
  }

  // A member's box, rounded outwards; all of space for a triangle with a
  // corner that is not finite (never skipped: its distance is NaN or
  // infinite, it never wins).
  FBox member_box(const Member& m) const {
    const Vec3 &a = (*points_)[m.v[0]], &b = (*points_)[m.v[1]], &c = (*points_)[m.v[2]];
    FBox out;
    const bool finite = a.allFinite() && b.allFinite() && c.allFinite();
    for (int k = 0; k < 3; ++k) {
      out.lo[k] = finite ? round_down(std::min({a[k], b[k], c[k]})) : -std::numeric_limits<float>::infinity();
      out.hi[k] = finite ? round_up(std::max({a[k], b[k], c[k]})) : std::numeric_limits<float>::infinity();
    }
    return out;
  }

  // Where members [b, e) (e - b >= 2) are cut: at the first key with the
  // highest bit in which the range's first and last keys differ set.
  int split(int b, int e) const {
    const std::uint64_t x = keys_[b], y = keys_[e - 1];
    const std::uint64_t bit = std::uint64_t(1) << (63 - __builtin_clzll(x ^ y));
    int lo = b + 1, hi = e - 1;  // the keys are sorted: the first with the bit is in (b, e - 1]
    while (lo < hi) {
      const int mid = lo + (hi - lo) / 2;
      if (keys_[mid] & bit)
        hi = mid;
      else
        lo = mid + 1;
    }
    return lo;
  }

  // Node `at` over members [b, e): up to kWidth parts, each a leaf or a node
  // of its own (made here, depth first). Returns the range's box.
  FBox fill(int at, int b, int e) {
    int part[kWidth + 1] = {b, e};
    int parts = 1;
    while (parts < kWidth) {  // cut the largest part that is not a leaf
      int widest = -1;
      for (int i = 0; i < parts; ++i)
        if (part[i + 1] - part[i] > kLeaf && (widest < 0 || part[i + 1] - part[i] > part[widest + 1] - part[widest]))
          widest = i;
      if (widest < 0) break;
      const int cut = split(part[widest], part[widest + 1]);
      for (int i = parts + 1; i > widest + 1; --i) part[i] = part[i - 1];
      part[widest + 1] = cut;
      ++parts;
    }
    constexpr float kInf = std::numeric_limits<float>::infinity();
    const FBox empty{{kInf, kInf, kInf}, {-kInf, -kInf, -kInf}};
    FBox all = empty;
    Node node{};
    node.children = parts;
    for (int c = 0; c < kWidth; ++c) {
      FBox box = empty;  // the slots past `parts` stay empty (never searched)
      if (c < parts) {
        const int pb = part[c], pe = part[c + 1];
        if (pe - pb <= kLeaf) {
          for (int i = pb; i < pe; ++i) box = merge(box, member_box(members_[std::size_t(i)]));
          node.child[c] = pb;
          node.count[c] = pe - pb;
        } else {
          const int child = int(nodes_.size());
          nodes_.emplace_back();
          box = fill(child, pb, pe);
          node.child[c] = child;
          node.count[c] = 0;
        }
        all = merge(all, box);
      }
      for (int k = 0; k < 3; ++k) {
        node.lo[k][c] = box.lo[k];
        node.hi[k][c] = box.hi[k];
      }
    }
    nodes_[std::size_t(at)] = node;
    return all;
  }

  static FBox merge(const FBox& x, const FBox& y) {
    FBox out;
    for (int k = 0; k < 3; ++k) {
      out.lo[k] = std::min(x.lo[k], y.lo[k]);
      out.hi[k] = std::max(x.hi[k], y.hi[k]);
    }
    return out;
  }

  // A float below x and one above it: the nearest float, moved one step out
  // (always: a test of whether the rounding went up or down compares
  // double(float(x)) with x, which the compiler may fold, see above).
  static float round_down(double x) { return step(float(x), -1); }
  static float round_up(double x) { return step(float(x), 1); }
  // std::nextafter(f, dir * infinity), inlined (a call per coordinate was a
  // twentieth of the build): the next float in the integer order of the bits.
  static float step(float f, int dir) {
    if (std::isnan(f) || f == dir * std::numeric_limits<float>::infinity()) return f;
    if (f == 0.0f) return dir * std::numeric_limits<float>::denorm_min();
    std::uint32_t bits;
    std::memcpy(&bits, &f, sizeof bits);
    bits = (f > 0.0f) == (dir > 0) ? bits + 1 : bits - 1;  // away from 0, or towards it
    std::memcpy(&f, &bits, sizeof f);
    return f;
  }

  std::vector<Member> members_;                // in leaf order
  std::vector<std::array<float, 4>> spheres_;  // member i's bounding sphere: centre, radius
  std::vector<Node> nodes_;                    // nodes_[0] the root
  const std::uint64_t* keys_ = nullptr;        // while building: the members' sort keys
  const std::vector<Vec3>* points_ = nullptr;  // while building: the corners
};

// The fallback's cones (see Fallback below): a tree over the triangles of
// one fan whose nodes bound their triangles by a volume, built on the first
// query that needs it, searched depth first, the nearer child first, a node
// skipped when its volume is farther than best + tol(best) (search_reach). A
// volume holds its triangles, so a skipped triangle is beyond the final
// minimum's tie limit: exact, the same candidates within that limit and so
// the same answer as BoxTree. A box (BoxVolume) bounds a cone's points too.
struct BoxVolume {
  Vec3 lo, hi;
  static BoxVolume of_triangle(const Vec3& a, const Vec3& b, const Vec3& c) {
    return {a.cwiseMin(b).cwiseMin(c), a.cwiseMax(b).cwiseMax(c)};
  }
  static BoxVolume merge(const BoxVolume& a, const BoxVolume& b) { return {a.lo.cwiseMin(b.lo), a.hi.cwiseMax(b.hi)}; }
  /// Distance from q to the box (0 inside).
  double bound(const Vec3& q) const {
    double s = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double d = std::max({lo[k] - q[k], q[k] - hi[k], 0.0});
      s += d * d;
    }
    return std::sqrt(s);
  }
};

// Angle between a and b, accurate at every angle (atan2 of |a x b| and a . b).
inline double angle_between(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

constexpr double kPi = 3.141592653589793238462643383279502884;

// Points apex + t w, t in [0, extent], w within `alpha` of the unit vector
// `axis` (alpha up to pi: every direction). A triangle with a corner at the
// apex lies in the cone of its two edges from there, of half their angle
// around their bisector, out to the farther of its other two corners.
struct ConeVolume {
  Vec3 apex;
  Vec3 axis;
  double alpha;
  double extent;
  double cos_alpha, sin_alpha;  // of alpha (set_alpha)
  BoxVolume box;                // and the points' box: whichever bounds a query better
  // A cone holding both (not the smallest: about the bisector of the axes).
  // The angles get 1e-12 more each time, far above their rounding.
  static ConeVolume merge(const ConeVolume& a, const ConeVolume& b) {
    ConeVolume out{a.apex, a.axis, kPi, std::max(a.extent, b.extent), 0.0, 0.0, BoxVolume::merge(a.box, b.box)};
    double alpha = kPi;
    const Vec3 sum = a.axis + b.axis;
    const double n = sum.norm();
    if (n > 1e-6) {
      out.axis = sum / n;
      alpha = std::min(kPi, std::max(angle_between(out.axis, a.axis) + a.alpha,
                                     angle_between(out.axis, b.axis) + b.alpha) + 1e-12);
    }
    out.set_alpha(alpha);
    return out;
  }
  Vec3 key() const { return axis; }
  /// A lower bound of the distance from q to the cone's points: at angle
  /// theta from the axis, a point is rho sin(theta - alpha) from the cone's
  /// surface (rho = |q - apex|; the apex itself past 90 degrees), at least
  /// rho - extent from every point of it, and at least its distance to the box.
  /// With theta - alpha's sine and cosine from v . axis = rho cos theta and
  /// |v x axis| = rho sin theta (no angle computed).
  double bound(const Vec3& q) const {
    const Vec3 v = q - apex;
    const double rho = v.norm();
    const double along = v.dot(axis), across = v.cross(axis).norm();
    const double sine = across * cos_alpha - along * sin_alpha;   // rho sin(theta - alpha)
    const double cosine = along * cos_alpha + across * sin_alpha;  // rho cos(theta - alpha)
    const double side = sine <= 0.0 ? 0.0 : cosine <= 0.0 ? rho : sine;
    return std::max({side, rho - extent, box.bound(q)});
  }
  void set_alpha(double a) {
    alpha = a;
    cos_alpha = std::cos(a);
    sin_alpha = std::sin(a);
  }
  // The cone of triangle corners (apex, b, c) (b or c may be the apex).
  static ConeVolume of_triangle(const Vec3& apex, const Vec3& b, const Vec3& c) {
    const Vec3 eb = b - apex, ec = c - apex;
    const double lb = eb.norm(), lc = ec.norm();
    ConeVolume out{apex, Vec3(1, 0, 0), kPi, std::max(lb, lc), 0.0, 0.0, BoxVolume::of_triangle(apex, b, c)};
    double alpha = kPi;
    if (lb > 0.0 && lc > 0.0) {
      const Vec3 ub = eb / lb, uc = ec / lc;
      const Vec3 sum = ub + uc;
      const double n = sum.norm();
      if (n > 1e-6) {
        out.axis = sum / n;
        alpha = std::min(kPi, 0.5 * angle_between(ub, uc) + 1e-12);
      }
    } else if (lb > 0.0 || lc > 0.0) {  // a segment from the apex
      out.axis = lb > 0.0 ? Vec3(eb / lb) : Vec3(ec / lc);
      alpha = 1e-12;
    }  // else a point at the apex: every direction, extent 0 (the bound is rho)
    out.set_alpha(alpha);
    return out;
  }
};

template <class Volume>
struct VolumeTree {
  struct Node {
    Volume volume;
    int first, count;  // a leaf: members [first, first + count); count 0: children first, first + 1
  };
  static constexpr int kLeafSize = 4;
  static constexpr int kMaxDepth = 96;  // median splits: about log2(triangles / kLeafSize) levels
  std::vector<Member> members;          // in leaf order
  std::vector<Node> nodes;              // nodes[0] the root

  // Each node's members split at the median of their volumes' keys along the
  // widest axis of the keys' box, down to kLeafSize members; the volumes
  // bottom up (children come after their parent).
  VolumeTree(std::vector<Member> list, const std::vector<Volume>& volumes) {
    const int n = int(list.size());
    std::vector<int> order(static_cast<std::size_t>(n));
    std::iota(order.begin(), order.end(), 0);
    struct Range {
      int node, begin, end, depth;
    };
    std::vector<Range> work;
    if (n > 0) {
      nodes.push_back(Node{volumes[0], 0, 0});
      work.push_back({0, 0, n, 0});
    }
    while (!work.empty()) {
      const Range r = work.back();
      work.pop_back();
      if (r.depth > kMaxDepth) throw Error("closest-point index: a search tree is deeper than its search stack");
      if (r.end - r.begin <= kLeafSize) {
        nodes[std::size_t(r.node)].first = r.begin;
        nodes[std::size_t(r.node)].count = r.end - r.begin;
        continue;
      }
      Vec3 clo = Vec3::Constant(std::numeric_limits<double>::infinity()), chi = -clo;
      for (int i = r.begin; i < r.end; ++i) {
        const Vec3 k = volumes[std::size_t(order[std::size_t(i)])].key();
        clo = clo.cwiseMin(k);
        chi = chi.cwiseMax(k);
      }
      const Vec3 ext = chi - clo;
      int axis = 0;
      if (ext[1] > ext[axis]) axis = 1;
      if (ext[2] > ext[axis]) axis = 2;
      const int mid = r.begin + (r.end - r.begin) / 2;
      // (NaN keys, of triangles with non-finite corners, sort last: a strict
      // weak order whatever the coordinates.)
      auto key = [&](int i) {
        const double c = volumes[std::size_t(i)].key()[axis];
        return std::isnan(c) ? std::numeric_limits<double>::infinity() : c;
      };
      std::nth_element(order.begin() + r.begin, order.begin() + mid, order.begin() + r.end, [&](int x, int y) {
        const double cx = key(x), cy = key(y);
        return cx < cy || (cx == cy && x < y);
      });
      const int child = int(nodes.size());
      nodes[std::size_t(r.node)].first = child;
      nodes[std::size_t(r.node)].count = 0;
      nodes.push_back(Node{volumes[0], 0, 0});
      nodes.push_back(Node{volumes[0], 0, 0});
      work.push_back({child, r.begin, mid, r.depth + 1});
      work.push_back({child + 1, mid, r.end, r.depth + 1});
    }
    for (std::size_t k = nodes.size(); k-- > 0;) {
      Node& node = nodes[k];
      if (node.count > 0) {
        node.volume = volumes[std::size_t(order[std::size_t(node.first)])];
        for (int i = node.first + 1; i < node.first + node.count; ++i)
          node.volume = Volume::merge(node.volume, volumes[std::size_t(order[std::size_t(i)])]);
      } else {
        node.volume = Volume::merge(nodes[std::size_t(node.first)].volume, nodes[std::size_t(node.first) + 1].volume);
      }
    }
    members.resize(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) members[std::size_t(i)] = list[std::size_t(order[std::size_t(i)])];
  }

  // The search: every member within reach of q tested (test_triangle), the
  // reach shrinking with best. Returns the number of tests.
  std::uint64_t search(const Vec3& q, const std::vector<Vec3>& points, double absolute_tolerance, double slack,
                       double& best, std::vector<Candidate>& candidates) const {
    if (nodes.empty()) return 0;
    auto reach = [&] {
      if (!(best < std::numeric_limits<double>::infinity())) return std::numeric_limits<double>::infinity();
      return search_reach(best, absolute_tolerance, slack);
    };
    struct Entry {
      int node;
      double d;
    };
    Entry stack[kMaxDepth + 2];  // one pending sibling per level, and the root
    int top = 0;
    stack[top++] = {0, nodes[0].volume.bound(q)};
    std::uint64_t tests = 0;
    double limit = reach();
    while (top > 0) {
      const Entry e = stack[--top];
      if (e.d > limit) continue;
      const Node& n = nodes[std::size_t(e.node)];
      if (n.count > 0) {
        for (int i = n.first, end = n.first + n.count; i < end; ++i) {
          ++tests;
          if (test_triangle(q, points, members[std::size_t(i)], absolute_tolerance, best, candidates)) limit = reach();
        }
        continue;
      }
      const double d0 = nodes[std::size_t(n.first)].volume.bound(q);
      const double d1 = nodes[std::size_t(n.first) + 1].volume.bound(q);
      // The nearer child on top of the stack. NaN distances (a non-finite
      // query) compare false: the child is kept, as in a plain scan.
      const bool first_nearer = !(d1 < d0);
      const Entry farther{n.first + (first_nearer ? 1 : 0), first_nearer ? d1 : d0};
      const Entry nearer{n.first + (first_nearer ? 0 : 1), first_nearer ? d0 : d1};
      if (!(farther.d > limit)) stack[top++] = farther;
      if (!(nearer.d > limit)) stack[top++] = nearer;
    }
    return tests;
  }
};

// A fan: the triangles with a corner at one position that very many share.
// A mesh whose vertices were partly moved onto one point (vertices a broken
// writer left at the origin; a collapse gone wrong) stretches their faces
// into long spikes from that point to the rest of the mesh. A spike's sphere
// and its box are mostly empty, and thousands of them overlap everywhere:
// every query tested most of them (the cow with 30 % of its vertices moved
// onto one: 932 tests per query from the cow's surface, 2,904 vertices). The
// cone from the shared corner bounds a spike tightly, and the spikes' cones
// form a tree like the boxes'.
constexpr int kFanTriangles = 256;  // triangles sharing a corner position to make a fan
constexpr int kMaxFans = 64;        // the largest ones; each costs every fallback query a distance

struct Fallback {
  BoxTree boxes;                             // the triangles in no fan
  std::vector<VolumeTree<ConeVolume>> fans;  // none empty (a query pays each root's bound)

  Fallback(const std::vector<Vec3>& points, const std::vector<Member>& all, const Vec3& lo, const Vec3& extent) {
    auto corner = [&](const Member& m, int k) -> Vec3 { return points[m.v[k]] + Vec3::Zero(); };  // -0 as 0
    // Triangles per corner position (each triangle once per distinct position).
    std::unordered_map<Vec3, int, PointHash> count;
    for (const Member& m : all) {
      const Vec3 a = corner(m, 0), b = corner(m, 1), c = corner(m, 2);
      if (!(a.allFinite() && b.allFinite() && c.allFinite())) continue;
      ++count[a];
      if (b != a) ++count[b];
      if (c != a && c != b) ++count[c];
    }
    std::vector<std::pair<int, Vec3>> big;  // (-count, position): the largest first, ties by position
    for (const auto& [p, k] : count)
      if (k >= kFanTriangles) big.push_back({-k, p});
    std::sort(big.begin(), big.end(), [](const auto& x, const auto& y) {
      if (x.first != y.first) return x.first < y.first;
      return std::lexicographical_compare(x.second.data(), x.second.data() + 3, y.second.data(), y.second.data() + 3);
    });
    if (big.size() > std::size_t(kMaxFans)) big.resize(kMaxFans);
    std::unordered_map<Vec3, int, PointHash> fan_of;
    for (std::size_t i = 0; i < big.size(); ++i) fan_of[big[i].second] = int(i);
    std::vector<std::vector<Member>> fan_members(big.size());
    std::vector<std::vector<ConeVolume>> cones(big.size());
    std::vector<Member> rest;
    for (const Member& m : all) {
      // The fan of the corner whose fan comes first, if any.
      int best_fan = -1, at = -1;
      const Vec3 c[3] = {corner(m, 0), corner(m, 1), corner(m, 2)};
      if (c[0].allFinite() && c[1].allFinite() && c[2].allFinite())
        for (int k = 0; k < 3; ++k) {
          const auto it = fan_of.find(c[k]);
          if (it != fan_of.end() && (best_fan < 0 || it->second < best_fan)) best_fan = it->second, at = k;
        }
      // A wide triangle (a cone of more than 45 degrees around its axis)
      // would widen the cones of the spikes it is grouped with: its box
      // bounds it as well. (A position all of whose triangles are wide, as
      // right angles on a lattice make, gets no fan.)
      if (best_fan >= 0) {
        const ConeVolume cone = ConeVolume::of_triangle(c[at], c[(at + 1) % 3], c[(at + 2) % 3]);
        if (cone.alpha <= 0.25 * kPi) {
          fan_members[std::size_t(best_fan)].push_back(m);
          cones[std::size_t(best_fan)].push_back(cone);
          continue;
        }
      }
      rest.push_back(m);
    }
    boxes = BoxTree(points, std::move(rest), lo, extent, 1);
    for (std::size_t i = 0; i < big.size(); ++i)
      if (!fan_members[i].empty()) fans.emplace_back(std::move(fan_members[i]), cones[i]);
  }
};

}  // namespace

struct ClosestPointIndex::Impl {
  /// The index over `triangles`, with the given search constants or (null)
  /// closest_point_tolerance's.
  Impl(const std::vector<Vec3>& points, const std::vector<std::array<int, 3>>& triangles,
       const ClosestPointTolerance* given, int threads);

  std::vector<Vec3> points;  // copy: the index does not depend on the caller's arrays
  Vec3 lo, extent;           // the box of the Morton codes
  BoxTree tree;
  double absolute_tolerance = 0.0;   // 1e-14 * diagonal
  double slack = 0.0;                // absolute search margin for coordinate rounding
  mutable std::once_flag fallback_once;  // the fallback trees, built on the first query that needs them
  mutable std::unique_ptr<Fallback> fallback;
  mutable std::atomic<bool> fallback_ready{false};

  SurfacePoint closest(const Vec3& q, std::vector<Candidate>& candidates) const;
  // The fallback's search for q (what closest() falls back to): the box
  // tree, then the fans within reach.
  void closest_by_fallback(const Vec3& q, std::vector<Candidate>& candidates, double& best) const;
};

namespace {

thread_local std::uint64_t triangle_tests = 0;  // detail::closest_point_tests()

}  // namespace

std::uint64_t detail::closest_point_tests() { return triangle_tests; }

// Exact tests the tree search may make for one query before it hands the
// query to the fallback trees. The most measured on sound meshes: 343 (a
// vertex of the 438k dragon's noisy copy onto the dragon; 159 at 112k, at
// most 31 on the mepp2 pairs); bimba against bimba flattened onto a plane
// about 4 units away, 99 (a search by spheres alone made 4,608).
constexpr std::uint64_t kSearchBudget = 512;

SurfacePoint ClosestPointIndex::Impl::closest(const Vec3& q, std::vector<Candidate>& candidates) const {
  candidates.clear();
  double best = std::numeric_limits<double>::infinity();
  // Once a query needed the fallback, the surface is one the boxes bound
  // badly, and its neighbours likely need it too: every query goes there
  // (both searches give the same answer, so which query goes where, which
  // depends on the threads' timing, changes no result).
  bool over = fallback_ready.load(std::memory_order_acquire);
  std::uint64_t tests = 0;
  if (!over) over = !tree.search(q, points, absolute_tolerance, slack, best, candidates, kSearchBudget, tests);
  triangle_tests += tests;
  if (over) {
    // The fallback trees (from the start, for a query the tree gave up
    // on): the same answer; see VolumeTree.
    std::call_once(fallback_once, [this] {
      fallback = std::make_unique<Fallback>(points, tree.members(), lo, extent);
      fallback_ready.store(true, std::memory_order_release);
    });
    candidates.clear();
    best = std::numeric_limits<double>::infinity();
    closest_by_fallback(q, candidates, best);
  }
  // SPEC tie rule: lowest face index within the tolerance of the minimum
  // (face -1 only with non-finite coordinates).
  return detail::pick_tie_winner(candidates, best, absolute_tolerance, q);
}

void ClosestPointIndex::Impl::closest_by_fallback(const Vec3& q, std::vector<Candidate>& candidates,
                                                  double& best) const {
  const Fallback& f = *fallback;
  std::uint64_t tests = 0;
  f.boxes.search(q, points, absolute_tolerance, slack, best, candidates, std::numeric_limits<std::uint64_t>::max(),
                 tests);
  for (const VolumeTree<ConeVolume>& fan : f.fans) {
    // A fan wholly beyond reach costs one distance (its root's cheapest bound).
    const ConeVolume& root = fan.nodes[0].volume;
    if ((q - root.apex).norm() - root.extent > search_reach(best, absolute_tolerance, slack)) continue;
    tests += fan.search(q, points, absolute_tolerance, slack, best, candidates);
  }
  triangle_tests += tests;
}

namespace {

// Bounding box of the vertices used by the triangles f with alive[f] != 0
// (isolated vertices are not part of the surface and must not change the tie
// tolerance); throws on an empty surface or an index out of range.
void used_bounding_box(const std::vector<Vec3>& points, const std::vector<std::array<int, 3>>& triangles,
                       const std::vector<char>& alive, Vec3* lo, Vec3* hi) {
  if (!alive.empty() && alive.size() != triangles.size())
    throw Error("closest-point index: " + std::to_string(alive.size()) + " alive flags for " +
                std::to_string(triangles.size()) + " faces");
  const unsigned nv = unsigned(points.size());
  bool any = false;
  Vec3 l = Vec3::Constant(std::numeric_limits<double>::infinity()), h = -l;
  for (std::size_t f = 0; f < triangles.size(); ++f) {
    if (!alive.empty() && !alive[f]) continue;
    const std::array<int, 3>& t = triangles[f];
    if (unsigned(t[0]) >= nv || unsigned(t[1]) >= nv || unsigned(t[2]) >= nv) {
      const int v = unsigned(t[0]) >= nv ? t[0] : unsigned(t[1]) >= nv ? t[1] : t[2];
      throw Error("closest-point index: face " + std::to_string(f) + " refers to vertex " + std::to_string(v) +
                  ", out of range (" + std::to_string(nv) + " vertices)");
    }
    any = true;
    for (int k = 0; k < 3; ++k) {
      l = l.cwiseMin(points[std::size_t(t[k])]);
      h = h.cwiseMax(points[std::size_t(t[k])]);
    }
  }
  if (!any) throw Error("closest-point index: the surface has no triangle");
  *lo = l;
  *hi = h;
}

// closest_point_tolerance from the box of the vertices used.
ClosestPointTolerance tolerance_of_box(const Vec3& lo, const Vec3& hi) {
  ClosestPointTolerance out;
  out.absolute_tolerance = 1e-14 * (hi - lo).norm();
  // Differences of coordinates of magnitude |x| carry an error of ~eps |x|;
  // 1e-12 |x| covers it many times over.
  out.slack = 1e-12 * std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff());
  return out;
}

}  // namespace

ClosestPointTolerance closest_point_tolerance(const std::vector<Vec3>& points,
                                              const std::vector<std::array<int, 3>>& triangles,
                                              const std::vector<char>& alive) {
  Vec3 lo, hi;
  used_bounding_box(points, triangles, alive, &lo, &hi);
  return tolerance_of_box(lo, hi);
}

ClosestPointIndex::ClosestPointIndex(const std::vector<Vec3>& points, const std::vector<std::array<int, 3>>& triangles,
                                     int threads)
    : impl_(std::make_unique<Impl>(points, triangles, nullptr, threads)) {}

ClosestPointIndex::ClosestPointIndex(const std::vector<Vec3>& points, const std::vector<std::array<int, 3>>& triangles,
                                     const ClosestPointTolerance& tolerance, int threads)
    : impl_(std::make_unique<Impl>(points, triangles, &tolerance, threads)) {}

ClosestPointIndex::Impl::Impl(const std::vector<Vec3>& pts, const std::vector<std::array<int, 3>>& triangles,
                              const ClosestPointTolerance* given, int threads) {
  const int n_threads = resolve_threads(threads);
  if (given && !(given->absolute_tolerance >= 0.0 &&
                 given->absolute_tolerance < std::numeric_limits<double>::infinity() && given->slack >= 0.0 &&
                 given->slack < std::numeric_limits<double>::infinity()))
    throw Error("closest-point index: the tolerance and the slack must be finite and non-negative");
  const std::vector<Vec3>& points = pts;
  Vec3 lo, hi;
  used_bounding_box(points, triangles, {}, &lo, &hi);
  const ClosestPointTolerance tolerance = given ? *given : tolerance_of_box(lo, hi);
  this->points = points;
  absolute_tolerance = tolerance.absolute_tolerance;
  slack = tolerance.slack;

  const std::int64_t nf = std::int64_t(triangles.size());
  // A flat triangle (a point or a segment) whose corners, in order, are those
  // of an earlier flat triangle can never win: its distance is that of the
  // earlier one, bit for bit (the same computation on the same coordinates),
  // and the tie rule takes the lower face index. Such copies are left out, so
  // that thousands of them stacked at one point or along one segment (junk of
  // a broken exporter; a mesh quantized to a few bits, whose collapsed faces
  // pile up between a few lattice positions) do not make every query near
  // them test them all. Only flat triangles are hashed: a sound mesh has few.
  // Every face as a member, a flat one marked by its face index's
  // complement; then the copies dropped in place, in face order.
  std::vector<Member> members(static_cast<std::size_t>(nf));
#pragma omp parallel for num_threads(n_threads) schedule(static)
  for (std::int64_t f = 0; f < nf; ++f) {
    const std::array<int, 3>& t = triangles[std::size_t(f)];
    const Vec3 ab = points[t[1]] - points[t[0]], ac = points[t[2]] - points[t[0]];
    members[std::size_t(f)] = {t, flat(ab, ac, ab.cross(ac).squaredNorm()) ? ~int(f) : int(f)};
  }
  {
    std::unordered_set<Corners, CornersHash> seen;
    std::size_t out = 0;
    for (std::size_t f = 0; f < members.size(); ++f) {
      Member m = members[f];
      if (m.face < 0) {
        m.face = ~m.face;
        // + 0: -0 as 0 (they compare equal, and give the same distances)
        const Corners t{points[m.v[0]] + Vec3::Zero(), points[m.v[1]] + Vec3::Zero(), points[m.v[2]] + Vec3::Zero()};
        if (t.a.allFinite() && t.b.allFinite() && t.c.allFinite() && !seen.insert(t).second) continue;
      }
      members[out++] = m;
    }
    members.resize(out);
  }
  this->lo = lo;
  extent = (hi - lo).cwiseMax(Vec3::Constant(std::numeric_limits<double>::min()));
  tree = BoxTree(this->points, std::move(members), this->lo, extent, n_threads);
}

ClosestPointIndex::ClosestPointIndex(const Surface& surface, int threads)
    : ClosestPointIndex(surface.points, surface.triangles, threads) {}

ClosestPointIndex::~ClosestPointIndex() = default;
ClosestPointIndex::ClosestPointIndex(ClosestPointIndex&&) noexcept = default;
ClosestPointIndex& ClosestPointIndex::operator=(ClosestPointIndex&&) noexcept = default;

SurfacePoint ClosestPointIndex::closest(const Vec3& query) const {
  // One scratch buffer per thread: no allocation per query once warm.
  thread_local std::vector<Candidate> candidates;
  return impl_->closest(query, candidates);
}

std::vector<SurfacePoint> closest_points(const ClosestPointIndex& index, const std::vector<Vec3>& queries,
                                         int threads, const std::vector<int>* given_order) {
  std::vector<SurfacePoint> out(queries.size());
  const int n_threads = resolve_threads(threads);
  const std::int64_t n = std::int64_t(queries.size());
  // Answer the queries in Morton order of their positions: neighbouring
  // queries then touch the same tree nodes and triangles, which keeps them in
  // cache (about 3x faster on queries given in random order). Each query is
  // independent, so neither this order nor the schedule changes any result.
  const std::vector<int> order =
      locality_order(int(n), given_order, [&queries](int i) -> const Vec3& { return queries[i]; });
#pragma omp parallel for num_threads(n_threads) schedule(dynamic, 256)
  for (std::int64_t i = 0; i < n; ++i) {
    const int k = order[i];
    out[k] = index.closest(queries[k]);
  }
  return out;
}

}  // namespace msdm
