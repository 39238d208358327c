// Closest points of a fixed point set (the reference's vertices) on a surface
// under edit (SPEC MSDM2 step 1 for the direction R -> D, and MSDM's
// projection mode, while D is simplified or moved): after an edit only the
// points that a changed triangle could reach are searched again.
#pragma once

#include "metric/closest_point.h"
#include "metric/dynamic_closest_point.h"
#include "metric/surface.h"

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

namespace msdm {

class ProjectionTracker {
 public:
  /// Projects every point of `queries` on the triangles f of `target` with
  /// alive[f] != 0 (alive empty: all), with the search constants
  /// closest_point_tolerance() of those triangles, as a ClosestPointIndex
  /// over them gives (same face by SPEC's tie rule, same point). The three
  /// arguments are kept by reference: the caller edits `target` and `alive`
  /// and then calls update(). `order`, when given (kept by reference too), is
  /// the order in which to search the queries (the queries' Surface's
  /// locality; a Morton order of them is made when it is null or of another
  /// size); no result depends on it. Throws Error as ClosestPointIndex.
  ProjectionTracker(const std::vector<Vec3>& queries, const Surface& target, const std::vector<char>& alive,
                    int threads, const std::vector<int>* order = nullptr);
  ~ProjectionTracker();

  /// After the triangles `faces` of the target changed (their vertices moved,
  /// a corner was rewritten, or alive[f] became 0), searches again every
  /// query they could reach and replaces `changed` by the queries whose face,
  /// point or face corners changed (ascending, each once). When the search
  /// constants changed with the target's vertices, every query is searched
  /// again and the function returns true (`changed` then lists every query).
  bool update(const std::vector<int>& faces, std::vector<int>& changed);

  int face(int q) const { return face_[q]; }  ///< -1 when the target has no triangle
  const Vec3& point(int q) const { return point_[q]; }
  const std::vector<Vec3>& points() const { return point_; }  ///< every query's closest point
  std::size_t size() const { return face_.size(); }

  /// Calls f(q) for every query whose face has target vertex u as a corner.
  template <class F>
  void for_each_at_vertex(int u, F&& f) const {
    if (u < 0 || u >= int(head_.size())) return;
    for (int n = head_[u]; n >= 0; n = next_[n]) f(n / 3);
  }

  /// update() inside a trial is undone by rollback(), after the caller has
  /// restored the target's triangles, points and alive flags.
  void begin_trial();
  void rollback();
  void keep();  ///< ends the trial keeping its state

 private:
  void project_all();
  void link(int q);
  void unlink(int q);

  const std::vector<Vec3>& queries_;
  const std::vector<int>* order_;  ///< the caller's order of the queries, or null
  const Surface& target_;
  const std::vector<char>& alive_;
  int threads_ = 1;
  ClosestPointTolerance tolerance_;
  BoundingBox box_;  // of the vertices used by live triangles (what the tolerance measures)
  std::unique_ptr<DynamicClosestPoint> index_;
  std::unique_ptr<QueryGrid> grid_;
  // The distinct positions of the queries (coordinates equal bit for bit):
  // only they are searched and held by the query grid, each copy taking its
  // position's answer (vertices piled at one point would each search the
  // same fan of spikes, and each be affected by every change of one).
  // Position i: query site_query_[i] (the lowest at it), copies
  // site_copies_[site_begin_[i] .. site_begin_[i + 1]) (ascending).
  std::vector<int> site_of_;  // per query
  std::vector<int> site_query_, site_begin_, site_copies_;
  std::vector<Vec3> site_point_;  // empty when no two queries share a position
  const std::vector<Vec3>& site_points() const { return site_point_.empty() ? queries_ : site_point_; }
  void assign(int q, const SurfacePoint& sp);  // sets q's answer, relinked
  std::vector<int> face_;
  std::vector<Vec3> point_;
  std::vector<double> distance_;
  // Corner lists: node 3q + c links query q into the list of its face's
  // corner c (doubly linked, so that a query moves in O(1)).
  std::vector<int> head_, next_, prev_, corner_;
  std::vector<std::uint32_t> stamp_;      // per position
  std::vector<std::uint32_t> face_mark_;  // per target face: stamp_id_ when in update()'s faces
  std::uint32_t stamp_id_ = 0;
  std::vector<int> near_, candidates_;  // update()'s buffers

  struct Journal {
    bool open = false;
    bool full = false;
    bool box_saved = false;
    BoundingBox box;
    struct Query {
      int q;
      int face;
      Vec3 point;
      double distance;
    };
    std::vector<Query> queries;            // old state of each query searched again
    std::vector<std::pair<bool, int>> ops; // (inserted?, face) of the index, in order
    // A full recompute during the trial: the whole old state.
    ClosestPointTolerance tolerance;
    std::vector<int> face;
    std::vector<Vec3> point;
    std::vector<double> distance;
  } journal_;
};

}  // namespace msdm
