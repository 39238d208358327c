#include "metric/projection_tracker.h"

#include "metric/morton.h"
#include "metric/positions.h"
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
    : queries_(queries),
      order_(order),
      target_(target),
      alive_(alive),
      threads_(std::max(1, threads)) {
  const std::vector<std::uint32_t> first = first_at_position(queries, true);
  const int nq = int(queries.size());
  site_of_.assign(nq, -1);
  std::vector<int> copies(nq + 1, 0);
  for (int q = 0; q < nq; ++q)
    if (int(first[q]) == q) {
      site_of_[q] = int(site_query_.size());
      site_query_.push_back(q);
    }
  for (int q = 0; q < nq; ++q)
    if (int(first[q]) != q) site_of_[q] = site_of_[first[q]], ++copies[site_of_[q] + 1];
  const int ns = int(site_query_.size());
  site_begin_.assign(copies.begin(), copies.begin() + ns + 1);
  for (int i = 0; i < ns; ++i) site_begin_[i + 1] += site_begin_[i];
  site_copies_.resize(site_begin_[ns]);
  std::vector<int> fill(site_begin_.begin(), site_begin_.end() - 1);
  for (int q = 0; q < nq; ++q)
    if (int(first[q]) != q) site_copies_[fill[site_of_[q]]++] = q;
  if (ns < nq)  // else the positions are the queries, in their order
    for (int q : site_query_) site_point_.push_back(queries[q]);
  project_all();
}

ProjectionTracker::~ProjectionTracker() = default;

void ProjectionTracker::project_all() {
  tolerance_ = closest_point_tolerance(target_.points, target_.triangles, alive_);
  box_ = used_box(target_, alive_);
  index_ = std::make_unique<DynamicClosestPoint>(target_.points, target_.triangles, alive_,
                                                 tolerance_.absolute_tolerance, tolerance_.slack);
  grid_ = std::make_unique<QueryGrid>(site_points(), tolerance_.absolute_tolerance, tolerance_.slack);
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
    if (site_query_[site_of_[q]] != q) continue;  // a copy: below
    const SurfacePoint sp = index.closest(queries_[q]);
    face_[q] = sp.face;
    point_[q] = sp.point;
    distance_[q] = sp.distance;
  }
  for (int q = 0; q < nq; ++q)
    if (const int first = site_query_[site_of_[q]]; first != q) {
      face_[q] = face_[first];
      point_[q] = point_[first];
      distance_[q] = distance_[first];
    }
  head_.assign(target_.points.size(), -1);
  next_.assign(3 * std::size_t(nq), -1);
  prev_.assign(3 * std::size_t(nq), -1);
  corner_.assign(3 * std::size_t(nq), -1);
  for (int i = 0; i < int(site_query_.size()); ++i) grid_->set_distance(i, distance_[site_query_[i]]);
  for (int q = 0; q < nq; ++q) link(q);
}

void ProjectionTracker::assign(int q, const SurfacePoint& sp) {
  unlink(q);
  face_[q] = sp.face;
  point_[q] = sp.point;
  distance_[q] = sp.distance;
  link(q);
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
  if (stamp_.size() != site_query_.size()) stamp_.assign(site_query_.size(), 0);
  if (face_mark_.size() < target_.triangles.size()) face_mark_.resize(target_.triangles.size(), 0);
  if (++stamp_id_ == 0) {
    std::fill(stamp_.begin(), stamp_.end(), 0u);
    std::fill(face_mark_.begin(), face_mark_.end(), 0u);
    stamp_id_ = 1;
  }
  for (int f : faces)
    if (f >= 0 && f < int(face_mark_.size())) face_mark_[f] = stamp_id_;
  // The search constants follow the box of the used vertices: a changed face
  // that touched its sides, or now leaves it, may change them.
  bool box_touched = false;
  std::vector<int>& candidates = candidates_;
  candidates.clear();
  auto add = [&]() {
    for (int q : near_)
      if (stamp_[q] != stamp_id_) {
        stamp_[q] = stamp_id_;
        candidates.push_back(q);
      }
  };
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (int f : faces) {
    const bool was = index_->indexed(f), now = f < int(alive_.size()) && alive_[f];
    Vec3 lo = Vec3::Constant(kInf), hi = -lo, nlo = lo, nhi = hi;
    std::array<Vec3, 3> old_corners, corners;
    bool old_wide = false, new_wide = false;
    if (was) {
      index_->face_box(f, lo, hi);
      if (box_.on_face(lo) || box_.on_face(hi)) box_touched = true;
      old_wide = index_->wide_corners(f, old_corners);
      index_->remove_face(f);
      if (j.open) j.ops.push_back({false, f});
    }
    if (now) {
      index_->insert_face(f);
      if (j.open) j.ops.push_back({true, f});
      index_->face_box(f, nlo, nhi);
      if (!box_.contains(nlo) || !box_.contains(nhi) || box_.on_face(nlo) || box_.on_face(nhi)) box_touched = true;
      new_wide = index_->wide_corners(f, corners);
    }
    if (!old_wide && !new_wide) {  // one box holding both geometries
      if (was || now) {
        grid_->affected(lo.cwiseMin(nlo), hi.cwiseMax(nhi), near_);
        add();
      }
      continue;
    }
    // A wide face (a spike from a pile) before or after the change: the
    // queries near each of its two triangles, not all of its boxes'.
    if (was) {
      if (old_wide) grid_->affected(old_corners, near_);
      else grid_->affected(lo, hi, near_);
      add();
    }
    if (now) {
      if (!new_wide)  // not kept by the index: the geometry just indexed
        for (int k = 0; k < 3; ++k) corners[k] = target_.points[target_.triangles[f][k]];
      grid_->affected(corners, near_);
      add();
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
  bool copies = false;
  const double zero_limit = tie_tolerance(0.0, tolerance_.absolute_tolerance);
  for (int site : candidates) {
    const int q = site_query_[site];
    SurfacePoint sp;
    const int w = face_[q];
    if (w >= 0 && distance_[q] == 0.0 && face_mark_[w] != stamp_id_) {
      // On the surface, on a face that did not change: the minimum stays 0,
      // so the tie limit stays tie_tolerance(0), and the unchanged faces'
      // lowest index within it stays w (the search's answer before). A
      // changed face of lower index within the limit wins instead (SPEC tie
      // rule): the search's answer, without the search (at a vertex of D
      // every face around it is within the limit: at a pile, thousands).
      sp = SurfacePoint{point_[q], w, 0.0};
      for (int f : faces) {
        if (f >= sp.face || !(f < int(alive_.size()) && alive_[f])) continue;
        const std::array<int, 3>& t = target_.triangles[f];
        const Vec3 p = closest_point_on_triangle(queries_[q], target_.points[t[0]], target_.points[t[1]],
                                                 target_.points[t[2]]);
        const double d = (queries_[q] - p).norm();
        if (d <= zero_limit) sp = SurfacePoint{p, f, d};
      }
    } else {
      sp = index_->closest(queries_[q]);
    }
    bool corners_same = true;
    if (sp.face >= 0)
      for (int c = 0; c < 3; ++c) corners_same = corners_same && corner_[3 * q + c] == target_.triangles[sp.face][c];
    // The same point gives the same distance (|q - point|).
    if (sp.face == face_[q] && sp.point == point_[q] && corners_same) continue;
    grid_->set_distance(site, sp.distance);
    // The position's queries: the same coordinates, the same answer.
    for (int k = site_begin_[site] - 1; k < site_begin_[site + 1]; ++k) {
      const int c = k < site_begin_[site] ? q : site_copies_[k];
      if (j.open) j.queries.push_back({c, face_[c], point_[c], distance_[c]});
      assign(c, sp);
      changed.push_back(c);
    }
    copies = copies || site_begin_[site + 1] > site_begin_[site];
  }
  if (copies) std::sort(changed.begin(), changed.end());
  return false;
}

void ProjectionTracker::begin_trial() {
  if (journal_.open) throw Error("projection tracker: a trial is already open");
  journal_ = Journal{};
  journal_.open = true;
}

void ProjectionTracker::keep() {
  if (!journal_.open) throw Error("projection tracker: no trial to keep");
  journal_ = Journal{};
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
    grid_ = std::make_unique<QueryGrid>(site_points(), tolerance_.absolute_tolerance, tolerance_.slack);
    face_ = std::move(j.face);
    point_ = std::move(j.point);
    distance_ = std::move(j.distance);
    std::fill(head_.begin(), head_.end(), -1);
    std::fill(corner_.begin(), corner_.end(), -1);
    for (int i = 0; i < int(site_query_.size()); ++i) grid_->set_distance(i, distance_[site_query_[i]]);
    for (int q = 0; q < int(queries_.size()); ++q) link(q);
  } else {
    for (auto it = j.ops.rbegin(); it != j.ops.rend(); ++it) {
      if (it->first) index_->remove_face(it->second);
      else index_->insert_face(it->second);
    }
    for (auto it = j.queries.rbegin(); it != j.queries.rend(); ++it) {
      assign(it->q, SurfacePoint{it->point, it->face, it->distance});
      const int site = site_of_[it->q];
      if (site_query_[site] == it->q) grid_->set_distance(site, it->distance);
    }
    if (j.box_saved) box_ = j.box;
  }
  journal_ = Journal{};
}

}  // namespace msdm
