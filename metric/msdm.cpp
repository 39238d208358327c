#include "metric/msdm.h"

#include "metric/curvature.h"
#include "metric/parallel.h"
#include "metric/pooled_sum.h"
#include "metric/structure_terms.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace msdm {

namespace {

using Window = detail::MsdmWindow;

}  // namespace

namespace detail {

/// Squared distance of q to (px, py, pz), as ((dx^2 + dy^2) + dz^2): the
/// order in which Eigen evaluates `(q - p).squaredNorm()` for a 3-vector, so
/// that the search below chooses exactly what a plain scan with that
/// expression chooses (the tests check the equality).
inline double squared_distance(const Vec3& q, double px, double py, double pz) {
  const double dx = q.x() - px, dy = q.y() - py, dz = q.z() - pz;
  return (dx * dx + dy * dy) + dz * dz;
}

/// Exact all-nearest-neighbours between the points of two windows (eq. 11):
/// for each point of one set, the index of the nearest point of the other,
/// ties to the lowest index, i.e. exactly the answer of a scan of the other
/// set in order with a strict `<` on the squared distance (the lexicographic
/// minimum of (squared distance, index)).
///
/// Both sets are bucketed in one uniform 2-D grid over the two widest axes of
/// their common bounding box (about kPerCell points of the two sets per
/// cell). The queries are taken cell by cell: the other set's points of the
/// 3 x 3 block around the cell are gathered once, each query of the cell
/// measures them all (two at a time with SSE2), and only when the best
/// distance reaches beyond the block does the search continue ring by ring.
///
/// A window far from uniform (a cell of that grid holding more than
/// kMaxPerCell points of one set: a mesh shrunk to a point, or quantized to
/// a few bits, piles hundreds of points on one position) is searched
/// differently: each set is reduced to its distinct positions (the first
/// occurrence of a position has its lowest index, the only one a tie rule
/// of lowest index can choose; coincident queries have one answer), and each
/// direction uses a grid over the target's distinct positions alone (their
/// coordinates' quantiles where even those crowd a cell), so that a target
/// piled on a few positions is not searched through a grid sized for the
/// other set.
///
/// Pruning is exact: a point's column (row) is a monotone function of its
/// coordinate, so the extreme coordinates of the actual points of the
/// columns (rows) at and beyond a given one bound, from below, the rounded
/// coordinate difference to every point there, wherever the query lies;
/// rounding is monotone through the squares and the sum. A region is skipped
/// only when that bound, shrunk by a relative 1e-12 for safety, exceeds the
/// best squared distance: a skipped point is neither closer nor tied.
class WindowNearest {
 public:
  /// Buckets a (set 0) and b (set 1); both must stay alive and unchanged
  /// while nearest() is used. No allocation once the buffers have grown.
  void build(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
    pts_[0] = &a;
    pts_[1] = &b;
    mode_ = Mode::scan;
    if (std::min(a.size(), b.size()) <= kScanMax) return;
    for (const std::vector<Vec3>* s : pts_)
      for (const Vec3& p : *s)
        if (!p.allFinite()) return;  // NaN or infinite coordinates: the plain scan's behaviour
    if (!fit(shared_, {&a, &b}, (a.size() + b.size()) / kPerCell)) return;
    bucket(shared_, a, nullptr, sets_[0]);
    bucket(shared_, b, nullptr, sets_[1]);
    const std::size_t n = std::max(a.size(), b.size());
    if (cx_.size() < n) {
      cx_.resize(n);
      cy_.resize(n);
      cz_.resize(n);
      ci_.resize(n);
    }
    if (std::max(largest_cell(sets_[0]), largest_cell(sets_[1])) <= kMaxPerCell) {
      mode_ = Mode::shared;
      return;
    }
    mode_ = Mode::distinct;
    distinct(a, unique_[0]);
    distinct(b, unique_[1]);
  }

  /// out[i]: index, in the other set, of the point nearest to point i of set
  /// `from` (0 or 1).
  void nearest(int from, std::vector<std::size_t>& out) {
    const std::vector<Vec3>& qp = *pts_[from];
    const std::vector<Vec3>& pp = *pts_[1 - from];
    out.resize(qp.size());
    if (mode_ == Mode::scan) {
      distances_ += qp.size() * pp.size();
      for (std::size_t i = 0; i < qp.size(); ++i) out[i] = scan(pp, qp[i]);
      return;
    }
    if (mode_ == Mode::shared) {
      search(shared_, sets_[from], sets_[1 - from], out);
      return;
    }
    // Mode::distinct: answers for the distinct queries, then for all.
    const Unique& P = unique_[1 - from];
    const Unique& Q = unique_[from];
    answer_.resize(Q.pts.size());
    if (P.pts.size() <= kScanMax || !fit(own_, {&P.pts}, P.pts.size() / (kPerCell / 2))) {
      // The distinct positions are in order of first occurrence, so the first
      // at the least distance has the lowest index.
      distances_ += Q.pts.size() * P.pts.size();
      for (std::size_t i = 0; i < Q.pts.size(); ++i) answer_[i] = P.first[scan(P.pts, Q.pts[i])];
    } else {
      bucket(own_, P.pts, &P.first, target_);
      if (largest_cell(target_) > kMaxPerCell) {
        // Still crowded (distinct points within a tiny region and a few far
        // away): columns and rows at the quantiles of the coordinates, as
        // balanced as the coordinates allow and as exact (the pruning needs
        // only monotone columns and rows).
        own_.quantiles = true;
        own_.gu = own_.gv = std::max(1, int(std::sqrt(double(own_.gu) * own_.gv)));
        set_quantiles(P.pts, own_.au, own_.gu, own_.bu);
        set_quantiles(P.pts, own_.av, own_.gv, own_.bv);
        bucket(own_, P.pts, &P.first, target_);
      }
      bucket(own_, Q.pts, nullptr, queries_);
      search(own_, queries_, target_, answer_);
    }
    for (std::size_t i = 0; i < qp.size(); ++i) out[i] = answer_[std::size_t(Q.rep[i])];
  }

 private:
  static constexpr std::size_t kScanMax = 64;  ///< a set this small: the plain scan (faster)
  static constexpr std::size_t kPerCell = 4;   ///< target points (of both sets) per cell
  static constexpr int kMaxPerCell = 64;       ///< a cell fuller than this: the distinct positions
  static constexpr double kShrink = 1.0 - 1e-12;

  enum class Mode { scan, shared, distinct };

  /// Columns over axis au and rows over axis av: uniform, or split at the
  /// bounds bu (bv) when `quantiles`.
  struct Grid {
    int au = 0, av = 1, aw = 2, gu = 1, gv = 1;  // aw: the third axis, not gridded
    double minu = 0, minv = 0, invu = 0, invv = 0;
    bool quantiles = false;
    std::vector<double> bu, bv;

    // Monotone in the coordinate (rounding and truncation are; so is counting
    // the quantile bounds at or below it), clamped to the grid as doubles
    // before the conversion (a query may lie far outside).
    int column(double u) const {
      if (quantiles) return int(std::upper_bound(bu.begin(), bu.end(), u) - bu.begin());
      return int(std::clamp((u - minu) * invu, 0.0, double(gu - 1)));
    }
    int row(double v) const {
      if (quantiles) return int(std::upper_bound(bv.begin(), bv.end(), v) - bv.begin());
      return int(std::clamp((v - minv) * invv, 0.0, double(gv - 1)));
    }
  };

  struct Entry {
    Vec3 p;
    std::size_t index;
  };
  /// One set's points bucketed by cell (in original order within a cell),
  /// with, for each column c, the least coordinate u over the columns >= c
  /// (col_lo) and the greatest over the columns <= c (col_hi); rows alike.
  struct Set {
    std::vector<int> start, fill, cell;
    std::vector<Entry> entries;
    std::vector<double> col_lo, col_hi, row_lo, row_hi;
    double w_lo = 0.0, w_hi = 0.0;  ///< the range of the third axis (aw) over all points
  };
  /// A set's distinct positions in order of first occurrence, the index of
  /// each one's first occurrence, and for each point the position it is at.
  struct Unique {
    std::vector<Vec3> pts;
    std::vector<std::size_t> first;
    std::vector<int> rep;
  };

  static std::size_t scan(const std::vector<Vec3>& pts, const Vec3& q) {
    std::size_t best = 0;
    double bd = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < pts.size(); ++j) {
      const double d = squared_distance(q, pts[j].x(), pts[j].y(), pts[j].z());
      if (d < bd) {
        bd = d;
        best = j;
      }
    }
    return best;
  }

  /// A uniform grid of about `cells` square cells over the two widest axes of
  /// the sources' bounding box (u the widest); false where its extents leave
  /// the double range (then the plain scan).
  static bool fit(Grid& g, std::initializer_list<const std::vector<Vec3>*> sources, std::size_t cells_wanted) {
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (const std::vector<Vec3>* s : sources)
      for (const Vec3& p : *s) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
    const Vec3 ext = hi - lo;
    if (!ext.allFinite()) return false;  // an extent beyond the double range
    int order[3] = {0, 1, 2};
    std::sort(order, order + 3, [&](int i, int j) { return ext[i] > ext[j] || (ext[i] == ext[j] && i < j); });
    g.au = order[0];
    g.av = order[1];
    g.aw = order[2];
    const double eu = ext[g.au], ev = ext[g.av];
    // ev / h = sqrt(cells ev / eu) rows.
    const int cells = int(std::clamp<std::size_t>(cells_wanted, 1, std::size_t(1) << 30));
    const double rows = eu > 0 && ev > 0 ? std::sqrt(ev / eu * cells) : 0.0;  // <= sqrt(cells)
    g.gv = std::clamp(int(rows), 1, cells);
    g.gu = eu > 0 ? std::max(1, cells / g.gv) : 1;
    g.minu = lo[g.au];
    g.minv = lo[g.av];
    g.invu = eu > 0 ? g.gu / eu : 0.0;
    g.invv = ev > 0 ? g.gv / ev : 0.0;
    g.quantiles = false;
    return std::isfinite(g.invu) && std::isfinite(g.invv);  // not for extents near the underflow
  }

  /// The most points in one cell of s.
  static int largest_cell(const Set& s) {
    int most = 0;
    for (std::size_t c = 0; c + 1 < s.start.size(); ++c) most = std::max(most, s.start[c + 1] - s.start[c]);
    return most;
  }

  /// bounds[c - 1], c = 1 .. n - 1: the coordinate `axis` of pts at rank
  /// c / n (a point at or above it is in column c or beyond).
  void set_quantiles(const std::vector<Vec3>& pts, int axis, int n, std::vector<double>& bounds) {
    coords_.clear();
    for (const Vec3& p : pts) coords_.push_back(p[axis]);
    std::sort(coords_.begin(), coords_.end());
    bounds.resize(std::size_t(n - 1));
    for (int c = 1; c < n; ++c) bounds[std::size_t(c - 1)] = coords_[coords_.size() * std::size_t(c) / std::size_t(n)];
  }

  /// The distinct positions of pts (exact equality, so 0 and -0 are one).
  void distinct(const std::vector<Vec3>& pts, Unique& u) {
    std::size_t cap = 16;
    while (cap < 2 * pts.size()) cap <<= 1;
    table_.assign(cap, -1);
    u.pts.clear();
    u.first.clear();
    u.rep.resize(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const Vec3& p = pts[i];
      std::uint64_t h = 0;
      for (int a = 0; a < 3; ++a) {
        const double c = p[a] + 0.0;  // -0 + 0 is +0: one hash for equal coordinates
        std::uint64_t bits;
        std::memcpy(&bits, &c, sizeof bits);
        h = (h ^ bits) * 0x9E3779B97F4A7C15ull;
        h ^= h >> 29;
      }
      for (std::size_t slot = std::size_t(h) & (cap - 1);; slot = (slot + 1) & (cap - 1)) {
        int& at = table_[slot];
        if (at < 0) {
          at = int(u.pts.size());
          u.pts.push_back(p);
          u.first.push_back(i);
        } else if (u.pts[std::size_t(at)] != p) {
          continue;
        }
        u.rep[i] = at;
        break;
      }
    }
  }

  /// Buckets pts (point i with index (*index)[i], or i) by the cells of g.
  static void bucket(const Grid& g, const std::vector<Vec3>& pts, const std::vector<std::size_t>* index, Set& s) {
    const std::size_t n = pts.size();
    const int ncell = g.gu * g.gv;
    const double inf = std::numeric_limits<double>::infinity();
    s.start.assign(ncell + 1, 0);
    s.cell.resize(n);
    s.col_lo.assign(g.gu, inf);
    s.col_hi.assign(g.gu, -inf);
    s.row_lo.assign(g.gv, inf);
    s.row_hi.assign(g.gv, -inf);
    s.w_lo = inf;
    s.w_hi = -inf;
    for (std::size_t i = 0; i < n; ++i) {
      const double u = pts[i][g.au], v = pts[i][g.av];
      s.w_lo = std::min(s.w_lo, pts[i][g.aw]);
      s.w_hi = std::max(s.w_hi, pts[i][g.aw]);
      const int cu = g.column(u), cv = g.row(v);
      s.cell[i] = cu * g.gv + cv;
      ++s.start[s.cell[i] + 1];
      s.col_lo[cu] = std::min(s.col_lo[cu], u);
      s.col_hi[cu] = std::max(s.col_hi[cu], u);
      s.row_lo[cv] = std::min(s.row_lo[cv], v);
      s.row_hi[cv] = std::max(s.row_hi[cv], v);
    }
    for (int c = 0; c < ncell; ++c) s.start[c + 1] += s.start[c];
    s.entries.resize(n);
    s.fill.assign(s.start.begin(), s.start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) s.entries[s.fill[s.cell[i]]++] = {pts[i], index ? (*index)[i] : i};
    for (int c = g.gu - 2; c >= 0; --c) s.col_lo[c] = std::min(s.col_lo[c], s.col_lo[c + 1]);
    for (int c = 1; c < g.gu; ++c) s.col_hi[c] = std::max(s.col_hi[c], s.col_hi[c - 1]);
    for (int c = g.gv - 2; c >= 0; --c) s.row_lo[c] = std::min(s.row_lo[c], s.row_lo[c + 1]);
    for (int c = 1; c < g.gv; ++c) s.row_hi[c] = std::max(s.row_hi[c], s.row_hi[c - 1]);
  }

  /// out[index of q]: the index of the point of P nearest to q, for every
  /// entry q of Q; both bucketed by g.
  void search(const Grid& g, const Set& Q, const Set& P, std::vector<std::size_t>& out) {
    const double inf = std::numeric_limits<double>::infinity();
    for (int cu = 0; cu < g.gu; ++cu)
      for (int cv = 0; cv < g.gv; ++cv) {
        const int cell = cu * g.gv + cv;
        const int qb = Q.start[cell], qe = Q.start[cell + 1];
        if (qb == qe) continue;
        // P's points of the 3 x 3 block, one run of entries per column.
        int m = 0;
        const int r0 = std::max(cv - 1, 0), r1 = std::min(cv + 1, g.gv - 1);
        for (int c = std::max(cu - 1, 0), c1 = std::min(cu + 1, g.gu - 1); c <= c1; ++c)
          for (int e = P.start[c * g.gv + r0], end = P.start[c * g.gv + r1 + 1]; e < end; ++e, ++m) {
            const Entry& en = P.entries[e];
            cx_[m] = en.p.x();
            cy_[m] = en.p.y();
            cz_[m] = en.p.z();
            ci_[m] = double(en.index);
          }
        // Every point of P outside the block lies in a column >= cu + 2 or
        // <= cu - 2, or a row >= cv + 2 or <= cv - 2.
        const double beyond_u_hi = cu + 2 < g.gu ? P.col_lo[cu + 2] : inf;
        const double beyond_u_lo = cu - 2 >= 0 ? P.col_hi[cu - 2] : -inf;
        const double beyond_v_hi = cv + 2 < g.gv ? P.row_lo[cv + 2] : inf;
        const double beyond_v_lo = cv - 2 >= 0 ? P.row_hi[cv - 2] : -inf;
        for (int qi = qb; qi < qe; ++qi) {
          const Entry& qen = Q.entries[qi];
          const Vec3& q = qen.p;
          // The least distance to the block and the lowest index at it.
          std::size_t best;
          double bd = block_nearest(q, m, best);
          distances_ += std::size_t(m);
          const double qu = q[g.au], qv = q[g.av];
          const double gu = std::min(beyond_u_hi - qu, qu - beyond_u_lo);
          const double gv = std::min(beyond_v_hi - qv, qv - beyond_v_lo);
          const double gap = std::max(std::min(gu, gv), 0.0);
          // Every point of P is at least gw away along the third axis (a
          // window far from the other one, as a mesh squashed onto a line
          // puts it, is pruned by that gap, not found only ring by ring).
          const double gw = std::max({P.w_lo - q[g.aw], q[g.aw] - P.w_hi, 0.0});
          if (!((gap * gap + gw * gw) * kShrink > bd)) rings(g, P, q, cu, cv, gw * gw, bd, best);
          out[qen.index] = best;
        }
      }
  }

  /// The least squared distance from q to the m gathered points (+inf if
  /// none), and in `index` the lowest index at it (SIZE_MAX if none: then
  /// every later candidate is taken on its merits): the lexicographic
  /// minimum of (squared distance, index), kept per SSE2 lane in one pass
  /// (the indices as doubles, exact: a window's points number far below
  /// 2^53) and the two lanes and the odd last point merged at the end.
  double block_nearest(const Vec3& q, int m, std::size_t& index) const {
    const double inf = std::numeric_limits<double>::infinity();
    const double *cx = cx_.data(), *cy = cy_.data(), *cz = cz_.data(), *ci = ci_.data();
    double lo = inf, at = inf;  // the least distance, and the least index at it
    int j = 0;
#if defined(__SSE2__)
    const __m128d qx = _mm_set1_pd(q.x()), qy = _mm_set1_pd(q.y()), qz = _mm_set1_pd(q.z());
    __m128d lo2 = _mm_set1_pd(inf), at2 = _mm_set1_pd(inf);
    for (; j + 2 <= m; j += 2) {
      const __m128d dx = _mm_sub_pd(qx, _mm_loadu_pd(cx + j));
      const __m128d dy = _mm_sub_pd(qy, _mm_loadu_pd(cy + j));
      const __m128d dz = _mm_sub_pd(qz, _mm_loadu_pd(cz + j));
      const __m128d d = _mm_add_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy)), _mm_mul_pd(dz, dz));
      const __m128d i = _mm_loadu_pd(ci + j);
      const __m128d lower = _mm_cmplt_pd(d, lo2), tie = _mm_cmpeq_pd(d, lo2);
      const __m128d kept = _mm_or_pd(_mm_and_pd(tie, _mm_min_pd(at2, i)), _mm_andnot_pd(tie, at2));
      at2 = _mm_or_pd(_mm_and_pd(lower, i), _mm_andnot_pd(lower, kept));
      lo2 = _mm_min_pd(lo2, d);
    }
    const double lo_a = _mm_cvtsd_f64(lo2), lo_b = _mm_cvtsd_f64(_mm_unpackhi_pd(lo2, lo2));
    const double at_a = _mm_cvtsd_f64(at2), at_b = _mm_cvtsd_f64(_mm_unpackhi_pd(at2, at2));
    lo = std::min(lo_a, lo_b);
    at = lo_a < lo_b ? at_a : lo_b < lo_a ? at_b : std::min(at_a, at_b);
#endif
    for (; j < m; ++j) {
      const double d = squared_distance(q, cx[j], cy[j], cz[j]);
      if (d < lo) {
        lo = d;
        at = ci[j];
      } else if (d == lo) {
        at = std::min(at, ci[j]);
      }
    }
    index = at < inf ? std::size_t(at) : std::numeric_limits<std::size_t>::max();
    return lo;
  }

  /// Continues the search for q (in cell (qc, qr) of g, its 3 x 3 block
  /// done) ring by ring from ring 2, lexicographically on (squared distance,
  /// index). gw2: a lower bound of every point's squared gap along the third
  /// axis.
  void rings(const Grid& g, const Set& P, const Vec3& q, int qc, int qr, double gw2, double& bd,
             std::size_t& best) const {
    const double qu = q[g.au], qv = q[g.av];
    auto scan_cell = [&](int cu, int cv) {
      const int cell = cu * g.gv + cv;
      distances_ += std::size_t(P.start[cell + 1] - P.start[cell]);
      for (int e = P.start[cell], end = P.start[cell + 1]; e < end; ++e) {
        const Entry& en = P.entries[e];
        const double d = squared_distance(q, en.p.x(), en.p.y(), en.p.z());
        if (d < bd || (d == bd && en.index < best)) {
          bd = d;
          best = en.index;
        }
      }
    };
    // Lower bounds on the coordinate gap to the points of column (row) c:
    // their coordinates lie between the least over the columns >= c and the
    // greatest over the columns <= c (the query's own column too, which a
    // query outside the grid is clamped to).
    auto gap_u = [&](int c) {
      return c > qc ? P.col_lo[c] - qu : c < qc ? qu - P.col_hi[c] : std::max(P.col_lo[c] - qu, qu - P.col_hi[c]);
    };
    auto gap_v = [&](int c) {
      return c > qr ? P.row_lo[c] - qv : c < qr ? qv - P.row_hi[c] : std::max(P.row_lo[c] - qv, qv - P.row_hi[c]);
    };
    auto pruned = [&](double gu, double gv) {
      gu = std::max(gu, 0.0);
      gv = std::max(gv, 0.0);
      return (gu * gu + gv * gv + gw2) * kShrink > bd;
    };
    auto visit = [&](int cu, int cv) {
      if (!pruned(gap_u(cu), gap_v(cv))) scan_cell(cu, cv);
    };
    const int kmax = std::max({qc, g.gu - 1 - qc, qr, g.gv - 1 - qr});
    for (int k = 2; k <= kmax; ++k) {
      // Every point of ring k or beyond lies in a column >= qc + k or <= qc - k,
      // or a row >= qr + k or <= qr - k.
      double gap = std::numeric_limits<double>::infinity();
      if (qc + k < g.gu) gap = std::min(gap, P.col_lo[qc + k] - qu);
      if (qc - k >= 0) gap = std::min(gap, qu - P.col_hi[qc - k]);
      if (qr + k < g.gv) gap = std::min(gap, P.row_lo[qr + k] - qv);
      if (qr - k >= 0) gap = std::min(gap, qv - P.row_hi[qr - k]);
      if (pruned(gap, 0.0)) break;
      const int c0 = std::max(qc - k, 0), c1 = std::min(qc + k, g.gu - 1);
      if (qr - k >= 0)
        for (int c = c0; c <= c1; ++c) visit(c, qr - k);
      if (qr + k < g.gv)
        for (int c = c0; c <= c1; ++c) visit(c, qr + k);
      const int rr0 = std::max(qr - k + 1, 0), rr1 = std::min(qr + k - 1, g.gv - 1);
      if (qc - k >= 0)
        for (int r = rr0; r <= rr1; ++r) visit(qc - k, r);
      if (qc + k < g.gu)
        for (int r = rr0; r <= rr1; ++r) visit(qc + k, r);
    }
  }

  Mode mode_ = Mode::scan;
  const std::vector<Vec3>* pts_[2] = {nullptr, nullptr};
  Grid shared_, own_;     ///< the grid of both sets; of one target's distinct positions
  Set sets_[2];           ///< both sets by shared_
  Set target_, queries_;  ///< a target's and the queries' distinct positions by own_
  Unique unique_[2];
  std::vector<std::size_t> answer_;  ///< per distinct query, its nearest point
  std::vector<int> table_;           ///< distinct()'s hash table
  std::vector<double> coords_;
  std::vector<double> cx_, cy_, cz_, ci_;  ///< the gathered block: coordinates, indices (exact as doubles)

 public:
  /// Squared distances measured since construction (the tests bound it).
  mutable std::size_t distances_ = 0;
};

/// For each query, the index of its nearest point (see WindowNearest); a
/// hook for the tests, which compare it with a plain scan.
std::size_t nearest_indices(const std::vector<Vec3>& points, const std::vector<Vec3>& queries,
                            std::vector<std::size_t>& out) {
  WindowNearest nn;
  nn.build(queries, points);
  nn.nearest(0, out);
  return nn.distances_;
}

}  // namespace detail

struct detail::MsdmScratch::Impl {
  VisitedSet visited;
  std::vector<int> queue;
  Window x, y;
  detail::WindowNearest nearest;
  std::vector<std::size_t> near_x, near_y;  ///< per point of x, its nearest in y; and the other way
};

detail::MsdmScratch::MsdmScratch() : impl(std::make_unique<Impl>()) {}
detail::MsdmScratch::~MsdmScratch() = default;
detail::MsdmScratch::MsdmScratch(MsdmScratch&&) noexcept = default;

namespace {

using MsdmScratch = detail::MsdmScratch::Impl;

/// Larger root t in [0, 1] of |p + t e - o| = r for p inside and p + e outside.
inline double crossing(const Vec3& o, double r, const Vec3& p, const Vec3& e) {
  const Vec3 w = p - o;
  const double a = e.dot(e);
  if (!(a > 0.0)) return 0.0;
  const double b = 2.0 * e.dot(w), c = w.dot(w) - r * r;
  const double disc = std::max(0.0, b * b - 4.0 * a * c);
  return std::clamp((-b + std::sqrt(disc)) / (2.0 * a), 0.0, 1.0);
}

/// Window of radius r around `centre` (curvature `centre_c`) on surface s:
/// flood breadth-first from the seed vertices inside the sphere over edges
/// whose both ends are inside; every reached vertex once, and one edge point
/// (eq. 9: curvature linear along the edge) where an edge from a reached
/// vertex to an outside vertex crosses the sphere.
///
/// `centre_vertex` >= 0: the centre is that vertex, the only seed. Otherwise
/// the centre is a point of triangle `seeds` (projection mode) and the
/// triangle's vertices inside the sphere seed the flood.
void build_window(const Surface& s, const std::vector<double>& k, const Vec3& centre, double centre_c,
                  int centre_vertex, const std::array<int, 3>* seeds, double r, double sigma, MsdmScratch& sc,
                  Window& win) {
  win.clear();
  const double r2 = r * r;
  const double inv2s2 = sigma > 0 ? 1.0 / (2.0 * sigma * sigma) : 0.0;
  auto add = [&](const Vec3& p, double c) {
    win.p.push_back(p);
    win.c.push_back(c);
    if (sigma > 0) win.w.push_back(std::exp(-(p - centre).squaredNorm() * inv2s2));
  };
  add(centre, centre_c);
  sc.visited.reset(s.vertex_count());
  sc.queue.clear();
  if (centre_vertex >= 0) {
    sc.visited.insert(centre_vertex);
    sc.queue.push_back(centre_vertex);
  } else {
    for (int q : *seeds)
      if ((s.points[q] - centre).squaredNorm() <= r2 && sc.visited.insert(q)) {
        sc.queue.push_back(q);
        add(s.points[q], k[q]);
      }
  }
  for (std::size_t head = 0; head < sc.queue.size(); ++head) {
    const int p = sc.queue[head];
    const Vec3& pp = s.points[p];
    for (int j = s.adj_begin[p], end = s.adj_end[p]; j < end; ++j) {
      const int q = s.adj_target[j];
      const Vec3& pq = s.points[q];
      if ((pq - centre).squaredNorm() <= r2) {
        if (sc.visited.insert(q)) {
          sc.queue.push_back(q);
          add(pq, k[q]);
        }
      } else {
        const double t = crossing(centre, r, pp, pq - pp);
        add(pp + t * (pq - pp), (1.0 - t) * k[p] + t * k[q]);
      }
    }
  }
}

/// The window's weighted mean and variance (eq. 10, 1/n sigma^2), into it.
/// Unweighted windows (no Gaussian: w empty) take every weight as 1, which
/// multiplies exactly: the same sums as with the 1s stored.
void set_moments(Window& w) {
  const std::size_t n = w.c.size();
  const bool weighted = !w.w.empty();
  double wsum = 0, mu = 0;
  if (weighted) {
    for (std::size_t i = 0; i < n; ++i) {
      wsum += w.w[i];
      mu += w.w[i] * w.c[i];
    }
  } else {
    wsum = double(n);
    for (std::size_t i = 0; i < n; ++i) mu += w.c[i];
  }
  mu /= wsum;
  double var = 0;
  if (weighted)
    for (std::size_t i = 0; i < n; ++i) var += w.w[i] * (w.c[i] - mu) * (w.c[i] - mu);
  else
    for (std::size_t i = 0; i < n; ++i) var += (w.c[i] - mu) * (w.c[i] - mu);
  w.mu = mu;
  w.var = var / wsum;
  w.wsum = wsum;
}

/// sigma_xy^x of eq. 11: for each point i of a, the nearest point of b,
/// `nearest[i]` (ties: the first in b's order).
double cross_covariance(const Window& a, const Window& b, const std::vector<std::size_t>& nearest) {
  double sum = 0;
  if (a.w.empty())
    for (std::size_t i = 0; i < a.p.size(); ++i) sum += (a.c[i] - a.mu) * (b.c[nearest[i]] - b.mu);
  else
    for (std::size_t i = 0; i < a.p.size(); ++i) sum += a.w[i] * (a.c[i] - a.mu) * (b.c[nearest[i]] - b.mu);
  return sum / a.wsum;
}

}  // namespace

double msdm_from_moments(double mL, double mC, double mS, const MsdmWeights& w) {
  return std::cbrt(w.alpha * mL + w.beta * mC + w.gamma * mS);
}

double MsdmResult::value_with(const MsdmWeights& w) const { return msdm_from_moments(moment_L, moment_C, moment_S, w); }

bool same_connectivity(const Surface& a, const Surface& b) {
  return a.vertex_count() == b.vertex_count() && a.triangles == b.triangles;
}

detail::MsdmTerms detail::msdm_terms(const Surface& x, const std::vector<double>& kx, const Surface& y,
                                     const std::vector<double>& ky, int v, const SurfacePoint* projection, double rw,
                                     double sigma, MsdmScratch& scratch, MsdmWindow* reference,
                                     bool reference_ready) {
  MsdmScratch::Impl& sc = *scratch.impl;
  Window& wx = reference ? *reference : sc.x;
  if (!(reference && reference_ready)) {
    build_window(x, kx, x.points[v], kx[v], v, nullptr, rw, sigma, sc, wx);
    set_moments(wx);
  }
  if (projection) {
    const auto& t = y.triangles[projection->face];
    const Vec3& c = projection->point;
    // Curvature at the centre: barycentric in its triangle.
    const Vec3 n = (y.points[t[1]] - y.points[t[0]]).cross(y.points[t[2]] - y.points[t[0]]);
    double b[3];
    for (int i = 0; i < 3; ++i)
      b[i] = std::max(0.0, (y.points[t[(i + 1) % 3]] - c).cross(y.points[t[(i + 2) % 3]] - c).dot(n));
    const double bs = b[0] + b[1] + b[2];
    const double cc = bs > 0 ? (b[0] * ky[t[0]] + b[1] * ky[t[1]] + b[2] * ky[t[2]]) / bs
                             : (ky[t[0]] + ky[t[1]] + ky[t[2]]) / 3.0;
    // A closest point that is a vertex of Y: that vertex's own window, so
    // that a mesh compared with itself in projection mode gives 0.
    int at_vertex = -1;
    for (int q : t)
      if (y.points[q] == c) at_vertex = q;
    if (at_vertex >= 0)
      build_window(y, ky, c, ky[at_vertex], at_vertex, nullptr, rw, sigma, sc, sc.y);
    else
      build_window(y, ky, c, cc, -1, &t, rw, sigma, sc, sc.y);
  } else {
    build_window(y, ky, y.points[v], ky[v], v, nullptr, rw, sigma, sc, sc.y);
  }
  Window& wy = sc.y;
  set_moments(wy);
  WindowStats st;
  st.mu_x = wx.mu;
  st.mu_y = wy.mu;
  st.var_x = wx.var;
  st.var_y = wy.var;
  // eq. 12: the mean of the two nearest-neighbour covariances.
  sc.nearest.build(wx.p, wy.p);
  sc.nearest.nearest(0, sc.near_x);
  sc.nearest.nearest(1, sc.near_y);
  st.sigma_xy = 0.5 * (cross_covariance(wx, wy, sc.near_x) + cross_covariance(wy, wx, sc.near_y));
  const StructureTerms t = structure_terms(st);
  MsdmTerms out;
  out.L3 = t.L * t.L * t.L;
  out.C3 = t.C * t.C * t.C;
  out.S3 = t.S * t.S * t.S;
  out.samples = wx.p.size() + wy.p.size();
  return out;
}

double detail::lmsdm(const MsdmTerms& t, const MsdmWeights& w) {
  return std::cbrt(w.alpha * t.L3 + w.beta * t.C3 + w.gamma * t.S3);  // eq. 14, a = 3
}

void detail::check_options(const MsdmOptions& opt) {
  const MsdmWeights& w = opt.weights;
  const auto weight_ok = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!weight_ok(w.alpha) || !weight_ok(w.beta) || !weight_ok(w.gamma) || !(w.alpha + w.beta + w.gamma > 0.0))
    throw Error("MSDM: the weights must be finite, non-negative and not all 0");
  const auto radius_ok = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!radius_ok(opt.curvature_radius) || !radius_ok(opt.window_radius) ||
      (opt.gaussian && !radius_ok(opt.gaussian_sigma)))
    throw Error("MSDM: the curvature radius, the window radius and the Gaussian sigma must be positive");
}

MsdmResult msdm(const Surface& x, const Surface& y, const MsdmOptions& opt) {
  detail::check_options(opt);
  if (!opt.project && !same_connectivity(x, y))
    throw Error("MSDM needs two meshes of the same connectivity (" + std::to_string(x.vertex_count()) +
                " vertices / " + std::to_string(x.face_count()) + " faces against " +
                std::to_string(y.vertex_count()) + " / " + std::to_string(y.face_count()) +
                "): use MSDM2, or MSDM's projection mode (--project)");
  const int threads = resolve_threads(opt.threads);
  const double maxdim = x.maxdim();  // the reference's; same absolute radii on both meshes
  if (!(maxdim > 0.0) || !std::isfinite(maxdim))
    throw Error("MSDM: the reference's bounding box has no extent (all its vertices coincide)");
  check_metric_input("MSDM", x, y);
  const double rc = opt.curvature_radius * maxdim;
  const double rw = opt.window_radius * maxdim;
  const double sigma = opt.gaussian ? opt.gaussian_sigma * maxdim : 0.0;
  const std::vector<double> kx = curvature_field(x, rc, maxdim, threads);
  const std::vector<double> ky = curvature_field(y, rc, maxdim, threads);

  const int nv = int(x.vertex_count());
  std::vector<SurfacePoint> proj;
  if (opt.project) proj = closest_points(ClosestPointIndex(y, threads), x.points, threads, &x.locality);

  MsdmResult res;
  res.local.assign(nv, 0.0);
  std::vector<double> L3(nv, 0.0), C3(nv, 0.0), S3(nv, 0.0);
  std::size_t samples = 0;
#pragma omp parallel num_threads(threads) reduction(+ : samples)
  {
    detail::MsdmScratch sc;
#pragma omp for schedule(dynamic, 128)
    for (int i = 0; i < nv; ++i) {
      const int v = x.vertex_in_locality_order(i);
      if (x.isolated(v) || (!opt.project && y.isolated(v))) continue;
      const detail::MsdmTerms t = detail::msdm_terms(x, kx, y, ky, v, opt.project ? &proj[v] : nullptr, rw, sigma, sc);
      L3[v] = t.L3;
      C3[v] = t.C3;
      S3[v] = t.S3;
      res.local[v] = detail::lmsdm(t, opt.weights);
      samples += t.samples;
    }
  }
  // eq. 15's means, summed per block as the incremental engine sums them.
  auto counted = [&](int v) { return !x.isolated(v) && (opt.project || !y.isolated(v)); };
  BlockedSum sum;
  std::size_t windows = 0;
  sum.set_all(nv, counted, [&](int v) { return L3[v]; });
  sum.total(res.moment_L, windows);
  sum.set_all(nv, counted, [&](int v) { return C3[v]; });
  sum.total(res.moment_C, windows);
  sum.set_all(nv, counted, [&](int v) { return S3[v]; });
  sum.total(res.moment_S, windows);
  if (windows) {
    res.moment_L /= windows;
    res.moment_C /= windows;
    res.moment_S /= windows;
  }
  res.windows = windows;
  res.samples = samples;
  res.value = res.value_with(opt.weights);  // eq. 15
  return res;
}

double psychometric(double x, double a, double b) {
  // eq. 17 with the standard normal CDF (the paper prints 1/(2 pi) for 1/sqrt(2 pi)).
  return 1.0 - 0.5 * std::erfc(-(a + b * x) / std::sqrt(2.0));
}

double psychometric_inverse(double score, double a, double b) {
  // 1 - Phi(a + b x) = score  =>  a + b x = Phi^-1(1 - score).
  if (!(score > 0.0 && score < 1.0) || b == 0.0)
    throw Error("a predicted opinion score must lie strictly between 0 and 1");
  // Phi^-1 by Newton on erfc, from a rational start; converges in a few steps.
  const double p = 1.0 - score;
  double z = 0.0;
  for (int i = 0; i < 100; ++i) {
    const double f = 0.5 * std::erfc(-z / std::sqrt(2.0)) - p;
    const double df = std::exp(-0.5 * z * z) / std::sqrt(2.0 * M_PI);
    const double step = f / df;
    z -= std::clamp(step, -2.0, 2.0);
    if (std::fabs(step) < 1e-15) break;
  }
  return (z - a) / b;
}

}  // namespace msdm
