#include "metric/projection_tracker.h"

#include "metric/morton.h"
#include "metric/vertex_grid.h"

#include <omp.h>

#include <algorithm>
#include <limits>

namespace msdm {

namespace {

/// Bounding box of the vertices used by the live triangles (what
/// closest_point_tolerance measures).
BoundingBox used_box(const Surface& s, const std::vector<char>& alive) {
  BoxBuilder b;
  for (std::size_t f = 0; f < s.triangles.size(); ++f) {
    if (!alive.empty() && !alive[f]) continue;
    for (int v : s.triangles[f]) b.add(s.points[v]);
  }
  return b.box;
}

bool same_tolerance(const ClosestPointTolerance& a, const ClosestPointTolerance& b) {
  return a.absolute_tolerance == b.absolute_tolerance && a.slack == b.slack;
}

}  // namespace

ProjectionTracker::ProjectionTracker(const std::vector<Vec3>& queries, const Surface& target,
                                     const std::vector<char>& alive, int threads, const std::vector<int>* order)
    : queries_(queries), order_(order), target_(target), alive_(alive), threads_(std::max(1, threads)) {
  project_all();
}

ProjectionTracker::~ProjectionTracker() = default;

void ProjectionTracker::project_all() {
  tolerance_ = closest_point_tolerance(target_.points, target_.triangles, alive_);
  box_ = used_box(target_, alive_);
  index_ = std::make_unique<DynamicClosestPoint>(target_.points, target_.triangles, alive_,
                                                 tolerance_.absolute_tolerance, tolerance_.slack);
  grid_ = std::make_unique<QueryGrid>(queries_, tolerance_.absolute_tolerance, tolerance_.slack);
  const int nq = int(queries_.size());
  face_.assign(nq, -1);
  point_.assign(nq, Vec3::Zero());
  distance_.assign(nq, 0.0);
  const DynamicClosestPoint& index = *index_;
  // The queries in Morton order of their positions: neighbouring queries
  // share the search's tree nodes and triangles in the caches.
  const std::vector<int> order = locality_order(nq, order_, [this](int q) -> const Vec3& { return queries_[q]; });
#pragma omp parallel for num_threads(threads_) schedule(dynamic, 1024)
  for (int i = 0; i < nq; ++i) {
    const int q = order[i];
    const SurfacePoint sp = index.closest(queries_[q]);
    face_[q] = sp.face;
    point_[q] = sp.point;
    distance_[q] = sp.distance;
  }
  head_.assign(target_.points.size(), -1);
  next_.assign(3 * std::size_t(nq), -1);
  prev_.assign(3 * std::size_t(nq), -1);
  corner_.assign(3 * std::size_t(nq), -1);
  for (int q = 0; q < nq; ++q) {
    grid_->set_distance(q, distance_[q]);
    link(q);
  }
}

void ProjectionTracker::link(int q) {
  const int f = face_[q];
  if (f < 0) return;
  if (head_.size() < target_.points.size()) head_.resize(target_.points.size(), -1);
  for (int c = 0; c < 3; ++c) {
    const int n = 3 * q + c, u = target_.triangles[f][c];
    corner_[n] = u;
    prev_[n] = -1;
    next_[n] = head_[u];
    if (head_[u] >= 0) prev_[head_[u]] = n;
    head_[u] = n;
  }
}

void ProjectionTracker::unlink(int q) {
  for (int c = 0; c < 3; ++c) {
    const int n = 3 * q + c, u = corner_[n];
    if (u < 0) continue;
    if (prev_[n] >= 0) next_[prev_[n]] = next_[n];
    else head_[u] = next_[n];
    if (next_[n] >= 0) prev_[next_[n]] = prev_[n];
    corner_[n] = next_[n] = prev_[n] = -1;
  }
}

bool ProjectionTracker::update(const std::vector<int>& faces, std::vector<int>& changed) {
  changed.clear();
  Journal& j = journal_;
  const int nq = int(queries_.size());
  if (stamp_.size() != std::size_t(nq)) stamp_.assign(nq, 0);
  if (++stamp_id_ == 0) {
    std::fill(stamp_.begin(), stamp_.end(), 0u);
    stamp_id_ = 1;
  }
  // The search constants follow the box of the used vertices: a changed face
  // that touched its sides, or now leaves it, may change them.
  bool box_touched = false;
  std::vector<int>& candidates = candidates_;
  candidates.clear();
  for (int f : faces) {
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
    Vec3 hi = -lo;
    bool any = false;
    if (index_->indexed(f)) {
      index_->face_box(f, lo, hi);
      if (box_.on_face(lo) || box_.on_face(hi)) box_touched = true;
      index_->remove_face(f);
      if (j.open) j.ops.push_back({false, f});
      any = true;
    }
    if (f < int(alive_.size()) && alive_[f]) {
      index_->insert_face(f);
      if (j.open) j.ops.push_back({true, f});
      Vec3 nlo, nhi;
      index_->face_box(f, nlo, nhi);
      if (!box_.contains(nlo) || !box_.contains(nhi) || box_.on_face(nlo) || box_.on_face(nhi)) box_touched = true;
      lo = lo.cwiseMin(nlo);
      hi = hi.cwiseMax(nhi);
      any = true;
    }
    if (!any) continue;
    grid_->affected(lo, hi, near_);
    for (int q : near_)
      if (stamp_[q] != stamp_id_) {
        stamp_[q] = stamp_id_;
        candidates.push_back(q);
      }
  }
  if (box_touched) {
    const ClosestPointTolerance now = closest_point_tolerance(target_.points, target_.triangles, alive_);
    if (!same_tolerance(now, tolerance_)) {
      if (j.open && !j.full) {
        j.full = true;
        j.tolerance = tolerance_;
        j.box = box_;
        j.face = face_;
        j.point = point_;
        j.distance = distance_;
      }
      project_all();
      changed.resize(nq);
      for (int q = 0; q < nq; ++q) changed[q] = q;
      return true;
    }
    if (j.open && !j.box_saved) {
      j.box_saved = true;
      j.box = box_;
    }
    box_ = used_box(target_, alive_);
  }
  std::sort(candidates.begin(), candidates.end());
  for (int q : candidates) {
    const SurfacePoint sp = index_->closest(queries_[q]);
    bool corners_same = true;
    if (sp.face >= 0)
      for (int c = 0; c < 3; ++c) corners_same = corners_same && corner_[3 * q + c] == target_.triangles[sp.face][c];
    // The same point gives the same distance (|q - point|).
    if (sp.face == face_[q] && sp.point == point_[q] && corners_same) continue;
    if (j.open) j.queries.push_back({q, face_[q], point_[q], distance_[q]});
    unlink(q);
    face_[q] = sp.face;
    point_[q] = sp.point;
    distance_[q] = sp.distance;
    grid_->set_distance(q, sp.distance);
    link(q);
    changed.push_back(q);
  }
  return false;
}

void ProjectionTracker::begin_trial() {
  if (journal_.open) throw Error("projection tracker: a trial is already open");
  journal_ = Journal{};
  journal_.open = true;
}

void ProjectionTracker::rollback() {
  Journal& j = journal_;
  if (!j.open) throw Error("projection tracker: no trial to roll back");
  if (j.full) {
    // Rebuilt during the trial: rebuild the old state from the restored target.
    tolerance_ = j.tolerance;
    box_ = j.box;
    index_ = std::make_unique<DynamicClosestPoint>(target_.points, target_.triangles, alive_,
                                                   tolerance_.absolute_tolerance, tolerance_.slack);
    grid_ = std::make_unique<QueryGrid>(queries_, tolerance_.absolute_tolerance, tolerance_.slack);
    face_ = std::move(j.face);
    point_ = std::move(j.point);
    distance_ = std::move(j.distance);
    std::fill(head_.begin(), head_.end(), -1);
    std::fill(corner_.begin(), corner_.end(), -1);
    for (int q = 0; q < int(queries_.size()); ++q) {
      grid_->set_distance(q, distance_[q]);
      link(q);
    }
  } else {
    for (auto it = j.ops.rbegin(); it != j.ops.rend(); ++it) {
      if (it->first) index_->remove_face(it->second);
      else index_->insert_face(it->second);
    }
    for (auto it = j.queries.rbegin(); it != j.queries.rend(); ++it) {
      unlink(it->q);
      face_[it->q] = it->face;
      point_[it->q] = it->point;
      distance_[it->q] = it->distance;
      grid_->set_distance(it->q, it->distance);
      link(it->q);
    }
    if (j.box_saved) box_ = j.box;
  }
  journal_ = Journal{};
}

}  // namespace msdm
