#include "metric/msdm2_reverse.h"

#include "metric/curvature.h"
#include "metric/parallel.h"
#include "metric/pooled_sum.h"
#include "metric/projection_tracker.h"
#include "metric/tracker_support.h"
#include "metric/vertex_grid.h"
#include "metric/window_scores.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <tuple>

namespace msdm {

struct Msdm2ReverseTracker::Impl {
  const Surface& r;  // walked, fixed
  const Surface& d;  // projected on, edited
  const std::vector<char>& alive;
  Msdm2Options opt;
  int threads = 1;
  int scales = 3;
  double maxdim = 0.0;
  std::vector<double> h, rw;

  std::unique_ptr<ProjectionTracker> proj;  // R's vertices on D
  std::vector<double> kd;                   // D's curvature field, kd[u * scales + s]
  WindowScores windows;                     // R's windows
  BlockedSum pooled;
  VertexGrid r_grid;   // R's vertices (fixed): which windows read a vertex
  SurfaceGrid d_grid;  // D's vertices: which curvature regions an edit reaches
  std::vector<FloodScratch> curvature_scratch;

  UniqueList r_unique, d_unique;
  std::vector<int> projected, moved, list_k, list_q, list_c, list_read, list_w, list_blocks, touched;
  std::vector<char> is_moved;  // per vertex of R: its projection moved in this update
  std::vector<double> new_k;
  SurfaceReach r_reach, d_reach;  // radius queries on R (windows) and on D (curvature regions)

  struct Journal {
    bool open = false;
    bool full = false;
    std::vector<std::pair<std::size_t, double>> kd;  // (index, old)
    PoolJournal pool;                                // local values and blocks
    double value = 0, pooled = 0;
    std::size_t counted = 0;
    // A full recompute during the trial: the whole old state.
    std::vector<double> kd_all;
    BlockedSum pooled_all;
    std::vector<double> local_all;
  } journal;

  Impl(const Surface& reference, const Surface& degraded, const std::vector<char>& a, const Msdm2Options& o)
      : r(reference), d(degraded), alive(a), opt(o) {}

  /// R's vertex q's matched curvature of D at scale s (SPEC MSDM2 step 2).
  double matched(int s, int q) const {
    const int f = proj->face(q);
    return f >= 0 ? matched_curvature(d, kd.data() + s, scales, f, r.points[q], proj->point(q), opt.interpolation)
                  : 0.0;
  }
};

Msdm2ReverseTracker::Msdm2ReverseTracker(const Surface& reference, const Surface& degraded,
                                         const std::vector<char>& alive, const Msdm2Options& options)
    : impl_(std::make_unique<Impl>(reference, degraded, alive, options)) {
  Impl& m = *impl_;
  if (options.scales < 1 || options.scales > 64) throw Error("MSDM2 takes 1 to 64 scales");
  check_metric_input("MSDM2", reference, degraded);
  m.scales = options.scales;
  m.threads = resolve_threads(options.threads);
  m.curvature_scratch.resize(m.threads);
  m.maxdim = reference.maxdim();  // SPEC: maxdim is the walked mesh's
  if (!(m.maxdim > 0.0) || !std::isfinite(m.maxdim))
    throw Error("MSDM2: the mesh's bounding box has no extent (all its vertices coincide)");
  for (int s = 0; s < m.scales; ++s) {
    m.h.push_back(msdm2_scale(s + 1) * m.maxdim);
    m.rw.push_back(5.0 * m.h.back());
  }
  m.proj = std::make_unique<ProjectionTracker>(reference.points, degraded, alive, m.threads, &reference.locality);
  const int nr = int(reference.vertex_count());
  m.is_moved.assign(nr, 0);
  m.windows.reset(reference, m.rw, true);
  curvature_fields(reference, m.h, m.maxdim, m.threads, m.windows.curvatures().data(), 2 * std::size_t(m.scales), 2);
  std::vector<char> present(nr);
  for (int v = 0; v < nr; ++v) present[v] = !reference.isolated(v);
  m.r_grid.build(reference.points, present, reference.bbox, m.rw[0]);
  full_evaluation();
}

Msdm2ReverseTracker::~Msdm2ReverseTracker() = default;

void Msdm2ReverseTracker::full_evaluation() {
  Impl& m = *impl_;
  const Surface& r = m.r;
  const int nr = int(r.vertex_count());
  m.kd = curvature_fields(m.d, m.h, m.maxdim, m.threads);
  WindowScores& win = m.windows;
  std::vector<WindowPoint>& point = win.points();
  std::vector<double>& k = win.curvatures();
  for (int q = 0; q < nr; ++q) {
    point[q] = {r.points[q], m.proj->point(q)};
    for (int s = 0; s < m.scales; ++s) k[(std::size_t(q) * m.scales + s) * 2 + 1] = m.matched(s, q);
  }
  win.evaluate_all(m.threads, local_);
  samples_ = win.samples();
  m.pooled.set_all(local_, [&](int v) { return !r.isolated(v); });
  m.pooled.total(pooled_sum_, counted_, value_);
  walked_ = counted_;
  m.d_grid.build(m.d, m.h[0]);
}

void Msdm2ReverseTracker::update(const SurfaceEdit& edit, const std::vector<int>& faces) {
  Impl& m = *impl_;
  const Surface& d = m.d;
  const Surface& r = m.r;
  Impl::Journal& j = m.journal;
  WindowScores& win = m.windows;

  m.d_grid.follow(d, edit, j.open);  // D's vertex grid follows the moves and removals

  // Step 1: the projections the changed triangles can reach.
  std::vector<int>& projected = m.projected;
  if (m.proj->update(faces, projected) || (j.open && j.full)) {
    // The search constants changed with D's box: everything again.
    if (j.open && !j.full) {
      j.full = true;
      j.kd_all = m.kd;
      for (auto it = j.kd.rbegin(); it != j.kd.rend(); ++it) j.kd_all[it->first] = it->second;
      j.pooled_all = m.pooled;
      j.local_all = local_;
      j.pool.undo(j.local_all, j.pooled_all);
      win.save_all();
    }
    full_evaluation();
    return;
  }
  // The projections that actually moved.
  std::vector<int>& moved = m.moved;
  moved.clear();
  for (int q : projected) {
    const Vec3 p = m.proj->point(q);
    if (p == win.point(q).proj) continue;
    win.set_point(q, {r.points[q], p});
    moved.push_back(q);
    m.is_moved[q] = 1;
  }

  UniqueList& du = m.d_unique;
  UniqueList& ru = m.r_unique;

  for (int s = 0; s < m.scales; ++s) {
    // D's curvature regions that reach a changed vertex or ring (within h).
    std::vector<int>& k_list = m.list_k;
    du.start(d.vertex_count(), k_list);
    m.d_reach.add_near_edit(m.d_grid.grid(), d, edit, m.h[s] * kQueryReach, du);
    curvature_of(d, k_list, m.h[s], m.maxdim, m.threads, m.curvature_scratch, m.new_k);
    const int nk = int(k_list.size());

    // R's vertices whose matched data changes: a new projection, or a corner
    // of their triangle whose curvature changed.
    std::vector<int>& q_list = m.list_q;
    ru.start(r.vertex_count(), q_list);
    auto add_q = [&](int q) { ru.add(q); };
    for (int q : projected) add_q(q);
    for (int i = 0; i < nk; ++i) {
      const int u = k_list[i];
      const std::size_t ui = std::size_t(u) * m.scales + s;
      if (m.new_k[i] == m.kd[ui]) continue;
      if (j.open) j.kd.emplace_back(ui, m.kd[ui]);
      m.kd[ui] = m.new_k[i];
      m.proj->for_each_at_vertex(u, add_q);
    }
    std::vector<int>& c_list = m.list_c;
    c_list.clear();
    for (int q : q_list) {
      const double k2 = m.matched(s, q);
      if (k2 == win.curvature(q, s, 1) && !m.is_moved[q]) continue;
      win.set_curvature(q, s, 1, k2);
      c_list.push_back(q);
    }
    if (c_list.empty()) continue;

    // Windows that read a changed vertex of R: where they visit it or one of
    // its neighbours (a clipped edge), within rw.
    std::vector<int>& read = m.list_read;
    ru.start(r.vertex_count(), read);
    for (int q : c_list) ru.add(q);
    for (int q : c_list)
      for (int k = r.adj_begin[q]; k < r.adj_end[q]; ++k) ru.add(r.adj_target[k]);
    std::vector<int>& w_list = m.list_w;
    ru.start(r.vertex_count(), w_list);
    m.r_reach.add_near_all(m.r_grid, r, read, m.rw[s] * kQueryReach, ru);
    for (int v : w_list) win.mark(v, s);
  }
  for (int q : moved) m.is_moved[q] = 0;

  // Every marked window, all its marked scales in one walk; then combine the
  // scales of every touched window and re-add the blocks.
  std::vector<int>& touched = m.touched;
  touched.clear();
  win.recompute(m.threads, touched);
  samples_ = win.samples();
  walked_ = touched.size();
  recombine(touched, r.vertex_count(), ru, m.list_blocks, local_, m.pooled,
            [&](int v) { return win.combine(v); }, [&](int v) { return !r.isolated(v); },
            j.open ? &j.pool : nullptr);
  m.pooled.total(pooled_sum_, counted_, value_);
}

void Msdm2ReverseTracker::begin_trial() {
  Impl& m = *impl_;
  Impl::Journal& j = m.journal;
  if (j.open) throw Error("MSDM2 tracker: a trial is already open");
  j = Impl::Journal{};
  j.open = true;
  j.value = value_;
  j.pooled = pooled_sum_;
  j.counted = counted_;
  m.d_grid.forget();
  m.proj->begin_trial();
  m.windows.begin_trial();
}

void Msdm2ReverseTracker::rollback() {
  Impl& m = *impl_;
  Impl::Journal& j = m.journal;
  if (!j.open) throw Error("MSDM2 tracker: no trial to roll back");
  m.proj->rollback();
  m.windows.rollback();
  if (j.full) {
    m.kd = std::move(j.kd_all);
    m.pooled = std::move(j.pooled_all);
    local_ = std::move(j.local_all);
    m.d_grid.build(m.d, m.h[0]);
    m.d_grid.forget();
  } else {
    for (auto it = j.kd.rbegin(); it != j.kd.rend(); ++it) m.kd[it->first] = it->second;
    j.pool.undo(local_, m.pooled);
    m.d_grid.undo(m.d);
  }
  value_ = j.value;
  pooled_sum_ = j.pooled;
  counted_ = j.counted;
  samples_ = m.windows.samples();
  j = Impl::Journal{};
}

void Msdm2ReverseTracker::keep() {
  Impl& m = *impl_;
  if (!m.journal.open) throw Error("MSDM2 tracker: no trial to keep");
  m.proj->keep();
  m.windows.keep();
  m.d_grid.forget();
  m.journal = Impl::Journal{};
}

}  // namespace msdm
