#include "metric/msdm2_tracker.h"

#include "metric/curvature.h"
#include "metric/parallel.h"
#include "metric/pooled_sum.h"
#include "metric/tracker_support.h"
#include "metric/vertex_grid.h"

#include <omp.h>

#include <algorithm>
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
  std::vector<int> face;                              // closest face of R per vertex of D
  std::vector<std::vector<double>> kr;                // R's curvature field per scale (incremental)
  std::vector<std::vector<WindowVertex>> data;        // per scale (incremental) or one reused buffer
  std::vector<std::vector<double>> scale_local;       // window score per scale and vertex (incremental)
  std::vector<std::vector<std::uint32_t>> scale_samples;
  BlockedSum pooled;
  SurfaceGrid grid;
  std::vector<Msdm2Scratch> scratch;                  // one per thread
  std::vector<FloodScratch> curvature_scratch;

  UniqueList unique;
  std::vector<int> list_k, list_c, list_w, list_blocks, touched;
  std::vector<double> new_k;
  std::vector<Vec3> query_points;

  // Trial journal: old values of everything update() overwrote.
  struct Journal {
    bool open = false;
    std::vector<std::tuple<int, int, WindowVertex>> window_vertex;  // (scale, v, old)
    std::vector<std::pair<int, int>> face;                            // (v, old)
    std::vector<std::tuple<int, int, double, std::uint32_t>> scale_local;
    PoolJournal pool;  // local values and blocks
    double value = 0, pooled = 0;
    std::size_t counted = 0, samples = 0;
    bool full = false;  // a full recompute happened: the copies below hold the state
    BoundingBox box;
    std::vector<double> h, rw;
    std::vector<int> face_all;
    std::vector<std::vector<double>> kr;
    std::vector<std::vector<WindowVertex>> data;
    std::vector<std::vector<double>> scale_local_all;
    std::vector<std::vector<std::uint32_t>> scale_samples_all;
    BlockedSum pooled_all;
    std::vector<double> local_all;
  } journal;

  Impl(const Surface& reference, const Surface& degraded, const Msdm2Options& o, bool inc)
      : r(reference), d(degraded), opt(o), incremental(inc) {}
};

Msdm2Tracker::Msdm2Tracker(const Surface& reference, const Surface& degraded, const Msdm2Options& options,
                           bool incremental)
    : impl_(std::make_unique<Impl>(reference, degraded, options, incremental)) {
  Impl& m = *impl_;
  if (options.scales < 1) throw Error("MSDM2 needs at least one scale");
  if (reference.face_count() == 0 || degraded.face_count() == 0) throw Error("MSDM2: a mesh has no face");
  m.scales = options.scales;
  m.threads = resolve_threads(options.threads);
  m.scratch.resize(m.threads);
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

  // Step 1: projection of every vertex of D on R. In a one-shot evaluation
  // the search structure lives only while the projections are made (peak
  // memory).
  const int buffers = m.incremental ? m.scales : 1;
  m.data.resize(buffers);
  for (auto& b : m.data) b.resize(nv);
  m.face.assign(nv, -1);
  if (!m.index) m.index = std::make_unique<ClosestPointIndex>(r);
  {
    std::vector<WindowVertex>& data = m.data[0];
    const ClosestPointIndex& index = *m.index;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1024)
    for (int v = 0; v < nv; ++v) {
      const SurfacePoint sp = index.closest(d.points[v]);
      m.face[v] = sp.face;
      data[v].p = d.points[v];
      data[v].proj = sp.point;
    }
    for (int b = 1; b < buffers; ++b) m.data[b] = data;
  }
  if (!m.incremental) m.index.reset();

  local_.assign(nv, 0.0);
  samples_ = 0;
  if (m.incremental) {
    m.kr.resize(m.scales);
    m.scale_local.assign(m.scales, std::vector<double>(nv, 0.0));
    m.scale_samples.assign(m.scales, std::vector<std::uint32_t>(nv, 0));
  }
  std::size_t samples = 0;
  for (int s = 0; s < m.scales; ++s) {
    std::vector<WindowVertex>& data = m.data[m.incremental ? s : 0];
    {
      const std::vector<double> k1 = curvature_field(d, m.h[s], maxdim_, threads);
      std::vector<double> kr = curvature_field(r, m.h[s], maxdim_, threads);
      for (int v = 0; v < nv; ++v) {
        data[v].k1 = k1[v];
        data[v].k2 = m.face[v] >= 0
                         ? matched_curvature(r, kr, m.face[v], data[v].p, data[v].proj, m.opt.interpolation)
                         : 0.0;
      }
      if (m.incremental) m.kr[s] = std::move(kr);
    }
    const double rw = m.rw[s];
#pragma omp parallel num_threads(threads) reduction(+ : samples)
    {
      Msdm2Scratch& scratch = m.scratch[omp_get_thread_num()];
#pragma omp for schedule(dynamic, 256)
      for (int v = 0; v < nv; ++v) {
        if (d.isolated(v)) continue;
        std::size_t n = 0;
        const double score = msdm2_window(d, data, v, rw, scratch, &n);
        samples += n;
        if (m.incremental) {
          m.scale_local[s][v] = score;
          m.scale_samples[s][v] = std::uint32_t(n);
        } else {
          local_[v] += score;  // same arithmetic as combine_scales(): 0 + l1 + l2 + ...
        }
      }
    }
  }
  samples_ = samples;

  // Step 3: local = mean of the scales; global = cubic mean over the vertices
  // that have a window (isolated vertices are left out: SPEC).
  for (int v = 0; v < nv; ++v) local_[v] = combine_scales(v);
  m.pooled.set_all(local_, [&](int v) { return !d.isolated(v); });
  m.pooled.total(pooled_sum_, counted_, value_);
  if (m.incremental) m.grid.build(d, m.rw[0]);
}

double Msdm2Tracker::combine_scales(int v) const {
  const Impl& m = *impl_;
  if (m.d.isolated(v)) return 0.0;
  if (!m.incremental) return local_[v] / m.scales;
  double sum = m.scale_local[0][v];
  for (int s = 1; s < m.scales; ++s) sum += m.scale_local[s][v];
  return sum / m.scales;
}

void Msdm2Tracker::update(const SurfaceEdit& edit) {
  Impl& m = *impl_;
  if (!m.incremental) throw Error("MSDM2 tracker: built for a single evaluation, cannot follow edits");
  const Surface& d = m.d;
  const Surface& r = m.r;
  Impl::Journal& j = m.journal;

  if (!same_box(d.bbox, m.box)) {
    // The radii are fractions of maxdim: every region changes.
    if (j.open && !j.full) {
      j.full = true;
      j.box = m.box;
      j.h = m.h;
      j.rw = m.rw;
      j.face_all = m.face;
      j.kr = m.kr;
      j.data = m.data;
      j.scale_local_all = m.scale_local;
      j.scale_samples_all = m.scale_samples;
      j.pooled_all = m.pooled;
      j.local_all = local_;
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
    for (int s = 0; s < m.scales; ++s) {
      WindowVertex& x = m.data[s][v];
      if (j.open) j.window_vertex.emplace_back(s, v, x);
      x.p = d.points[v];
      x.proj = sp.point;
      x.k2 = sp.face >= 0 ? matched_curvature(r, m.kr[s], sp.face, x.p, x.proj, m.opt.interpolation) : 0.0;
    }
  }

  // Points whose data or ring changed, where they are now and where they were.
  std::vector<Vec3>& sources = m.query_points;
  edit_sources(edit, d.points, sources);
  UniqueList& u = m.unique;
  const VertexGrid& grid = m.grid.grid();

  std::vector<int>& touched = m.touched;  // union of the windows over the scales
  touched.clear();
  for (int s = 0; s < m.scales; ++s) {
    std::vector<WindowVertex>& data = m.data[s];
    // Curvature regions that reach a changed vertex or ring (SPEC curvature:
    // the region of v lies within h of v).
    std::vector<int>& k_list = m.list_k;
    u.start(d.vertex_count(), k_list);
    for (const Vec3& p : sources) u.add_near(grid, p, m.h[s] * kQueryReach, d.points);
    curvature_of(d, k_list, m.h[s], maxdim_, m.threads, m.curvature_scratch, m.new_k);
    for (std::size_t i = 0; i < k_list.size(); ++i) {
      const int v = k_list[i];
      if (j.open) j.window_vertex.emplace_back(s, v, data[v]);
      data[v].k1 = m.new_k[i];
    }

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
    for (int v : c_list) u.add_near(grid, d.points[v], reach, d.points);
    for (const Vec3& p : edit.old_positions) u.add_near(grid, p, reach, d.points);
    for (int v : edit.removed) {
      u.add_near(grid, d.points[v], reach, d.points);
      u.add(v);  // no longer in the grid: its window goes (isolated now)
    }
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
      double score = 0.0;
      std::size_t n = 0;
      if (!d.isolated(v)) score = msdm2_window(d, data, v, rw, m.scratch[omp_get_thread_num()], &n);
      m.scale_local[s][v] = score;
      m.scale_samples[s][v] = std::uint32_t(n);
    }
    for (int v : w_list) new_samples += m.scale_samples[s][v];
    samples_ = samples_ - old_samples + new_samples;
    touched.insert(touched.end(), w_list.begin(), w_list.end());
  }

  // Combine the scales of every touched vertex and re-add the blocks.
  for (int v : edit.removed) touched.push_back(v);
  for (int v : edit.rewired) touched.push_back(v);
  recombine(touched, d.vertex_count(), u, m.list_blocks, local_, m.pooled,
            [&](int v) { return combine_scales(v); }, [&](int v) { return !d.isolated(v); },
            j.open ? &j.pool : nullptr);
  m.pooled.total(pooled_sum_, counted_, value_);
}

void Msdm2Tracker::begin_trial() {
  Impl::Journal& j = impl_->journal;
  if (j.open) throw Error("MSDM2 tracker: a trial is already open");
  j = Impl::Journal{};
  j.open = true;
  impl_->grid.forget();
  j.value = value_;
  j.pooled = pooled_sum_;
  j.counted = counted_;
  j.samples = samples_;
}

void Msdm2Tracker::rollback() {
  Impl& m = *impl_;
  Impl::Journal& j = m.journal;
  if (!j.open) throw Error("MSDM2 tracker: no trial to roll back");
  if (j.full) {
    m.box = j.box;
    m.h = std::move(j.h);
    m.rw = std::move(j.rw);
    m.face = std::move(j.face_all);
    m.kr = std::move(j.kr);
    m.data = std::move(j.data);
    m.scale_local = std::move(j.scale_local_all);
    m.scale_samples = std::move(j.scale_samples_all);
    m.pooled = std::move(j.pooled_all);
    local_ = std::move(j.local_all);
    maxdim_ = m.box.maxdim();
    m.grid.build(m.d, m.rw[0]);
    m.grid.forget();
  } else {
    for (auto it = j.window_vertex.rbegin(); it != j.window_vertex.rend(); ++it)
      m.data[std::get<0>(*it)][std::get<1>(*it)] = std::get<2>(*it);
    for (auto it = j.face.rbegin(); it != j.face.rend(); ++it) m.face[it->first] = it->second;
    for (auto it = j.scale_local.rbegin(); it != j.scale_local.rend(); ++it) {
      m.scale_local[std::get<0>(*it)][std::get<1>(*it)] = std::get<2>(*it);
      m.scale_samples[std::get<0>(*it)][std::get<1>(*it)] = std::get<3>(*it);
    }
    j.pool.undo(local_, m.pooled);
    m.grid.undo(m.d);  // the caller restored D's points before rolling back
  }
  value_ = j.value;
  pooled_sum_ = j.pooled;
  counted_ = j.counted;
  samples_ = j.samples;
  j = Impl::Journal{};
}

Msdm2Direction Msdm2Tracker::result() const {
  Msdm2Direction out;
  out.value = value_;
  out.local = local_;
  out.samples = samples_;
  return out;
}

}  // namespace msdm
