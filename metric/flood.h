// The outward flood shared by the curvature region (SPEC "Curvature" steps
// 1-4) and the MSDM2 window (SPEC "MSDM2" step 2): from a centre vertex o,
// visit vertices p and look at every edge p -> q that points away from the
// centre (p == o, or e . (p - o) > 0). What an edge contributes, and whether
// the walk goes on into q, is the caller's.
#pragma once

#include "metric/surface.h"

#include <algorithm>
#include <cstdint>
#include <utility>
#include <vector>

namespace msdm {

/// Visited marks that cost nothing to clear: a vertex is visited when its
/// stamp equals the current walk's stamp.
class VisitedSet {
 public:
  void reset(std::size_t n) {
    if (stamp_.size() != n) stamp_.assign(n, 0);
    if (++current_ == 0) {
      std::fill(stamp_.begin(), stamp_.end(), 0u);
      current_ = 1;
    }
  }
  bool contains(int v) const { return stamp_[v] == current_; }
  /// Marks v; true when it was not marked yet.
  bool insert(int v) {
    if (stamp_[v] == current_) return false;
    stamp_[v] = current_;
    return true;
  }

 private:
  std::vector<std::uint32_t> stamp_;
  std::uint32_t current_ = 0;
};

/// Per-thread scratch of a flood; reused from walk to walk (no allocation once
/// warm). A vertex's mark holds the walk's stamp and the regions that reached
/// it, so that nothing needs clearing between walks.
struct FloodScratch {
  std::vector<std::uint32_t> mark;              // (stamp << 8) | regions that reached the vertex
  std::uint32_t stamp = 0;
  /// (regions it brings to its edges) << 32 | vertex. One 64-bit word, built
  /// in a register: a pair written as two 32-bit halves and read back whole
  /// stalled the walk on store forwarding.
  std::vector<std::uint64_t> stack;

  /// Starts a walk over n vertices; returns its tag (stamp << 8).
  std::uint32_t begin(std::size_t n) {
    if (mark.size() != n) {
      mark.assign(n, 0u);
      stamp = 0;
    }
    if (++stamp == (1u << 24)) {
      std::fill(mark.begin(), mark.end(), 0u);
      stamp = 1;
    }
    stack.clear();
    return stamp << 8;
  }
};

/// At most this many nested regions share one walk (a byte of the mark).
constexpr int kFloodRegions = 8;

/// The outward flood of several nested regions at once (SPEC: the curvature
/// regions of the scales, the windows of the scales, each a sphere around the
/// centre, the larger containing the smaller). Region j alone is the walk
/// that visits the vertices the callback lets it enter; together, the walk
/// carries per vertex the set of regions that reached it and presents every
/// edge p -> q once, with `bits`, the regions that reached p (and look at the
/// edge), and `reached`, those that already reached q. The callback returns
/// the regions (a subset of `bits`) that enter q; q is then marked and queued
/// for those not in `reached`.
///
/// Restricted to one region, the stack's pushes and pops are exactly those of
/// that region's own depth-first walk, in the same order (an entry without
/// region j only ever queues entries without it), so each region sees its
/// edges in the order of its own walk: the same sums in the same order, bit
/// for bit. `all` has at most kFloodRegions bits.
///
/// edge(p, k, q, e, w, bits, reached): k is the edge's index in the surface's
/// adjacency, e = q - p, w = p - centre. Only edges that point away from the
/// centre (p == centre, or e . w > 0) are presented. Depth-first, like the
/// reference implementation. `pos(i)` gives vertex i's position (the caller
/// may keep positions in a layout of its own, next to the data it reads).
template <class PosFn, class EdgeFn>
void flood_nested(const Surface& s, int centre, unsigned all, FloodScratch& scratch, PosFn&& pos, EdgeFn&& edge) {
  const std::uint32_t tag = scratch.begin(s.vertex_count());
  std::uint32_t* mark = scratch.mark.data();
  auto& stack = scratch.stack;
  mark[centre] = tag | all;
  stack.push_back(std::uint64_t(all) << 32 | std::uint32_t(centre));
  const Vec3 o = pos(centre);
  const int* adj_begin = s.adj_begin.data();
  const int* adj_end = s.adj_end.data();
  const int* adj_target = s.adj_target.data();
  while (!stack.empty()) {
    const std::uint64_t top = stack.back();
    stack.pop_back();
    const int p = int(std::uint32_t(top));
    const unsigned bits = unsigned(top >> 32);
    const Vec3 pp = pos(p);
    const Vec3 w = pp - o;
    // The outward test of 32 edges at a time, as a bit mask made without
    // branches: about half of a vertex's edges point away from the centre, in
    // no order a branch predictor could learn. The edges are then presented
    // in their order, as before.
    for (int k0 = adj_begin[p], end = adj_end[p]; k0 < end; k0 += 32) {
      const int n = std::min(32, end - k0);
      std::uint32_t outward = 0;
      if (p == centre) {
        outward = n == 32 ? ~0u : (1u << n) - 1u;
      } else {
        for (int i = 0; i < n; ++i) outward |= std::uint32_t((pos(adj_target[k0 + i]) - pp).dot(w) > 0.0) << i;
      }
      for (; outward != 0; outward &= outward - 1) {
        const int k = k0 + __builtin_ctz(outward);
        const int q = adj_target[k];
        const Vec3 e = pos(q) - pp;
        const std::uint32_t mq = mark[q];
        const unsigned reached = (mq & ~0xffu) == tag ? (mq & 0xffu) : 0u;
        const unsigned fresh = unsigned(edge(p, k, q, e, w, bits, reached)) & ~reached;
        if (fresh) {
          mark[q] = tag | reached | fresh;
          stack.push_back(std::uint64_t(fresh) << 32 | std::uint32_t(q));
        }
      }
    }
  }
}

/// Handle given to flood_outward's edge callback: `visit(q)` lets the walk
/// enter q (the edge's end) and says whether q was new.
class FloodWalk {
 public:
  explicit FloodWalk(bool reached) : reached_(reached) {}
  bool visit(int) {
    if (reached_ || enter_) return false;
    enter_ = true;
    return true;
  }
  bool entered() const { return enter_; }

 private:
  bool reached_, enter_ = false;
};

/// The flood of one region: calls edge(walk, p, k, q, e, w) for every edge
/// p -> q that points away from `centre` (see flood_nested), over the vertices
/// the callback chose to visit.
template <class PosFn, class EdgeFn>
void flood_outward(const Surface& s, int centre, FloodScratch& scratch, PosFn&& pos, EdgeFn&& edge) {
  flood_nested(s, centre, 1u, scratch, std::forward<PosFn>(pos),
               [&edge](int p, int k, int q, const Vec3& e, const Vec3& w, unsigned, unsigned reached) {
                 FloodWalk walk(reached != 0);
                 edge(walk, p, k, q, e, w);
                 return walk.entered() ? 1u : 0u;
               });
}

/// flood_outward over the surface's own positions.
template <class EdgeFn>
void flood_outward(const Surface& s, int centre, FloodScratch& scratch, EdgeFn&& edge) {
  flood_outward(
      s, centre, scratch, [&s](int i) -> const Vec3& { return s.points[i]; }, std::forward<EdgeFn>(edge));
}

}  // namespace msdm
