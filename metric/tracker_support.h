// Pieces the incremental trackers share (Msdm2Tracker, Msdm2ReverseTracker,
// MsdmTracker): deduplicating vertex lists, the curvature regions an edit
// reaches, and a vertex grid that follows the edited surface.
#pragma once

#include "metric/curvature.h"
#include "metric/flood.h"
#include "metric/msdm2_tracker.h"
#include "metric/pooled_sum.h"
#include "metric/vertex_grid.h"

#include <omp.h>

#include <algorithm>
#include <cstdint>
#include <tuple>
#include <utility>
#include <vector>

namespace msdm {

/// Window samples (of the windows an update recomputes, counted in their
/// previous state) above which the update recomputes them as an OpenMP team:
/// about a quarter of a millisecond of work, so that the team's wake-up costs
/// a few percent. Smaller updates (coarse meshes, few windows) stay on the
/// calling thread (bench/RESULTS.md, "Incremental engine").
constexpr std::size_t kParallelSamples = 8192;

/// Builds lists of vertices in which each appears once (stamps, O(1) reset).
class UniqueList {
 public:
  /// Starts a new list over `n` vertices: `out` is cleared and filled by add().
  void start(std::size_t n, std::vector<int>& out) {
    if (stamp_.size() != n) stamp_.assign(n, 0);
    if (++id_ == 0) {
      std::fill(stamp_.begin(), stamp_.end(), 0u);
      id_ = 1;
    }
    out_ = &out;
    out.clear();
  }
  /// Marks v without listing it (it will not be added).
  bool mark(int v) {
    if (stamp_[v] == id_) return false;
    stamp_[v] = id_;
    return true;
  }
  void add(int v) {
    if (mark(v)) out_->push_back(v);
  }
  /// Adds every vertex of `grid` within `radius` of p.
  void add_near(const VertexGrid& grid, const Vec3& p, double radius, const std::vector<Vec3>& points) {
    grid.for_each_near(p, radius, points, [&](int v) { add(v); });
  }

 private:
  std::vector<std::uint32_t> stamp_;
  std::uint32_t id_ = 0;
  std::vector<int>* out_ = nullptr;
};

/// Grid queries that would test more vertices than this (cells where
/// hundreds of vertices are piled, or a fine sound mesh) first try to follow
/// the surface (SurfaceReach).
constexpr std::size_t kCrowdedQuery = 256;

/// The radius queries of the incremental trackers from a vertex: which
/// curvature regions (SPEC curvature) or windows (SPEC MSDM2 step 2) of
/// radius r can visit vertex v. Both are floods from their centre c through
/// vertices within r of c, so one that visits v reaches it along vertices
/// within r of c, hence within 2r of v: c is within r of v, and a flood from
/// v through vertices within 2r of v reaches it. Where the grid's cells
/// around v are crowded, that flood is tried first, and kept when it visits
/// fewer vertices than an eighth of the grid's candidates: then the list
/// holds the connected centres only. A pile of vertices at one point (a
/// writer that left them at the origin), each joined to the rest of the
/// surface by long edges, is so one query's few connected vertices instead
/// of the pile; on a sound surface the flood would visit more than the grid
/// tests, gives up and the grid answers.
class SurfaceReach {
 public:
  /// Adds to `u` the vertices of `grid` within `radius` of s.points[v], or
  /// (crowded) those of them a flood from v reaches.
  void add_near(const VertexGrid& grid, const Surface& s, int v, double radius, UniqueList& u) {
    std::size_t candidates = 0;
    if (!answered_by_flood(grid, s, v, radius, u, candidates)) u.add_near(grid, s.points[v], radius, s.points);
  }
  /// add_near() of every vertex of `centres` (vertices close together: what
  /// an edit reached), the same vertices, with the grid's cells walked once
  /// for them all (VertexGrid::for_each_near_any) rather than once per
  /// centre: their boxes overlap almost wholly, and on a coarse mesh most of
  /// their cells are empty. When the cells around them all hold at most
  /// kCrowdedQuery vertices, so do each one's (its cells are among them):
  /// the grid answers for every centre. Otherwise each centre is looked at
  /// as add_near() does, and those the grid answers are answered together.
  void add_near_all(const VertexGrid& grid, const Surface& s, const std::vector<int>& centres, double radius,
                    UniqueList& u) {
    if (centres.empty()) return;
    auto add = [&u](int q) { u.add(q); };
    BoxBuilder all;
    for (int v : centres) all.add(s.points[v]);
    const std::size_t total = grid.candidates(all.box.min, all.box.max, radius);
    if (total <= kCrowdedQuery) {
      grid.for_each_near_union(
          centres.size(), [&](std::size_t i) -> const Vec3& { return s.points[centres[i]]; }, all.box, radius,
          s.points, add);
      return;
    }
    by_grid_.clear();
    BoxBuilder box;
    std::size_t own = 0;  // vertices of the grid-answered centres' own boxes, together
    for (int v : centres) {
      std::size_t candidates = 0;
      if (answered_by_flood(grid, s, v, radius, u, candidates)) continue;
      by_grid_.push_back(v);
      box.add(s.points[v]);
      own += candidates;
    }
    if (by_grid_.empty()) return;
    grid.for_each_near_any(
        by_grid_.size(), [&](std::size_t i) -> const Vec3& { return s.points[by_grid_[i]]; }, box.box, radius, own,
        s.points, add);
  }
  /// Adds to `u` the centres of the regions of radius `radius` on s that
  /// can read what `edit` changed: those near its moved and rewired
  /// vertices, and near the moved vertices' old positions.
  void add_near_edit(const VertexGrid& grid, const Surface& s, const SurfaceEdit& edit, double radius, UniqueList& u) {
    edited_.assign(edit.moved.begin(), edit.moved.end());
    edited_.insert(edited_.end(), edit.rewired.begin(), edit.rewired.end());
    add_near_all(grid, s, edited_, radius, u);
    for (const Vec3& p : edit.old_positions) add_near_old(grid, p, radius, s.points, u);
  }
  /// Adds to `u` the vertices of `grid` within `radius` of p, a point an
  /// edit took a vertex from (its old position, or a removed vertex's);
  /// nothing where crowded. The caller also queries from every vertex the
  /// edit moved or rewired, and from every neighbour of those (see
  /// SurfaceEdit: a moved vertex's neighbours are rewired): a region that
  /// visited p reached it through one of them, which stayed in place, joined
  /// to the region's centre by the same vertices.
  void add_near_old(const VertexGrid& grid, const Vec3& p, double radius, const std::vector<Vec3>& points,
                    UniqueList& u) const {
    if (grid.candidates(p, radius) <= kCrowdedQuery) u.add_near(grid, p, radius, points);
  }

 private:
  /// add_near()'s crowded case: where v's cells hold more than
  /// kCrowdedQuery vertices (`candidates`, set either way) and the flood from
  /// v visits fewer than an eighth of them, adds the flood's vertices within
  /// `radius` of v and in the grid, and returns true; else the grid answers
  /// (false, nothing added).
  bool answered_by_flood(const VertexGrid& grid, const Surface& s, int v, double radius, UniqueList& u,
                         std::size_t& candidates) {
    const Vec3& p = s.points[v];
    candidates = grid.candidates(p, radius);
    if (candidates <= kCrowdedQuery || !flood(s, v, 2.0 * radius, candidates / 8)) return false;
    const double r2 = radius * radius;
    for (int q : visited_)
      if ((s.points[q] - p).squaredNorm() <= r2 && grid.contains(q)) u.add(q);
    return true;
  }
  /// Floods from v through vertices within `reach` of it into visited_;
  /// false as soon as it visits more than `budget`.
  bool flood(const Surface& s, int v, double reach, std::size_t budget) {
    if (stamp_.size() != s.points.size()) stamp_.assign(s.points.size(), 0u), id_ = 0;
    if (++id_ == 0) std::fill(stamp_.begin(), stamp_.end(), 0u), id_ = 1;
    const Vec3& p = s.points[v];
    const double reach2 = reach * reach;
    visited_.assign(1, v);
    stamp_[v] = id_;
    for (std::size_t i = 0; i < visited_.size(); ++i) {
      const int q = visited_[i];
      for (int k = s.adj_begin[q]; k < s.adj_end[q]; ++k) {
        const int t = s.adj_target[k];
        if (stamp_[t] == id_ || (s.points[t] - p).squaredNorm() > reach2) continue;
        stamp_[t] = id_;
        if (visited_.size() >= budget) return false;
        visited_.push_back(t);
      }
    }
    return true;
  }
  std::vector<std::uint32_t> stamp_;
  std::uint32_t id_ = 0;
  std::vector<int> visited_;
  std::vector<int> edited_;  // add_near_edit's centres
  std::vector<int> by_grid_;  // add_near_all's centres the grid answers
};

/// The SPEC curvature scalar k (radius r) of every vertex of `list` on s,
/// into out[i]; on the calling thread for small lists (waking a team costs
/// more than they do).
inline void curvature_of(const Surface& s, const std::vector<int>& list, double r, double maxdim, int threads,
                         std::vector<FloodScratch>& scratch, std::vector<double>& out) {
  const int n = int(list.size());
  out.resize(n);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 16) if (n > 2048)
  for (int i = 0; i < n; ++i)
    out[i] = curvature_scalar(vertex_curvature(s, list[i], r, scratch[omp_get_thread_num()]), maxdim);
}

/// A VertexGrid over the non-isolated vertices of an edited surface, with the
/// record of its changes during a trial.
class SurfaceGrid {
 public:
  void build(const Surface& s, double cell) {
    std::vector<char> present(s.vertex_count());
    for (std::size_t v = 0; v < present.size(); ++v) present[v] = !s.isolated(int(v));
    grid_.build(s.points, present, s.bbox, cell);
  }
  /// Follows the moves and removals of `edit` (s holds the new state);
  /// recorded when `record`.
  void follow(const Surface& s, const SurfaceEdit& edit, bool record) {
    for (std::size_t i = 0; i < edit.moved.size(); ++i) {
      const int v = edit.moved[i];
      if (!grid_.contains(v)) continue;
      if (record) moved_.push_back({v, edit.old_positions[i]});
      grid_.erase(v);
      grid_.insert(v, s.points[v]);
    }
    for (int v : edit.removed)
      if (grid_.contains(v)) {
        if (record) removed_.push_back(v);
        grid_.erase(v);
      }
  }
  /// Undoes the recorded changes (s holds the restored state) and forgets them.
  void undo(const Surface& s) {
    for (auto it = moved_.rbegin(); it != moved_.rend(); ++it) {
      grid_.erase(it->first);
      grid_.insert(it->first, it->second);
    }
    for (int v : removed_) grid_.insert(v, s.points[v]);
    forget();
  }
  void forget() {
    moved_.clear();
    removed_.clear();
  }
  const VertexGrid& grid() const { return grid_; }

 private:
  VertexGrid grid_;
  std::vector<std::pair<int, Vec3>> moved_;
  std::vector<int> removed_;
};

/// What recombine() overwrote during a trial: old local values and blocks.
struct PoolJournal {
  std::vector<std::pair<int, double>> local;
  std::vector<std::tuple<int, double, std::uint32_t>> block;
  /// Restores them (newest first).
  void undo(std::vector<double>& locals, BlockedSum& pooled) const {
    for (auto it = local.rbegin(); it != local.rend(); ++it) locals[it->first] = it->second;
    for (auto it = block.rbegin(); it != block.rend(); ++it)
      pooled.restore(std::get<0>(*it), std::get<1>(*it), std::get<2>(*it));
  }
};

/// Sets locals[v] = combine(v) for every vertex of `touched` (each once;
/// `unique` over `n` vertices) and re-adds the pooled sum of local^3 of the
/// blocks they fall in (`counted(v)`: v is pooled); `blocks` is a buffer.
/// Records what it overwrites in *journal when given.
template <class Combine, class Counted>
void recombine(const std::vector<int>& touched, std::size_t n, UniqueList& unique, std::vector<int>& blocks,
               std::vector<double>& locals, BlockedSum& pooled, Combine&& combine, Counted&& counted,
               PoolJournal* journal) {
  unique.start(n, blocks);  // stamps only: blocks are listed below
  for (int v : touched) {
    if (!unique.mark(v)) continue;
    if (journal) journal->local.push_back({v, locals[v]});
    locals[v] = combine(v);
    blocks.push_back(BlockedSum::block_of(v));
  }
  std::sort(blocks.begin(), blocks.end());
  blocks.erase(std::unique(blocks.begin(), blocks.end()), blocks.end());
  for (int b : blocks) {
    if (journal) journal->block.emplace_back(b, pooled.block_sum(b), pooled.block_count(b));
    pooled.set_block(b, locals, counted);
  }
}

}  // namespace msdm
