#include "metric/engine.h"
#include "metric/parallel.h"

#include <algorithm>
#include <limits>

namespace msdm {

namespace {

Vec3 to_vec(const Mesh::Point& p) { return Vec3(p[0], p[1], p[2]); }

/// Triangles by OpenMesh face index (from_mesh leaves deleted faces out), so
/// that a collapse rewrites them in place; the order of the live ones, and so
/// SPEC's tie rule, is that of from_mesh.
void index_faces(const Mesh& mesh, Surface& d, std::vector<char>& alive) {
  d.triangles.assign(mesh.n_faces(), {0, 0, 0});
  alive.assign(mesh.n_faces(), 0);
  for (auto f : mesh.faces()) {
    if (mesh.status(f).deleted()) continue;
    int k = 0;
    for (auto v : mesh.fv_range(f)) d.triangles[f.idx()][k++] = v.idx();
    alive[f.idx()] = 1;
  }
}

}  // namespace

Msdm2Engine::Msdm2Engine(const Mesh& reference, Mesh& working, const Msdm2Options& options, Msdm2Sides sides)
    : mesh_(working), sides_(sides), r_(Surface::from_mesh(reference)), d_(Surface::from_mesh(working)) {
  index_faces(working, d_, alive_);
  if (sides != Msdm2Sides::backward) tracker_ = std::make_unique<Msdm2Tracker>(r_, d_, options, true);
  if (sides != Msdm2Sides::forward) backward_ = std::make_unique<Msdm2ReverseTracker>(r_, d_, alive_, options);
  threads_ = resolve_threads(options.threads);
}

Msdm2Engine::Msdm2Engine(const Mesh& reference, Mesh& working, const MsdmOptions& options)
    : mesh_(working), sides_(Msdm2Sides::forward), r_(Surface::from_mesh(reference)), d_(Surface::from_mesh(working)) {
  index_faces(working, d_, alive_);
  msdm_ = std::make_unique<MsdmTracker>(r_, d_, alive_, options);
}

Msdm2Engine::~Msdm2Engine() = default;

Msdm2Score Msdm2Engine::score() const {
  Msdm2Score out;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (msdm_) {
    const MsdmResult& r = msdm_->result();
    out.value = r.value;
    out.counted = r.windows;
    out.pooled_sum = r.value * r.value * r.value * double(r.windows);
    out.forward = out.backward = nan;
    return out;
  }
  out.forward = tracker_ ? tracker_->value() : nan;
  out.backward = backward_ ? backward_->value() : nan;
  out.pooled_sum = tracker_ ? tracker_->pooled_sum() : backward_->pooled_sum();
  out.counted = tracker_ ? tracker_->counted() : backward_->counted();
  out.value = value();
  return out;
}

double Msdm2Engine::value() const {
  if (msdm_) return msdm_->value();
  switch (sides_) {
    case Msdm2Sides::forward: return tracker_->value();
    case Msdm2Sides::backward: return backward_->value();
    case Msdm2Sides::symmetric: break;
  }
  return 0.5 * (tracker_->value() + backward_->value());  // SPEC step 4: mean of the two directions (as msdm2())
}

const std::vector<double>& Msdm2Engine::local() const {
  if (!tracker_) throw Error("engine: the forward direction is not followed");
  return tracker_->local();
}

const MsdmResult& Msdm2Engine::msdm_result() const {
  if (!msdm_) throw Error("engine: follows MSDM2, not MSDM");
  return msdm_->result();
}

const std::vector<double>& Msdm2Engine::backward_local() const {
  if (!backward_) throw Error("engine: the backward direction is not followed");
  return backward_->local();
}

std::size_t Msdm2Engine::walked() const {
  if (msdm_) return msdm_->walked();
  return (tracker_ ? tracker_->walked() : 0) + (backward_ ? backward_->walked() : 0);
}

std::size_t Msdm2Engine::samples() const {
  if (msdm_) return msdm_->result().samples;
  return (tracker_ ? tracker_->samples() : 0) + (backward_ ? backward_->samples() : 0);
}

void Msdm2Engine::update(const SurfaceEdit& edit) {
  if (tracker_ && backward_ && (threads_ == 2 || threads_ == 3)) {
    // Both directions: each on a thread of its own (the two trackers share
    // only what they read, D and R), rather than one after the other, each
    // with a team for its windows: an update is too short for a team of two
    // to pay (measured on 2 cores: bench/RESULTS.md). With 4 threads or more
    // each direction keeps its team. The same values either way: each
    // tracker's results do not depend on its threads.
    side_by_side([&] { tracker_->update(edit); }, [&] { backward_->update(edit, faces_); });
    return;
  }
  if (tracker_) tracker_->update(edit);
  if (backward_) backward_->update(edit, faces_);
  if (msdm_) msdm_->update(edit, faces_);
}

void Msdm2Engine::replace_ring(int v, const std::vector<int>& targets, const std::vector<double>& betas) {
  const int size = int(targets.size());
  if (size == d_.adj_end[v] - d_.adj_begin[v]) {  // same size: in place
    std::copy(targets.begin(), targets.end(), d_.adj_target.begin() + d_.adj_begin[v]);
    std::copy(betas.begin(), betas.end(), d_.adj_beta.begin() + d_.adj_begin[v]);
    return;
  }
  d_.adj_begin[v] = int(d_.adj_target.size());
  d_.adj_target.insert(d_.adj_target.end(), targets.begin(), targets.end());
  d_.adj_beta.insert(d_.adj_beta.end(), betas.begin(), betas.end());
  d_.adj_end[v] = int(d_.adj_target.size());
}

void Msdm2Engine::refresh_ring(int v) {
  targets_.clear();
  betas_.clear();
  append_ring(mesh_, Mesh::VertexHandle(v), d_.points, targets_, betas_);
  replace_ring(v, targets_, betas_);
}

void Msdm2Engine::compact_rings() {
  // Rings only grow at the end of the pool: compact once it has doubled since
  // the last compaction (checked in O(1) per edit).
  if (d_.adj_target.size() < 2 * compacted_size_ + 4096) return;
  std::size_t live = 0;
  for (std::size_t v = 0; v < d_.vertex_count(); ++v) live += std::size_t(d_.adj_end[v] - d_.adj_begin[v]);
  compacted_size_ = live;
  if (d_.adj_target.size() < 2 * live + 4096) return;
  std::vector<int> targets;
  std::vector<double> betas;
  targets.reserve(live);
  betas.reserve(live);
  for (std::size_t v = 0; v < d_.vertex_count(); ++v) {
    const int b = d_.adj_begin[v], e = d_.adj_end[v];
    d_.adj_begin[v] = int(targets.size());
    targets.insert(targets.end(), d_.adj_target.begin() + b, d_.adj_target.begin() + e);
    betas.insert(betas.end(), d_.adj_beta.begin() + b, d_.adj_beta.begin() + e);
    d_.adj_end[v] = int(targets.size());
  }
  d_.adj_target = std::move(targets);
  d_.adj_beta = std::move(betas);
}

void Msdm2Engine::refuse_during_trials(const char* what) const {
  if (trial_open_) throw Error(std::string("engine: ") + what + " while a trial move is open");
  if (collapse_open_) throw Error(std::string("engine: ") + what + " while a trial collapse is open");
}

void Msdm2Engine::moved(const std::vector<int>& vertices) {
  refuse_during_trials("moved()");
  apply_moved(vertices);
}

void Msdm2Engine::begin_trials() {
  if (tracker_) tracker_->begin_trial();
  if (backward_) backward_->begin_trial();
  if (msdm_) msdm_->begin_trial();
}

void Msdm2Engine::try_moved(const std::vector<int>& vertices) {
  refuse_during_trials("try_moved()");
  trial_points_.clear();
  for (int v : vertices) trial_points_.push_back({v, d_.points[v]});
  trial_box_ = d_.bbox;
  begin_trials();
  trial_open_ = true;
  apply_moved(vertices);
}

void Msdm2Engine::keep_moved() {
  if (!trial_open_) throw Error("engine: no trial move to keep");
  if (tracker_) tracker_->keep();
  if (backward_) backward_->keep();
  if (msdm_) msdm_->keep();
  trial_open_ = false;
}

void Msdm2Engine::undo_moved() {
  if (!trial_open_) throw Error("engine: no trial move to undo");
  for (const auto& [v, p] : trial_points_)
    if (to_vec(mesh_.point(Mesh::VertexHandle(v))) != p)
      throw Error("engine: undo_moved() before the vertices are back where they were");
  // D as before the move (the rings are functions of the positions: the
  // same targets, and the betas of the restored points), then the trackers.
  for (const auto& [v, p] : trial_points_) d_.points[v] = p;
  d_.bbox = trial_box_;
  for (int v : moved_rings_) refresh_ring(v);
  if (tracker_) tracker_->rollback();
  if (backward_) backward_->rollback();
  if (msdm_) msdm_->rollback();
  trial_open_ = false;
}

void Msdm2Engine::apply_moved(const std::vector<int>& vertices) {
  moved_rings_.clear();
  SurfaceEdit edit;
  bool recompute_box = false;
  for (int v : vertices) {
    const Vec3 p = to_vec(mesh_.point(Mesh::VertexHandle(v)));
    if (p == d_.points[v]) continue;
    if (d_.bbox.on_face(d_.points[v]) || !d_.bbox.contains(p)) recompute_box = true;
    edit.moved.push_back(v);
    edit.old_positions.push_back(d_.points[v]);
    d_.points[v] = p;
  }
  if (edit.moved.empty()) return;
  if (recompute_box) d_.bbox = bounding_box(mesh_);
  // The betas of every halfedge of a face around a moved vertex change: the
  // rings of the moved vertices and of their neighbours (same targets).
  for (int v : edit.moved) {
    edit.rewired.push_back(v);
    for (auto q : mesh_.vv_range(Mesh::VertexHandle(v))) edit.rewired.push_back(q.idx());
  }
  std::sort(edit.rewired.begin(), edit.rewired.end());
  edit.rewired.erase(std::unique(edit.rewired.begin(), edit.rewired.end()), edit.rewired.end());
  for (int v : edit.rewired) refresh_ring(v);
  faces_.clear();
  if (needs_faces()) {
    for (int v : edit.moved)
      for (auto f : mesh_.vf_range(Mesh::VertexHandle(v))) faces_.push_back(f.idx());
    std::sort(faces_.begin(), faces_.end());
    faces_.erase(std::unique(faces_.begin(), faces_.end()), faces_.end());
  }
  moved_rings_ = edit.rewired;
  update(edit);
}

void Msdm2Engine::before_collapse(Mesh::HalfedgeHandle h) {
  refuse_during_trials("a collapse");
  if (v0_ >= 0 && v0_ == mesh_.from_vertex_handle(h).idx() && v1_ == mesh_.to_vertex_handle(h).idx())
    return;  // already announced (two modules of one Decimater)
  if (!mesh_.is_collapse_ok(h)) throw Error("engine: the collapse of halfedge " + std::to_string(h.idx()) +
                                            " is not allowed (OpenMesh's is_collapse_ok)");
  v0_ = mesh_.from_vertex_handle(h).idx();
  v1_ = mesh_.to_vertex_handle(h).idx();
  old_ring_.clear();
  for (auto q : mesh_.vv_range(Mesh::VertexHandle(v0_))) old_ring_.push_back(q.idx());
  affected_.assign(1, v1_);
  for (int q : old_ring_)
    if (q != v1_) affected_.push_back(q);
  faces_.clear();
  for (auto f : mesh_.vf_range(Mesh::VertexHandle(v0_))) faces_.push_back(f.idx());
  box_may_shrink_ = d_.bbox.on_face(d_.points[v0_]);
}

void Msdm2Engine::after_collapse() {
  refuse_during_trials("after_collapse()");
  if (v0_ < 0) return;  // already applied (two modules of one Decimater), or nothing announced
  SurfaceEdit edit;
  for (int v : affected_) refresh_ring(v);
  d_.adj_end[v0_] = d_.adj_begin[v0_];
  if (box_may_shrink_) d_.bbox = bounding_box(mesh_);
  // The faces around v0: two died, the others now hold v1 (as from_mesh reads them).
  for (int f : faces_) {
    const Mesh::FaceHandle fh(f);
    if (mesh_.status(fh).deleted()) {
      alive_[f] = 0;
      continue;
    }
    int k = 0;
    for (auto v : mesh_.fv_range(fh)) d_.triangles[f][k++] = v.idx();
  }
  edit.rewired = affected_;
  edit.rewired.push_back(v0_);
  edit.old_neighbours = old_ring_;
  edit.removed.push_back(v0_);
  v0_ = v1_ = -1;
  update(edit);
  compact_rings();
}

void Msdm2Engine::collapse(Mesh::HalfedgeHandle h) {
  before_collapse(h);
  mesh_.collapse(h);
  after_collapse();
}

Msdm2Score Msdm2Engine::score_after_collapse(Mesh::HalfedgeHandle h) {
  const Msdm2Score out = try_collapse(h);
  undo_collapse();
  return out;
}

Msdm2Score Msdm2Engine::try_collapse(Mesh::HalfedgeHandle h) {
  before_collapse(h);
  const Mesh::FaceHandle fl = mesh_.face_handle(h), fr = mesh_.face_handle(mesh_.opposite_halfedge_handle(h));
  // Save what the simulated collapse overwrites in D.
  trial_pool_ = d_.adj_target.size();
  std::vector<std::pair<int, int>>& ranges = saved_ranges_;
  ranges.clear();
  for (int v : affected_) ranges.push_back({d_.adj_begin[v], d_.adj_end[v]});
  ranges.push_back({d_.adj_begin[v0_], d_.adj_end[v0_]});
  trial_collapse_box_ = d_.bbox;

  const CollapsedRings after(mesh_, h);
  for (int v : affected_) {
    targets_.clear();
    betas_.clear();
    after.ring(Mesh::VertexHandle(v), d_.points, targets_, betas_);
    d_.adj_begin[v] = int(d_.adj_target.size());  // appended: the old ring stays intact for the restore
    d_.adj_target.insert(d_.adj_target.end(), targets_.begin(), targets_.end());
    d_.adj_beta.insert(d_.adj_beta.end(), betas_.begin(), betas_.end());
    d_.adj_end[v] = int(d_.adj_target.size());
  }
  d_.adj_end[v0_] = d_.adj_begin[v0_];
  if (box_may_shrink_) d_.bbox = bounding_box(mesh_, v0_);
  // The faces as the collapse leaves them: v0 read as v1, the edge's two gone.
  std::vector<std::array<int, 3>>& old_triangles = saved_triangles_;
  old_triangles.clear();
  for (int f : faces_) {
    old_triangles.push_back(d_.triangles[f]);
    if (f == fl.idx() || f == fr.idx()) alive_[f] = 0;
    else
      for (int& v : d_.triangles[f])
        if (v == v0_) v = v1_;
  }

  SurfaceEdit edit;
  edit.rewired = affected_;
  edit.rewired.push_back(v0_);
  edit.old_neighbours = old_ring_;
  edit.removed.push_back(v0_);
  begin_trials();
  update(edit);
  trial_collapse_ = h;
  collapse_open_ = true;
  return score();
}

void Msdm2Engine::undo_collapse() {
  if (!collapse_open_) throw Error("engine: no trial collapse to undo");
  const std::vector<std::pair<int, int>>& ranges = saved_ranges_;
  for (std::size_t i = 0; i < affected_.size(); ++i) {
    d_.adj_begin[affected_[i]] = ranges[i].first;
    d_.adj_end[affected_[i]] = ranges[i].second;
  }
  d_.adj_begin[v0_] = ranges.back().first;
  d_.adj_end[v0_] = ranges.back().second;
  d_.adj_target.resize(trial_pool_);
  d_.adj_beta.resize(trial_pool_);
  d_.bbox = trial_collapse_box_;
  for (std::size_t i = 0; i < faces_.size(); ++i) {
    d_.triangles[faces_[i]] = saved_triangles_[i];
    alive_[faces_[i]] = 1;
  }
  if (tracker_) tracker_->rollback();
  if (backward_) backward_->rollback();
  if (msdm_) msdm_->rollback();
  v0_ = v1_ = -1;
  collapse_open_ = false;
}

void Msdm2Engine::keep_collapse() {
  if (!collapse_open_) throw Error("engine: no trial collapse to keep");
  // D already holds the collapsed state: the rings CollapsedRings predicted
  // (OpenMesh's, bit for bit), v0 without a ring, the faces' corners as the
  // collapse leaves them, the box without v0. The mesh catches up.
  mesh_.collapse(trial_collapse_);
  // The trial appended every predicted ring to the pool; each goes where
  // after_collapse() puts the ring it reads from the mesh (replace_ring: in
  // place when of the old size), so that the pool grows as collapse()'s.
  kept_targets_.assign(d_.adj_target.begin() + std::ptrdiff_t(trial_pool_), d_.adj_target.end());
  kept_betas_.assign(d_.adj_beta.begin() + std::ptrdiff_t(trial_pool_), d_.adj_beta.end());
  kept_spans_.clear();
  for (std::size_t i = 0; i < affected_.size(); ++i) {
    const int v = affected_[i];
    kept_spans_.push_back({d_.adj_begin[v] - int(trial_pool_), d_.adj_end[v] - int(trial_pool_)});
    d_.adj_begin[v] = saved_ranges_[i].first;
    d_.adj_end[v] = saved_ranges_[i].second;
  }
  d_.adj_target.resize(trial_pool_);
  d_.adj_beta.resize(trial_pool_);
  for (std::size_t i = 0; i < affected_.size(); ++i) {
    const auto [b, e] = kept_spans_[i];
    targets_.assign(kept_targets_.begin() + b, kept_targets_.begin() + e);
    betas_.assign(kept_betas_.begin() + b, kept_betas_.begin() + e);
    replace_ring(affected_[i], targets_, betas_);
  }
  if (tracker_) tracker_->keep();
  if (backward_) backward_->keep();
  if (msdm_) msdm_->keep();
  v0_ = v1_ = -1;
  collapse_open_ = false;
  compact_rings();
}

}  // namespace msdm
