#include "metric/msdm_tracker.h"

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

struct MsdmTracker::Impl {
  const Surface& x;  // reference: windows, fixed
  const Surface& y;  // degraded, edited
  const std::vector<char>& alive;
  MsdmOptions opt;
  int threads = 1;
  double maxdim = 0.0, rc = 0.0, rw = 0.0, sigma = 0.0;

  std::vector<double> kx, ky;
  std::unique_ptr<ProjectionTracker> proj;   // x's vertices on y
  std::vector<detail::MsdmTerms> terms;      // per vertex of x
  BlockedSum sum_l, sum_c, sum_s;
  VertexGrid centre_grid;  // the window centres on y (projections), by vertex of x
  SurfaceGrid y_grid;      // y's vertices, for the curvature regions
  std::vector<detail::MsdmScratch> scratch;
  std::vector<FloodScratch> curvature_scratch;

  UniqueList x_unique, y_unique;
  std::vector<int> projected, list_k, list_u, list_w, blocks;
  std::vector<double> new_k;
  SurfaceReach y_reach;  // radius queries on y (curvature regions)

  /// The reference windows (x's side of msdm_terms, with their moments) of
  /// recent updates: x never changes, and an edit's windows are mostly those
  /// of the edits just before (a what-if and then the same collapse made; a
  /// simplification's neighbouring candidates). Slots replaced by the clock
  /// rule (a slot used since the hand last passed is spared once), never one
  /// the current update uses. About MsdmOptions::window_cache_points points
  /// in all (the slots are that many over the windows' mean size).
  struct WindowCache {
    std::vector<detail::MsdmWindow> windows;
    std::vector<int> owner;              // per slot: its vertex of x
    std::vector<int> slot_of;            // per vertex of x: its slot, or -1
    std::vector<char> recent;            // per slot: used since the hand passed
    std::vector<std::uint64_t> used_in;  // per slot: the last update that used it
    std::size_t hand = 0, capacity = 0, most_windows = 0;
    std::uint64_t update = 0;
  } cache;
  std::vector<int> w_slot;     // per window of the update: its slot, or -1
  std::vector<char> w_ready;   // ... and whether the slot holds it already

  /// A slot for a window not cached, or -1 when every slot is in use by this update.
  int free_slot() {
    WindowCache& c = cache;
    if (c.windows.size() < c.capacity) {
      c.windows.emplace_back();
      c.owner.push_back(-1);
      c.recent.push_back(0);
      c.used_in.push_back(0);
      return int(c.windows.size() - 1);
    }
    for (std::size_t step = 0; step < 2 * c.windows.size(); ++step) {
      const std::size_t s = c.hand;
      c.hand = (c.hand + 1) % c.windows.size();
      if (c.used_in[s] == c.update) continue;
      if (c.recent[s]) {
        c.recent[s] = 0;
        continue;
      }
      return int(s);
    }
    return -1;
  }

  /// Slots for the windows of w_list (serially, before they are computed in parallel).
  void assign_slots(const std::vector<int>& w_list, std::size_t mean_points) {
    WindowCache& c = cache;
    ++c.update;
    c.most_windows = std::max(c.most_windows, w_list.size());
    c.capacity = std::min({4 * c.most_windows, opt.window_cache_points / std::max<std::size_t>(mean_points, 1),
                           x.vertex_count()});
    if (c.slot_of.size() != x.vertex_count()) c.slot_of.assign(x.vertex_count(), -1);
    w_slot.assign(w_list.size(), -1);
    w_ready.assign(w_list.size(), 0);
    for (std::size_t i = 0; i < w_list.size(); ++i) {
      const int v = w_list[i];
      if (!counted(v)) continue;
      int s = c.slot_of[v];
      if (s >= 0) {
        w_ready[i] = 1;
      } else {
        s = free_slot();
        if (s < 0) continue;
        if (c.owner[s] >= 0) c.slot_of[c.owner[s]] = -1;
        c.owner[s] = v;
        c.slot_of[v] = s;
      }
      c.recent[s] = 1;
      c.used_in[s] = c.update;
      w_slot[i] = s;
    }
  }

  struct Journal {
    bool open = false, full = false;
    std::vector<std::pair<int, double>> ky;
    std::vector<std::tuple<int, detail::MsdmTerms, double>> terms;  // (v, old terms, old local)
    std::vector<std::tuple<int, double, std::uint32_t, double, std::uint32_t, double, std::uint32_t>> block;
    std::vector<int> centre_moved;
    MsdmResult res;  // moments, windows, samples (local restored per vertex)
    // A full recompute during the trial.
    std::vector<double> ky_all, local_all;
    std::vector<detail::MsdmTerms> terms_all;
    BlockedSum l_all, c_all, s_all;
  } journal;

  Impl(const Surface& r, const Surface& d, const std::vector<char>& a, const MsdmOptions& o)
      : x(r), y(d), alive(a), opt(o) {}

  bool counted(int v) const { return !x.isolated(v); }
  bool has_window(int v) const { return counted(v) && proj->face(v) >= 0; }
  /// Re-files window v's centre (its projection) in the centre grid.
  void refile_centre(int v) {
    centre_grid.erase(v);
    if (has_window(v)) centre_grid.insert(v, proj->point(v));
  }
  void build_grids() {
    y_grid.build(y, rc);
    std::vector<char> with(x.vertex_count());
    for (std::size_t v = 0; v < with.size(); ++v) with[v] = has_window(int(v));
    centre_grid.build(proj->points(), with, bounding_box(proj->points()), rw);
  }
  void set_block(int b) {
    const int n = int(x.vertex_count());
    auto c = [&](int v) { return counted(v); };
    sum_l.set_block(b, n, c, [&](int v) { return terms[v].L3; });
    sum_c.set_block(b, n, c, [&](int v) { return terms[v].C3; });
    sum_s.set_block(b, n, c, [&](int v) { return terms[v].S3; });
  }
};

MsdmTracker::MsdmTracker(const Surface& reference, const Surface& degraded, const std::vector<char>& alive,
                         const MsdmOptions& options)
    : impl_(std::make_unique<Impl>(reference, degraded, alive, options)) {
  detail::check_options(options);
  Impl& m = *impl_;
  m.opt.project = true;
  m.threads = resolve_threads(options.threads);
  m.maxdim = reference.maxdim();  // the reference's (SPEC MSDM)
  if (!(m.maxdim > 0.0) || !std::isfinite(m.maxdim))
    throw Error("MSDM: the reference's bounding box has no extent (all its vertices coincide)");
  check_metric_input("MSDM", reference, degraded);
  m.rc = options.curvature_radius * m.maxdim;
  m.rw = options.window_radius * m.maxdim;
  m.sigma = options.gaussian ? options.gaussian_sigma * m.maxdim : 0.0;
  m.scratch.resize(m.threads);
  m.curvature_scratch.resize(m.threads);
  m.kx = curvature_field(reference, m.rc, m.maxdim, m.threads);
  m.proj = std::make_unique<ProjectionTracker>(reference.points, degraded, alive, m.threads, &reference.locality);
  full_evaluation();
}

MsdmTracker::~MsdmTracker() = default;

void MsdmTracker::full_evaluation() {
  Impl& m = *impl_;
  const int nv = int(m.x.vertex_count());
  m.ky = curvature_field(m.y, m.rc, m.maxdim, m.threads);
  m.terms.assign(nv, detail::MsdmTerms{});
  res_.local.assign(nv, 0.0);
#pragma omp parallel num_threads(m.threads)
  {
    detail::MsdmScratch& sc = m.scratch[omp_get_thread_num()];
#pragma omp for schedule(dynamic, 128)
    for (int i = 0; i < nv; ++i) {
      const int v = m.x.vertex_in_locality_order(i);
      if (!m.counted(v)) continue;
      SurfacePoint sp;
      sp.face = m.proj->face(v);
      sp.point = m.proj->point(v);
      m.terms[v] = detail::msdm_terms(m.x, m.kx, m.y, m.ky, v, &sp, m.rw, m.sigma, sc);
      res_.local[v] = detail::lmsdm(m.terms[v], m.opt.weights);
    }
  }
  res_.samples = 0;
  walked_ = 0;
  for (int v = 0; v < nv; ++v) {
    res_.samples += m.terms[v].samples;
    walked_ += m.counted(v) ? 1 : 0;
  }
  m.sum_l.resize(nv);
  m.sum_c.resize(nv);
  m.sum_s.resize(nv);
  for (int b = 0; b < m.sum_l.blocks(); ++b) m.set_block(b);
  pool();
  m.build_grids();
}

void MsdmTracker::pool() {
  Impl& m = *impl_;
  std::size_t windows = 0;
  m.sum_l.total(res_.moment_L, windows);
  m.sum_c.total(res_.moment_C, windows);
  m.sum_s.total(res_.moment_S, windows);
  if (windows) {  // eq. 15's means, as msdm() takes them
    res_.moment_L /= windows;
    res_.moment_C /= windows;
    res_.moment_S /= windows;
  }
  res_.windows = windows;
  res_.value = res_.value_with(m.opt.weights);
}

void MsdmTracker::update(const SurfaceEdit& edit, const std::vector<int>& faces) {
  Impl& m = *impl_;
  const Surface& y = m.y;
  const Surface& x = m.x;
  Impl::Journal& j = m.journal;

  m.y_grid.follow(y, edit, j.open);

  std::vector<int>& projected = m.projected;
  if (m.proj->update(faces, projected) || (j.open && j.full)) {
    if (j.open && !j.full) {
      j.full = true;
      j.ky_all = m.ky;
      j.terms_all = m.terms;
      j.local_all = res_.local;
      j.l_all = m.sum_l;
      j.c_all = m.sum_c;
      j.s_all = m.sum_s;
    }
    full_evaluation();
    return;
  }
  for (int v : projected) {
    m.refile_centre(v);
    if (j.open) j.centre_moved.push_back(v);
  }

  // y's curvature regions that reach a changed vertex or ring (within rc),
  // from where they are and where they were.
  UniqueList& yu = m.y_unique;
  UniqueList& xu = m.x_unique;
  std::vector<int>& k_list = m.list_k;
  yu.start(y.vertex_count(), k_list);
  m.y_reach.add_near_edit(m.y_grid.grid(), y, edit, m.rc * kQueryReach, yu);
  curvature_of(y, k_list, m.rc, m.maxdim, m.threads, m.curvature_scratch, m.new_k);
  const int nk = int(k_list.size());

  // The vertices of y a window may read differently now: changed curvature,
  // moved, rewired or removed, and their neighbours (edge points).
  std::vector<int>& u_list = m.list_u;
  yu.start(y.vertex_count(), u_list);
  auto add_u = [&](int u) { yu.add(u); };
  for (int i = 0; i < nk; ++i) {
    const int u = k_list[i];
    if (m.new_k[i] == m.ky[u]) continue;
    if (j.open) j.ky.push_back({u, m.ky[u]});
    m.ky[u] = m.new_k[i];
    add_u(u);
  }
  for (int u : edit.moved) add_u(u);
  for (int u : edit.rewired) add_u(u);
  for (int u : edit.old_neighbours) add_u(u);
  for (int u : edit.removed) add_u(u);
  const std::size_t direct = u_list.size();
  for (std::size_t i = 0; i < direct; ++i) {
    const int u = u_list[i];
    for (int k = y.adj_begin[u]; k < y.adj_end[u]; ++k) add_u(y.adj_target[k]);
  }

  // Windows: a new projection; a centre within rw of such a vertex (now or
  // before a move); a centre whose triangle has such a vertex as a corner
  // (its curvature, its seeds).
  std::vector<int>& w_list = m.list_w;
  xu.start(x.vertex_count(), w_list);
  auto add_w = [&](int v) { xu.add(v); };
  for (int v : projected) add_w(v);
  const std::vector<Vec3>& centres = m.proj->points();
  for (int u : u_list) {
    m.centre_grid.for_each_near(y.points[u], m.rw * kQueryReach, centres, add_w);
    m.proj->for_each_at_vertex(u, add_w);
  }
  for (const Vec3& p : edit.old_positions) m.centre_grid.for_each_near(p, m.rw * kQueryReach, centres, add_w);

  const int nw = int(w_list.size());
  walked_ = std::size_t(nw);
  for (int v : w_list)
    if (j.open) j.terms.emplace_back(v, m.terms[v], res_.local[v]);
  std::size_t old_samples = 0, new_samples = 0;
  for (int v : w_list) old_samples += m.terms[v].samples;
  // Half a window pair's samples are the reference window's, on average.
  m.assign_slots(w_list, res_.windows ? res_.samples / (2 * res_.windows) : 1);
#pragma omp parallel for num_threads(m.threads) schedule(dynamic, 4) if (old_samples > kParallelSamples)
  for (int i = 0; i < nw; ++i) {
    const int v = w_list[i];
    if (!m.counted(v)) continue;
    SurfacePoint sp;
    sp.face = m.proj->face(v);
    sp.point = m.proj->point(v);
    const int slot = m.w_slot[i];
    m.terms[v] = detail::msdm_terms(x, m.kx, y, m.ky, v, &sp, m.rw, m.sigma, m.scratch[omp_get_thread_num()],
                                    slot >= 0 ? &m.cache.windows[slot] : nullptr, m.w_ready[i] != 0);
    res_.local[v] = detail::lmsdm(m.terms[v], m.opt.weights);
  }
  for (int v : w_list) new_samples += m.terms[v].samples;
  res_.samples = res_.samples - old_samples + new_samples;

  std::vector<int>& blocks = m.blocks;
  blocks.clear();
  for (int v : w_list) blocks.push_back(BlockedSum::block_of(v));
  std::sort(blocks.begin(), blocks.end());
  blocks.erase(std::unique(blocks.begin(), blocks.end()), blocks.end());
  for (int b : blocks) {
    if (j.open)
      j.block.emplace_back(b, m.sum_l.block_sum(b), m.sum_l.block_count(b), m.sum_c.block_sum(b),
                           m.sum_c.block_count(b), m.sum_s.block_sum(b), m.sum_s.block_count(b));
    m.set_block(b);
  }
  pool();
}

void MsdmTracker::begin_trial() {
  Impl& m = *impl_;
  Impl::Journal& j = m.journal;
  if (j.open) throw Error("MSDM tracker: a trial is already open");
  j = Impl::Journal{};
  j.open = true;
  j.res.moment_L = res_.moment_L;
  j.res.moment_C = res_.moment_C;
  j.res.moment_S = res_.moment_S;
  j.res.windows = res_.windows;
  j.res.samples = res_.samples;
  j.res.value = res_.value;
  m.y_grid.forget();
  m.proj->begin_trial();
}

void MsdmTracker::rollback() {
  Impl& m = *impl_;
  Impl::Journal& j = m.journal;
  if (!j.open) throw Error("MSDM tracker: no trial to roll back");
  m.proj->rollback();
  if (j.full) {
    m.ky = std::move(j.ky_all);
    m.terms = std::move(j.terms_all);
    res_.local = std::move(j.local_all);
    m.sum_l = std::move(j.l_all);
    m.sum_c = std::move(j.c_all);
    m.sum_s = std::move(j.s_all);
    m.build_grids();
    m.y_grid.forget();
  } else {
    for (auto it = j.ky.rbegin(); it != j.ky.rend(); ++it) m.ky[it->first] = it->second;
    for (auto it = j.terms.rbegin(); it != j.terms.rend(); ++it) {
      m.terms[std::get<0>(*it)] = std::get<1>(*it);
      res_.local[std::get<0>(*it)] = std::get<2>(*it);
    }
    for (auto it = j.block.rbegin(); it != j.block.rend(); ++it) {
      const int b = std::get<0>(*it);
      m.sum_l.restore(b, std::get<1>(*it), std::get<2>(*it));
      m.sum_c.restore(b, std::get<3>(*it), std::get<4>(*it));
      m.sum_s.restore(b, std::get<5>(*it), std::get<6>(*it));
    }
    m.y_grid.undo(m.y);
    // The projections are restored: put their centres back.
    for (int v : j.centre_moved) m.refile_centre(v);
  }
  res_.moment_L = j.res.moment_L;
  res_.moment_C = j.res.moment_C;
  res_.moment_S = j.res.moment_S;
  res_.windows = j.res.windows;
  res_.samples = j.res.samples;
  res_.value = j.res.value;
  j = Impl::Journal{};
}

void MsdmTracker::keep() {
  Impl& m = *impl_;
  if (!m.journal.open) throw Error("MSDM tracker: no trial to keep");
  m.proj->keep();
  m.y_grid.forget();
  m.journal = Impl::Journal{};
}

}  // namespace msdm
