#include "metric/msdm2_tracker.h"

#include "metric/curvature.h"
#include "metric/parallel.h"
#include "metric/pooled_sum.h"
#include "metric/tracker_support.h"
#include "metric/vertex_grid.h"
#include "metric/window_scores.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <tuple>

namespace msdm {

struct Msdm2Tracker::Impl {
  const Surface& r;
  const Surface& d;
  Msdm2Options opt;
  bool incremental;
  int threads = 1;
  int scales = 3;
  std::vector<double> h, rw;
  BoundingBox box;  // D's bounding box the radii were derived from

  std::unique_ptr<ClosestPointIndex> index;
  std::vector<int> face;        // closest face of R per vertex of D
  std::vector<double> kr;       // R's curvature field, kr[v * scales + s] (incremental)
  WindowScores windows;         // D's windows
  BlockedSum pooled;
  SurfaceGrid grid;
  std::vector<FloodScratch> curvature_scratch;

  UniqueList unique;
  std::vector<int> list_k, list_c, list_w, list_blocks, touched;
  std::vector<double> new_k;
  SurfaceReach reach;

  // Trial journal: old values of everything update() overwrote (the windows
  // keep their own).
  struct Journal {
    bool open = false;
    std::vector<std::pair<int, int>> face;  // (v, old)
    PoolJournal pool;                       // local values and blocks
    double value = 0, pooled = 0;
    std::size_t counted = 0;
    bool full = false;  // a full recompute happened: the copies below hold the state
    BoundingBox box;
    std::vector<double> h, rw;
    std::vector<int> face_all;
    std::vector<double> kr;
    BlockedSum pooled_all;
    std::vector<double> local_all;
  } journal;

  Impl(const Surface& reference, const Surface& degraded, const Msdm2Options& o, bool inc)
      : r(reference), d(degraded), opt(o), incremental(inc) {}

  /// Matched curvature of R at scale s (SPEC MSDM2 step 2) for D's vertex v,
  /// whose closest point `proj` on R lies in face f (-1: none); k is R's
  /// field, k[u * scales + s].
  double matched(int s, int v, const Vec3& proj, int f, const std::vector<double>& k) const {
    return f >= 0 ? matched_curvature(r, k.data() + s, scales, f, d.points[v], proj, opt.interpolation) : 0.0;
  }
};

Msdm2Tracker::Msdm2Tracker(const Surface& reference, const Surface& degraded, const Msdm2Options& options,
                           bool incremental)
    : impl_(std::make_unique<Impl>(reference, degraded, options, incremental)) {
  Impl& m = *impl_;
  if (options.scales < 1 || options.scales > 64) throw Error("MSDM2 takes 1 to 64 scales");
  check_metric_input("MSDM2", reference, degraded);
  m.scales = options.scales;
  m.threads = resolve_threads(options.threads);
  m.curvature_scratch.resize(m.threads);
  full_evaluation();
}

Msdm2Tracker::~Msdm2Tracker() = default;

void Msdm2Tracker::full_evaluation() {
  Impl& m = *impl_;
  const Surface& r = m.r;
  const Surface& d = m.d;
  const int nv = int(d.vertex_count());
  const int threads = m.threads;
  using Clock = std::chrono::steady_clock;
  auto since = [](Clock::time_point& t) {  // seconds since t; t moves to now
    const Clock::time_point now = Clock::now();
    const double s = std::chrono::duration<double>(now - t).count();
    t = now;
    return s;
  };
  Clock::time_point t = Clock::now();
  phases_ = {};
  m.box = d.bbox;
  maxdim_ = d.maxdim();  // SPEC: maxdim is taken from D
  if (!(maxdim_ > 0.0) || !std::isfinite(maxdim_))
    throw Error("MSDM2: the mesh's bounding box has no extent (all its vertices coincide)");
  m.h.resize(m.scales);
  m.rw.resize(m.scales);
  for (int s = 0; s < m.scales; ++s) {
    m.h[s] = msdm2_scale(s + 1) * maxdim_;
    m.rw[s] = 5.0 * m.h[s];
  }
  WindowScores& win = m.windows;
  win.reset(d, m.rw, m.incremental);

  // Step 1: projection of every vertex of D on R. In a one-shot evaluation
  // the search structure lives only while the projections are made (peak
  // memory).
  m.face.assign(nv, -1);
  if (!m.index) m.index = std::make_unique<ClosestPointIndex>(r, threads);
  phases_.index = since(t);
  {
    std::vector<WindowPoint>& point = win.points();
    const ClosestPointIndex& index = *m.index;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1024)
    for (int i = 0; i < nv; ++i) {
      const int v = d.vertex_in_locality_order(i);
      const SurfacePoint sp = index.closest(d.points[v]);
      m.face[v] = sp.face;
      point[v] = {d.points[v], sp.point};
    }
  }
  if (!m.incremental) m.index.reset();
  phases_.projection = since(t);

  // Step 2, curvatures: D's field and the matched field of R, every scale in
  // one walk per vertex; D's straight into the windows' data.
  {
    std::vector<double>& k = win.curvatures();
    const int scales = m.scales;
    curvature_fields(d, m.h, maxdim_, threads, k.data(), 2 * std::size_t(scales), 2);
    std::vector<double> kr = curvature_fields(r, m.h, maxdim_, threads);
    const std::vector<WindowPoint>& point = win.points();
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1024)
    for (int v = 0; v < nv; ++v)
      for (int s = 0; s < scales; ++s)
        k[(std::size_t(v) * scales + s) * 2 + 1] = m.matched(s, v, point[v].proj, m.face[v], kr);
    if (m.incremental) m.kr = std::move(kr);
  }
  if (!m.incremental) std::vector<int>().swap(m.face);
  phases_.curvature = since(t);

  // Step 2, windows; step 3: local = mean of the scales; global = cubic mean
  // over the vertices that have a window (isolated vertices are left out:
  // SPEC).
  win.evaluate_all(threads, local_);
  samples_ = win.samples();
  m.pooled.set_all(local_, [&](int v) { return !d.isolated(v); });
  m.pooled.total(pooled_sum_, counted_, value_);
  walked_ = counted_;
  phases_.windows = since(t);
  if (m.incremental) m.grid.build(d, m.rw[0]);
}

void Msdm2Tracker::update(const SurfaceEdit& edit) {
  Impl& m = *impl_;
  if (!m.incremental) throw Error("MSDM2 tracker: built for a single evaluation, cannot follow edits");
  const Surface& d = m.d;
  Impl::Journal& j = m.journal;
  WindowScores& win = m.windows;

  if (!same_box(d.bbox, m.box)) {
    // The radii are fractions of maxdim: every region changes.
    if (j.open && !j.full) {
      j.full = true;
      j.box = m.box;
      j.h = m.h;
      j.rw = m.rw;
      j.face_all = m.face;
      for (auto it = j.face.rbegin(); it != j.face.rend(); ++it) j.face_all[it->first] = it->second;
      j.kr = m.kr;
      j.pooled_all = m.pooled;
      j.local_all = local_;
      j.pool.undo(j.local_all, j.pooled_all);
      win.save_all();
    }
    full_evaluation();
    return;
  }
  if (j.open && j.full) {  // already recomputed in full during this trial: do it again
    full_evaluation();
    return;
  }

  m.grid.follow(d, edit, j.open);
  // Moved vertices: new projection on R, in every scale's data.
  for (std::size_t i = 0; i < edit.moved.size(); ++i) {
    const int v = edit.moved[i];
    const SurfacePoint sp = m.index->closest(d.points[v]);
    if (j.open) j.face.push_back({v, m.face[v]});
    m.face[v] = sp.face;
    win.set_point(v, {d.points[v], sp.point});
    for (int s = 0; s < m.scales; ++s) win.set_curvature(v, s, 1, m.matched(s, v, sp.point, sp.face, m.kr));
  }

  UniqueList& u = m.unique;
  SurfaceReach& near = m.reach;
  const VertexGrid& grid = m.grid.grid();

  for (int s = 0; s < m.scales; ++s) {
    // Curvature regions that reach a changed vertex or ring (SPEC curvature:
    // the region of v lies within h of v), from where they are and where
    // they were.
    std::vector<int>& k_list = m.list_k;
    u.start(d.vertex_count(), k_list);
    near.add_near_edit(grid, d, edit, m.h[s] * kQueryReach, u);
    curvature_of(d, k_list, m.h[s], maxdim_, m.threads, m.curvature_scratch, m.new_k);
    // Only curvatures that changed make their windows change: the others
    // leave the list (a region that reaches an edit only through the grid's
    // radius, not along the surface, keeps its value bit for bit).
    std::size_t changed = 0;
    for (std::size_t i = 0; i < k_list.size(); ++i) {
      const int v = k_list[i];
      if (m.new_k[i] == win.curvature(v, s, 0)) continue;
      win.set_curvature(v, s, 0, m.new_k[i]);
      k_list[changed++] = v;
    }
    k_list.resize(changed);

    // Windows that read a changed vertex: its data is read where the window
    // visits it or one of its neighbours (a clipped edge), within rw.
    std::vector<int>& c_list = m.list_c;
    u.start(d.vertex_count(), c_list);
    for (int v : k_list) u.add(v);
    for (int v : edit.moved) u.add(v);
    for (int v : edit.rewired) u.add(v);
    for (int v : edit.old_neighbours) u.add(v);
    const std::size_t direct = c_list.size();
    for (std::size_t i = 0; i < direct; ++i) {
      const int v = c_list[i];
      for (int k = d.adj_begin[v]; k < d.adj_end[v]; ++k) u.add(d.adj_target[k]);
    }
    std::vector<int>& w_list = m.list_w;
    u.start(d.vertex_count(), w_list);
    const double reach = m.rw[s] * kQueryReach;
    near.add_near_all(grid, d, c_list, reach, u);
    for (const Vec3& p : edit.old_positions) near.add_near_old(grid, p, reach, d.points, u);
    for (int v : edit.removed) {
      near.add_near_old(grid, d.points[v], reach, d.points, u);
      u.add(v);  // no longer in the grid: its window goes (isolated now)
    }
    for (int v : w_list) win.mark(v, s);
  }
  // Every marked window, all its marked scales in one walk.
  std::vector<int>& touched = m.touched;
  touched.clear();
  win.recompute(m.threads, touched);
  samples_ = win.samples();
  walked_ = touched.size();

  // Combine the scales of every touched vertex and re-add the blocks.
  for (int v : edit.removed) touched.push_back(v);
  for (int v : edit.rewired) touched.push_back(v);
  recombine(touched, d.vertex_count(), u, m.list_blocks, local_, m.pooled,
            [&](int v) { return win.combine(v); }, [&](int v) { return !d.isolated(v); },
            j.open ? &j.pool : nullptr);
  m.pooled.total(pooled_sum_, counted_, value_);
}

void Msdm2Tracker::begin_trial() {
  Impl::Journal& j = impl_->journal;
  if (j.open) throw Error("MSDM2 tracker: a trial is already open");
  j = Impl::Journal{};
  j.open = true;
  impl_->grid.forget();
  impl_->windows.begin_trial();
  j.value = value_;
  j.pooled = pooled_sum_;
  j.counted = counted_;
}

void Msdm2Tracker::rollback() {
  Impl& m = *impl_;
  Impl::Journal& j = m.journal;
  if (!j.open) throw Error("MSDM2 tracker: no trial to roll back");
  m.windows.rollback();
  if (j.full) {
    m.box = j.box;
    m.h = std::move(j.h);
    m.rw = std::move(j.rw);
    m.face = std::move(j.face_all);
    m.kr = std::move(j.kr);
    m.pooled = std::move(j.pooled_all);
    local_ = std::move(j.local_all);
    maxdim_ = m.box.maxdim();
    m.grid.build(m.d, m.rw[0]);
    m.grid.forget();
  } else {
    for (auto it = j.face.rbegin(); it != j.face.rend(); ++it) m.face[it->first] = it->second;
    j.pool.undo(local_, m.pooled);
    m.grid.undo(m.d);  // the caller restored D's points before rolling back
  }
  value_ = j.value;
  pooled_sum_ = j.pooled;
  counted_ = j.counted;
  samples_ = m.windows.samples();
  j = Impl::Journal{};
}

void Msdm2Tracker::keep() {
  Impl& m = *impl_;
  if (!m.journal.open) throw Error("MSDM2 tracker: no trial to keep");
  m.windows.keep();
  m.grid.forget();
  m.journal = Impl::Journal{};
}

}  // namespace msdm
