#include "metric/msdm2_reverse.h"

#include "metric/curvature.h"
#include "metric/parallel.h"
#include "metric/pooled_sum.h"
#include "metric/projection_tracker.h"
#include "metric/tracker_support.h"
#include "metric/vertex_grid.h"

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

  std::unique_ptr<ProjectionTracker> proj;           // R's vertices on D
  std::vector<std::vector<double>> kd;               // D's curvature field per scale
  std::vector<std::vector<WindowVertex>> data;       // per scale, per vertex of R
  std::vector<std::vector<double>> scale_local;
  std::vector<std::vector<std::uint32_t>> scale_samples;
  BlockedSum pooled;
  VertexGrid r_grid;  // R's vertices (fixed): which windows read a vertex
  SurfaceGrid d_grid;  // D's vertices: which curvature regions an edit reaches
  std::vector<Msdm2Scratch> scratch;
  std::vector<FloodScratch> curvature_scratch;

  UniqueList r_unique, d_unique;
  std::vector<int> projected, list_k, list_q, list_c, list_read, list_w, list_blocks, touched;
  std::vector<double> new_k;
  std::vector<Vec3> sources;

  struct Journal {
    bool open = false;
    bool full = false;
    std::vector<std::tuple<int, int, WindowVertex>> window_vertex;  // (scale, v of R, old)
    std::vector<std::tuple<int, int, double>> kd;                   // (scale, u of D, old)
    std::vector<std::tuple<int, int, double, std::uint32_t>> scale_local;
    PoolJournal pool;  // local values and blocks
    double value = 0, pooled = 0;
    std::size_t counted = 0, samples = 0;
    // A full recompute during the trial: the whole old state.
    std::vector<std::vector<double>> kd_all;
    std::vector<std::vector<WindowVertex>> data_all;
    std::vector<std::vector<double>> scale_local_all;
    std::vector<std::vector<std::uint32_t>> scale_samples_all;
    BlockedSum pooled_all;
    std::vector<double> local_all;
  } journal;

  Impl(const Surface& reference, const Surface& degraded, const std::vector<char>& a, const Msdm2Options& o)
      : r(reference), d(degraded), alive(a), opt(o) {}


  WindowVertex matched(int s, int q) const {
    WindowVertex x = data[s][q];
    const int f = proj->face(q);
    x.proj = proj->point(q);
    x.k2 = f >= 0 ? matched_curvature(d, kd[s], f, x.p, x.proj, opt.interpolation) : 0.0;
    return x;
  }
};

Msdm2ReverseTracker::Msdm2ReverseTracker(const Surface& reference, const Surface& degraded,
                                         const std::vector<char>& alive, const Msdm2Options& options)
    : impl_(std::make_unique<Impl>(reference, degraded, alive, options)) {
  Impl& m = *impl_;
  if (options.scales < 1) throw Error("MSDM2 needs at least one scale");
  if (reference.face_count() == 0 || degraded.face_count() == 0) throw Error("MSDM2: a mesh has no face");
  m.scales = options.scales;
  m.threads = resolve_threads(options.threads);
  m.scratch.resize(m.threads);
  m.curvature_scratch.resize(m.threads);
  m.maxdim = reference.maxdim();  // SPEC: maxdim is the walked mesh's
  if (!(m.maxdim > 0.0) || !std::isfinite(m.maxdim))
    throw Error("MSDM2: the mesh's bounding box has no extent (all its vertices coincide)");
  for (int s = 0; s < m.scales; ++s) {
    m.h.push_back(msdm2_scale(s + 1) * m.maxdim);
    m.rw.push_back(5.0 * m.h.back());
  }
  m.proj = std::make_unique<ProjectionTracker>(reference.points, degraded, alive, m.threads);
  const int nr = int(reference.vertex_count());
  m.data.assign(m.scales, std::vector<WindowVertex>(nr));
  for (int s = 0; s < m.scales; ++s) {
    const std::vector<double> kr = curvature_field(reference, m.h[s], m.maxdim, m.threads);
    for (int v = 0; v < nr; ++v) {
      m.data[s][v].p = reference.points[v];
      m.data[s][v].k1 = kr[v];
    }
  }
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
  m.kd.resize(m.scales);
  m.scale_local.assign(m.scales, std::vector<double>(nr, 0.0));
  m.scale_samples.assign(m.scales, std::vector<std::uint32_t>(nr, 0));
  std::size_t samples = 0;
  for (int s = 0; s < m.scales; ++s) {
    m.kd[s] = curvature_field(m.d, m.h[s], m.maxdim, m.threads);
    for (int q = 0; q < nr; ++q) m.data[s][q] = m.matched(s, q);
    const double rw = m.rw[s];
#pragma omp parallel num_threads(m.threads) reduction(+ : samples)
    {
      Msdm2Scratch& scratch = m.scratch[omp_get_thread_num()];
#pragma omp for schedule(dynamic, 256)
      for (int v = 0; v < nr; ++v) {
        if (r.isolated(v)) continue;
        std::size_t n = 0;
        m.scale_local[s][v] = msdm2_window(r, m.data[s], v, rw, scratch, &n);
        m.scale_samples[s][v] = std::uint32_t(n);
        samples += n;
      }
    }
  }
  samples_ = samples;
  local_.assign(nr, 0.0);
  for (int v = 0; v < nr; ++v) local_[v] = combine_scales(v);
  m.pooled.set_all(local_, [&](int v) { return !r.isolated(v); });
  m.pooled.total(pooled_sum_, counted_, value_);
  m.d_grid.build(m.d, m.h[0]);
}

double Msdm2ReverseTracker::combine_scales(int v) const {
  const Impl& m = *impl_;
  if (m.r.isolated(v)) return 0.0;
  double sum = m.scale_local[0][v];
  for (int s = 1; s < m.scales; ++s) sum += m.scale_local[s][v];
  return sum / m.scales;  // SPEC step 3: mean of the per-scale scores
}

void Msdm2ReverseTracker::update(const SurfaceEdit& edit, const std::vector<int>& faces) {
  Impl& m = *impl_;
  const Surface& d = m.d;
  const Surface& r = m.r;
  Impl::Journal& j = m.journal;

  m.d_grid.follow(d, edit, j.open);  // D's vertex grid follows the moves and removals

  // Step 1: the projections the changed triangles can reach.
  std::vector<int>& projected = m.projected;
  if (m.proj->update(faces, projected) || (j.open && j.full)) {
    // The search constants changed with D's box: everything again.
    if (j.open && !j.full) {
      j.full = true;
      j.kd_all = m.kd;
      j.data_all = m.data;
      j.scale_local_all = m.scale_local;
      j.scale_samples_all = m.scale_samples;
      j.pooled_all = m.pooled;
      j.local_all = local_;
    }
    full_evaluation();
    return;
  }

  std::vector<Vec3>& sources = m.sources;
  edit_sources(edit, d.points, sources);
  UniqueList& du = m.d_unique;
  UniqueList& ru = m.r_unique;

  std::vector<int>& touched = m.touched;
  touched.clear();
  for (int s = 0; s < m.scales; ++s) {
    // D's curvature regions that reach a changed vertex or ring (within h).
    std::vector<int>& k_list = m.list_k;
    du.start(d.vertex_count(), k_list);
    for (const Vec3& p : sources) du.add_near(m.d_grid.grid(), p, m.h[s] * kQueryReach, d.points);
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
      if (m.new_k[i] == m.kd[s][u]) continue;
      if (j.open) j.kd.emplace_back(s, u, m.kd[s][u]);
      m.kd[s][u] = m.new_k[i];
      m.proj->for_each_at_vertex(u, add_q);
    }
    std::vector<int>& c_list = m.list_c;
    c_list.clear();
    for (int q : q_list) {
      const WindowVertex x = m.matched(s, q);
      WindowVertex& old = m.data[s][q];
      if (x.proj == old.proj && x.k2 == old.k2) continue;
      if (j.open) j.window_vertex.emplace_back(s, q, old);
      old = x;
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
    for (int q : read) ru.add_near(m.r_grid, r.points[q], m.rw[s] * kQueryReach, r.points);
    std::size_t old_samples = 0, new_samples = 0;
    for (int v : w_list) {
      old_samples += m.scale_samples[s][v];
      if (j.open) j.scale_local.emplace_back(s, v, m.scale_local[s][v], m.scale_samples[s][v]);
    }
    const int nw = int(w_list.size());
    const double rw = m.rw[s];
#pragma omp parallel for num_threads(m.threads) schedule(dynamic, 8) if (nw > 512)
    for (int i = 0; i < nw; ++i) {
      const int v = w_list[i];
      std::size_t n = 0;
      m.scale_local[s][v] = msdm2_window(r, m.data[s], v, rw, m.scratch[omp_get_thread_num()], &n);
      m.scale_samples[s][v] = std::uint32_t(n);
    }
    for (int v : w_list) new_samples += m.scale_samples[s][v];
    samples_ = samples_ - old_samples + new_samples;
    touched.insert(touched.end(), w_list.begin(), w_list.end());
  }

  // Combine the scales of every touched window and re-add the blocks.
  recombine(touched, r.vertex_count(), ru, m.list_blocks, local_, m.pooled,
            [&](int v) { return combine_scales(v); }, [&](int v) { return !r.isolated(v); },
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
  j.samples = samples_;
  m.d_grid.forget();
  m.proj->begin_trial();
}

void Msdm2ReverseTracker::rollback() {
  Impl& m = *impl_;
  Impl::Journal& j = m.journal;
  if (!j.open) throw Error("MSDM2 tracker: no trial to roll back");
  m.proj->rollback();
  if (j.full) {
    m.kd = std::move(j.kd_all);
    m.data = std::move(j.data_all);
    m.scale_local = std::move(j.scale_local_all);
    m.scale_samples = std::move(j.scale_samples_all);
    m.pooled = std::move(j.pooled_all);
    local_ = std::move(j.local_all);
    m.d_grid.build(m.d, m.h[0]);
    m.d_grid.forget();
  } else {
    for (auto it = j.window_vertex.rbegin(); it != j.window_vertex.rend(); ++it)
      m.data[std::get<0>(*it)][std::get<1>(*it)] = std::get<2>(*it);
    for (auto it = j.kd.rbegin(); it != j.kd.rend(); ++it) m.kd[std::get<0>(*it)][std::get<1>(*it)] = std::get<2>(*it);
    for (auto it = j.scale_local.rbegin(); it != j.scale_local.rend(); ++it) {
      m.scale_local[std::get<0>(*it)][std::get<1>(*it)] = std::get<2>(*it);
      m.scale_samples[std::get<0>(*it)][std::get<1>(*it)] = std::get<3>(*it);
    }
    j.pool.undo(local_, m.pooled);
    m.d_grid.undo(m.d);
  }
  value_ = j.value;
  pooled_sum_ = j.pooled;
  counted_ = j.counted;
  samples_ = j.samples;
  j = Impl::Journal{};
}

Msdm2Direction Msdm2ReverseTracker::result() const {
  Msdm2Direction out;
  out.value = value_;
  out.local = local_;
  out.samples = samples_;
  return out;
}

}  // namespace msdm
