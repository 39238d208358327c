#include "control/simplify.h"

#include "metric/engine.h"
#include "metric/parallel.h"
#include "metric/surface.h"
#include "metric/tracker_support.h"

#include <Eigen/Eigenvalues>
#include <OpenMesh/Core/Geometry/QuadricT.hh>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <queue>
#include <vector>

namespace msdm {

namespace {

using Clock = std::chrono::steady_clock;
using Quadric = OpenMesh::Geometry::Quadricd;

struct Candidate {
  double cost;
  int vertex;
  int halfedge;
  unsigned version;
  bool operator>(const Candidate& o) const {
    if (cost != o.cost) return cost > o.cost;
    return vertex > o.vertex;  // deterministic order among equal costs
  }
};

class Simplifier {
 public:
  /// `cap`: the largest quadric error of a collapse taken (SimplifyOptions::
  /// geometry_cap), raised when nothing is left under it; infinite: none.
  Simplifier(const Mesh& reference, Mesh& mesh, const SimplifyOptions& opt,
             double cap = std::numeric_limits<double>::infinity())
      : reference_(reference), mesh_(mesh), opt_(opt), box_(bounding_box(mesh)), cap_(cap) {
    // Quadric order to a vertex count needs no metric until the end.
    if (opt.order == CollapseOrder::perceptual || budget() > 0.0) {
      if (opt.metric == EngineMetric::msdm)
        engine_ = std::make_unique<Msdm2Engine>(reference, mesh, opt.msdm);
      else
        engine_ = std::make_unique<Msdm2Engine>(reference, mesh, opt.msdm2,
                                                opt.symmetric ? Msdm2Sides::symmetric : Msdm2Sides::forward);
    }
    version_.assign(mesh.n_vertices(), 0);
    {
      quadric_.assign(mesh.n_vertices(), Quadric());
      for (auto f : mesh.faces()) {
        if (mesh.status(f).deleted()) continue;
        auto fv = mesh.fv_begin(f);
        const auto a = mesh.point(*fv), b = mesh.point(*++fv), c = mesh.point(*++fv);
        auto n = (b - a) % (c - a);
        const double len = n.norm();
        if (!(len > 0.0)) continue;
        n /= len;
        Quadric q(n[0], n[1], n[2], -(n | a));
        q *= 0.5 * len;  // weighted by the face's area (Garland-Heckbert; as OpenMesh's ModQuadric)
        for (auto v : mesh.fv_range(f)) quadric_[v.idx()] += q;
      }
    }
  }

  SimplifyResult run() {
    SimplifyResult res;
    res.vertices_in = live_vertices();
    res.faces_in = live_faces();
    const bool capped = cap_ < std::numeric_limits<double>::infinity();
    res.start_cap = capped ? cap_ : 0.0;
    vertices_ = res.vertices_in;
    rank_all();
    collapse_all(res);
    if (engine_ && opt_.relax_sweeps > 0) {
      res.relax_from = engine_->value();
      // With a budget, the relaxed state's lower score may admit collapses
      // the budget refused: rank and collapse again, then relax again, until
      // a round removes fewer than 1 in 200 of the vertices left (another
      // relaxation costs as much as the first for little: the 112k dragon
      // within MSDM2 0.4, 3 rounds for 158 vertices of 76k), or relaxation
      // moves nothing.
      for (;;) {
        ++res.relax_rounds;
        const std::size_t moved = relax(res);
        if (!(budget() > 0.0) || moved == 0 || (opt_.target_vertices && vertices_ <= opt_.target_vertices)) break;
        const std::size_t made = res.collapses;
        rank_all();
        collapse_all(res);
        if (res.collapses - made < std::max<std::size_t>(1, vertices_ / 200)) break;
      }
    }
    res.engines = twin_ ? 2 : engine_ ? 1 : 0;
    res.final_cap = capped ? cap_ : 0.0;
    res.tracked_value = engine_ ? engine_->value() : -1.0;
    res.vertices_out = live_vertices();
    res.faces_out = live_faces();
    return res;
  }

 private:
  /// Queues every live vertex's candidate (push_all in batches of 64), with
  /// SimplifyOptions::ranking_progress.
  void rank_all() {
    const std::size_t vertices = vertices_;
    std::size_t ranked = 0;
    auto last = Clock::now();
    if (opt_.ranking_progress) opt_.ranking_progress(0, vertices);
    std::vector<int> batch;
    for (auto v : mesh_.vertices()) {
      if (mesh_.status(v).deleted()) continue;
      batch.push_back(v.idx());
      ++ranked;
      if (batch.size() == 64 || ranked == vertices) {
        push_all(batch);
        batch.clear();
        if (opt_.ranking_progress && ranked < vertices && Clock::now() - last > std::chrono::milliseconds(250)) {
          opt_.ranking_progress(ranked, vertices);
          last = Clock::now();
        }
      }
    }
    push_all(batch);
    if (opt_.ranking_progress) opt_.ranking_progress(ranked, vertices);
  }

  /// Collapses from the queue until the target, or until nothing is left.
  void collapse_all(SimplifyResult& res) {
    const auto start = Clock::now();
    auto last_report = start;
    for (;;) {
      if (opt_.target_vertices && vertices_ <= opt_.target_vertices) break;
      if (heap_.empty()) {
        if (waiting_.empty()) break;
        // Nothing left under the cap: raise it, and queue what now fits.
        cap_ = std::max(2.0 * cap_, waiting_.top().cost);
        ++res.cap_raises;
        while (!waiting_.empty() && waiting_.top().cost <= cap_) {
          const Candidate w = waiting_.top();
          waiting_.pop();
          if (w.version == version_[w.vertex]) push(w.vertex);
        }
        continue;
      }
      const Candidate c = heap_.top();
      heap_.pop();
      if (c.version != version_[c.vertex] || mesh_.status(Mesh::VertexHandle(c.vertex)).deleted()) continue;
      const Mesh::HalfedgeHandle h(c.halfedge);
      if (!legal(h)) {
        push(c.vertex);
        continue;
      }
      const double error = quadric_error(h);
      if (error > cap_) {
        // Over the cap now: its to-vertex absorbed a neighbour since it was
        // queued (a quadric grows with every collapse into its vertex).
        waiting_.push({error, c.vertex, c.halfedge, c.version});
        continue;
      }
      // With a budget the collapse is tried in the engine first: the
      // candidate's cost may be stale (edits nearby since), so the budget is
      // checked on the current state, exactly, and a collapse within it keeps
      // the state the trial computed (keep_collapse) instead of computing it
      // again. The budget less 1e-12 relative: the final score is re-measured
      // on the rebuilt mesh, whose triangles may start at another corner
      // (rounding).
      const bool tried = budget() > 0.0;
      if (tried && engine_->try_collapse(h).value > budget() * (1.0 - 1e-12)) {
        engine_->undo_collapse();
        ++res.refused_by_budget;
        continue;  // re-queued when a neighbour changes
      }
      const int v0 = mesh_.from_vertex_handle(h).idx();
      const int v1 = mesh_.to_vertex_handle(h).idx();
      std::vector<int>& ring = ring_;
      ring.clear();
      for (auto q : mesh_.vv_range(Mesh::VertexHandle(v0))) ring.push_back(q.idx());
      res.max_quadric_error = std::max(res.max_quadric_error, error);
      auto make = [&] {
        if (tried)
          engine_->keep_collapse();
        else
          engine_->collapse(h);
      };
      if (twin_) {
        side_by_side(make, [&] { twin_->collapse(h); });  // both engines make it
      } else if (engine_) {
        make();
      } else {
        mesh_.collapse(h);
      }
      quadric_[v1] += quadric_[v0];
      ++res.collapses;
      --vertices_;
      ++version_[v0];
      push_all(ring);
      if (opt_.progress) {
        const auto now = Clock::now();
        if (now - last_report > std::chrono::milliseconds(250)) {
          opt_.progress(vertices_, engine_ ? engine_->value() : -1.0);
          last_report = now;
        }
      }
    }
  }

  /// SimplifyOptions::relax_sweeps: each vertex that relax_target() gives a
  /// place is moved there as a trial, kept when the tracked score did not
  /// rise, else put back and the trial undone (the engine restores its
  /// records: no second update); on the twin too, side by side, when there
  /// is one. Returns the vertices kept at a new place.
  std::size_t relax(SimplifyResult& res) {
    std::size_t moved_total = 0;
    const std::size_t per_sweep = mesh_.n_vertices();
    const std::size_t total = per_sweep * std::size_t(opt_.relax_sweeps);
    auto last = Clock::now();
    std::vector<int> moved(1);
    for (int sweep = 0; sweep < opt_.relax_sweeps; ++sweep) {
      ++res.relax_sweeps;
      std::size_t kept = 0;
      for (auto vh : mesh_.vertices()) {
        if (opt_.relax_progress && Clock::now() - last > std::chrono::milliseconds(250)) {
          opt_.relax_progress(std::size_t(sweep) * per_sweep + std::size_t(vh.idx()), total);
          last = Clock::now();
        }
        Mesh::Point target;
        if (!relax_target(vh, target)) continue;
        ++res.relax_tried;
        const Mesh::Point old = mesh_.point(vh);
        const double before = engine_->value();
        moved[0] = vh.idx();
        try_move(vh, target, moved);
        const bool keep = !(engine_->value() > before);
        end_move(vh, old, keep);
        kept += keep;
      }
      moved_total += kept;
      if (kept == 0) break;  // a sweep that moved nothing leaves the next one the same state
    }
    res.relax_moved += moved_total;
    if (opt_.relax_progress) opt_.relax_progress(total, total);
    return moved_total;
  }

  /// Moves v to p as a trial of the engine (and of the twin).
  void try_move(Mesh::VertexHandle v, const Mesh::Point& p, const std::vector<int>& moved) {
    mesh_.set_point(v, p);
    if (twin_) {
      twin_mesh_->set_point(v, p);
      side_by_side([&] { engine_->try_moved(moved); }, [&] { twin_->try_moved(moved); });
    } else {
      engine_->try_moved(moved);
    }
  }

  /// Ends try_move(): keeps the move, or puts v back at `old` and undoes it.
  void end_move(Mesh::VertexHandle v, const Mesh::Point& old, bool keep) {
    if (keep) {
      engine_->keep_moved();
      if (twin_) twin_->keep_moved();
      return;
    }
    mesh_.set_point(v, old);
    if (twin_) {
      twin_mesh_->set_point(v, old);
      side_by_side([&] { engine_->undo_moved(); }, [&] { twin_->undo_moved(); });
    } else {
      engine_->undo_moved();
    }
  }

  /// Where relax() tries vertex v: the minimum of its quadric (the plane
  /// quadrics of every input face collapsed into it; Garland-Heckbert's
  /// optimal placement), taken along the quadric's well-conditioned
  /// directions only (eigenvalues above 1e-3 of the largest; along the others
  /// v stays: a truncated pseudo-inverse), so the quadric error at the target
  /// is at most that at v. None (false) for a deleted, isolated or
  /// boundary vertex (boundaries stay), a vertex on the bounding box's faces
  /// or a target off its inside (the box, the metric's unit, stays), a step
  /// longer than v's longest edge, and a target that turns a face around v
  /// by 60 degrees or more (no flips, no slivers).
  bool relax_target(Mesh::VertexHandle v, Mesh::Point& target) const {
    if (mesh_.status(v).deleted() || mesh_.is_isolated(v) || mesh_.is_boundary(v)) return false;
    const auto p = mesh_.point(v);
    const Vec3 p0(p[0], p[1], p[2]);
    if (box_.on_face(p0)) return false;
    const Quadric& q = quadric_[v.idx()];
    Eigen::Matrix3d a;
    a << q.a(), q.b(), q.c(), q.b(), q.e(), q.f(), q.c(), q.f(), q.h();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(a);
    if (eig.info() != Eigen::Success) return false;
    const Vec3 lambda = eig.eigenvalues();  // increasing
    if (!(lambda[2] > 0.0)) return false;
    // The gradient of q at p0 is 2 (A p0 + b); the minimum along eigenvector u
    // of eigenvalue l is p0 - u (u . (A p0 + b)) / l.
    const Vec3 g = a * p0 + Vec3(q.d(), q.g(), q.i());
    Vec3 step = Vec3::Zero();
    for (int k = 0; k < 3; ++k)
      if (lambda[k] > 1e-3 * lambda[2]) step -= eig.eigenvectors().col(k) * (eig.eigenvectors().col(k).dot(g) / lambda[k]);
    const double length = step.norm();
    if (!(length > 0.0)) return false;
    double longest = 0.0;
    for (auto w : mesh_.vv_range(v)) longest = std::max(longest, (mesh_.point(w) - p).norm());
    if (!(length <= longest)) return false;
    const Vec3 p1 = p0 + step;
    if (!box_.contains(p1) || box_.on_face(p1)) return false;
    target = Mesh::Point(p1[0], p1[1], p1[2]);
    return faces_keep_side(v, target, 0.5);  // cos 60 degrees
  }

  double budget() const { return opt_.metric == EngineMetric::msdm ? opt_.max_msdm : opt_.max_msdm2; }
  std::size_t live_vertices() const {
    std::size_t n = 0;
    for (auto v : mesh_.vertices()) n += !mesh_.status(v).deleted();
    return n;
  }
  std::size_t live_faces() const {
    std::size_t n = 0;
    for (auto f : mesh_.faces()) n += !mesh_.status(f).deleted();
    return n;
  }

  /// OpenMesh's topological test, plus: v0 is no boundary vertex and does not
  /// span the bounding box, and no face around v0 flips.
  bool legal(Mesh::HalfedgeHandle h) const {
    if (!mesh_.is_collapse_ok(h)) return false;
    const auto v0 = mesh_.from_vertex_handle(h), v1 = mesh_.to_vertex_handle(h);
    if (mesh_.is_boundary(v0)) return false;
    // A tetrahedron (a closed component of 4 vertices, or a valence-3 cap):
    // is_collapse_ok lets it through, and the collapse leaves two faces on
    // the same three vertices, back to back. The test of OpenMesh's own
    // Decimater (BaseDecimaterT::is_collapse_legal).
    {
      const auto hl = mesh_.next_halfedge_handle(h), hr = mesh_.next_halfedge_handle(mesh_.opposite_halfedge_handle(h));
      const auto vl = mesh_.to_vertex_handle(hl), vr = mesh_.to_vertex_handle(hr);
      if (mesh_.valence(vl) == 3 && mesh_.valence(vr) == 3 && mesh_.find_halfedge(vl, vr).is_valid()) return false;
    }
    const auto& p0 = mesh_.point(v0);
    if (box_.on_face(Vec3(p0[0], p0[1], p0[2]))) return false;
    const auto fl = mesh_.face_handle(h), fr = mesh_.face_handle(mesh_.opposite_halfedge_handle(h));
    return faces_keep_side(v0, mesh_.point(v1), 0.0, fl, fr);
  }

  /// True when every face around v (but `skip_a` and `skip_b`, which a
  /// collapse removes) keeps, with v at p, a normal whose cosine with its
  /// normal before is above `min_cos` (0: no flip).
  bool faces_keep_side(Mesh::VertexHandle v, const Mesh::Point& p, double min_cos,
                       Mesh::FaceHandle skip_a = Mesh::FaceHandle(), Mesh::FaceHandle skip_b = Mesh::FaceHandle()) const {
    for (auto f : mesh_.vf_range(v)) {
      if (f == skip_a || f == skip_b) continue;
      Mesh::Point before[3], after[3];
      int k = 0;
      for (auto w : mesh_.fv_range(f)) {
        before[k] = mesh_.point(w);
        after[k] = w == v ? p : before[k];
        ++k;
      }
      const auto n0 = (before[1] - before[0]) % (before[2] - before[0]);
      const auto n1 = (after[1] - after[0]) % (after[2] - after[0]);
      const double bound = min_cos == 0.0 ? 0.0 : min_cos * n0.norm() * n1.norm();  // no roots for the flip test
      if (!((n0 | n1) > bound)) return false;
    }
    return true;
  }

  double quadric_error(Mesh::HalfedgeHandle h) const {
    const int v0 = mesh_.from_vertex_handle(h).idx(), v1 = mesh_.to_vertex_handle(h).idx();
    Quadric q = quadric_[v0];
    q += quadric_[v1];
    return q(mesh_.point(Mesh::VertexHandle(v1)));
  }

  /// Queues vertex v with its legal outgoing collapse of least quadric error,
  /// ranked by that error or, in perceptual order, by the change of the
  /// pooled sum of local^3 it makes (exact what-if; the global value is the
  /// cube root of that sum's mean, and every collapse removes one vertex, so
  /// this ranks as the value after the collapse does). The symmetric score
  /// has two sums over different vertex sets: there the change of the value
  /// itself.
  void push(int v) {
    pending_.assign(1, v);
    push_all(pending_);
  }

  /// push() of every vertex of `vs`, in their order. The candidates' what-ifs
  /// are independent (each leaves the state as it was): with a twin engine
  /// (see start_twin) they are shared out between the two engines, each on
  /// its own thread, and queued afterwards in order, so the queue is the
  /// same as one engine's.
  void push_all(const std::vector<int>& vs) {
    chosen_.clear();
    for (int v : vs) {
      ++version_[v];
      const Mesh::VertexHandle vh(v);
      if (mesh_.status(vh).deleted()) continue;
      double best = std::numeric_limits<double>::infinity();
      int best_h = -1;
      for (auto h : mesh_.voh_range(vh)) {
        if (!legal(h)) continue;
        const double c = quadric_error(h);
        if (c < best) {
          best = c;
          best_h = h.idx();
        }
      }
      if (best_h < 0) continue;
      if (best > cap_) {
        // Over the geometric cap: waits (no what-if) until the cap is raised
        // or a neighbour's collapse queues the vertex again.
        waiting_.push({best, v, best_h, version_[v]});
        continue;
      }
      if (opt_.order == CollapseOrder::perceptual && !engine_) continue;
      chosen_.push_back({best, v, best_h, version_[v]});
    }
    if (opt_.order == CollapseOrder::perceptual && !chosen_.empty()) {
      int first = 0;  // candidates before it are scored
      if (!twin_decided_) {
        // The first what-if of the run, alone: its size decides the twin.
        chosen_[0].cost = perceptual_cost(*engine_, chosen_[0].halfedge);
        first = 1;
        start_twin();
      }
      const int n = int(chosen_.size());
      if (twin_ && n - first > 1) {
        // Each engine takes the next candidate left (an atomic counter): the
        // costs land in their slots, whichever engine computed them.
        std::atomic<int> next{first};
        auto take = [&](Msdm2Engine& e) {
          for (int i = next++; i < n; i = next++) chosen_[i].cost = perceptual_cost(e, chosen_[i].halfedge);
        };
        side_by_side([&] { take(*engine_); }, [&] { take(*twin_); });
      } else {
        for (int i = first; i < n; ++i) chosen_[i].cost = perceptual_cost(*engine_, chosen_[i].halfedge);
      }
    }
    for (const Candidate& c : chosen_) heap_.push(c);
  }

  /// The change the collapse of halfedge h makes (exact what-if): one MSDM2
  /// direction, its pooled sum; symmetric MSDM2 or MSDM, the value.
  double perceptual_cost(Msdm2Engine& e, int h) const {
    const Msdm2Score after = e.score_after_collapse(Mesh::HalfedgeHandle(h));
    const Msdm2Score now = e.score();
    const bool one_sum = opt_.metric == EngineMetric::msdm2 && !opt_.symmetric;
    return one_sum ? after.pooled_sum - now.pooled_sum : after.value - now.value;
  }

  /// Decides, after the first what-if, whether a twin engine follows the mesh:
  /// a second copy of the mesh and of the engine, edited in lockstep, so that
  /// two what-ifs run at once, one per thread. Only where one what-if is too
  /// small to keep a thread team busy (below twice kParallelSamples: a coarse
  /// mesh, whose second core would otherwise idle or wait), with 2 threads or
  /// more, and for an engine of one direction (the symmetric one already
  /// updates its two directions on two threads). The same values: the
  /// engine's results do not depend on its threads, and both states are the
  /// same.
  void start_twin() {
    twin_decided_ = true;
    const int threads = resolve_threads(opt_.metric == EngineMetric::msdm ? opt_.msdm.threads : opt_.msdm2.threads);
    if (threads < 2 || (opt_.metric == EngineMetric::msdm2 && opt_.symmetric)) return;
    // Window samples of that what-if: the windows it walked, at the mean size.
    const double samples = double(engine_->walked()) * double(engine_->samples()) /
                           double(std::max<std::size_t>(live_vertices(), 1));
    // Measured (2 threads, simplify to 70 % / 90 %): the armadillo, 14.5k
    // samples per what-if (a team of two already), 29.3 s with one engine,
    // 27.7 s with the twin (peak 62 -> 97 MB); the 112k dragon, 28k samples,
    // 119.7 s against 122.0 s (152 -> 243 MB). Bimba, 2.1k: 3.23 -> 2.32 s.
    if (samples > 2.0 * double(kParallelSamples)) return;
    twin_mesh_ = std::make_unique<Mesh>(mesh_);
    twin_ = opt_.metric == EngineMetric::msdm ? std::make_unique<Msdm2Engine>(reference_, *twin_mesh_, opt_.msdm)
                                              : std::make_unique<Msdm2Engine>(reference_, *twin_mesh_, opt_.msdm2);
  }

  const Mesh& reference_;
  Mesh& mesh_;
  const SimplifyOptions& opt_;
  std::unique_ptr<Msdm2Engine> engine_;
  std::unique_ptr<Mesh> twin_mesh_;    ///< a copy of mesh_, edited in lockstep (start_twin)
  std::unique_ptr<Msdm2Engine> twin_;  ///< an engine on it
  bool twin_decided_ = false;
  std::vector<int> ring_, pending_;
  std::vector<Candidate> chosen_;
  BoundingBox box_;
  std::vector<unsigned> version_;
  std::vector<Quadric> quadric_;
  double cap_;
  std::size_t vertices_ = 0;  ///< live vertices
  using Queue = std::priority_queue<Candidate, std::vector<Candidate>, std::greater<Candidate>>;
  Queue heap_;
  Queue waiting_;  // over the cap, by quadric error
};

}  // namespace

namespace {

/// The mesh built afresh from its live vertices and faces, both in their
/// order (OpenMesh's garbage collection would move the last ones into the
/// holes: the face order decides SPEC's projection ties, and the engine ranked
/// the collapses with this order), as loading the written file builds it
/// (same halfedge order, hence the same score to the last bit as `msdm
/// compare` on the file). With `by_faces`, the vertices are numbered in the
/// order they first appear in the faces, isolated ones last (an STL file's
/// order on reading).
Mesh rebuilt(const Mesh& mesh, bool by_faces) {
  Mesh out;
  out.reserve(mesh.n_vertices(), mesh.n_edges(), mesh.n_faces());
  std::vector<Mesh::VertexHandle> index(mesh.n_vertices());
  if (by_faces)
    for (auto f : mesh.faces())
      for (auto v : mesh.fv_range(f))
        if (!mesh.status(f).deleted() && !index[v.idx()].is_valid()) index[v.idx()] = out.add_vertex(mesh.point(v));
  for (auto v : mesh.vertices())
    if (!mesh.status(v).deleted() && !index[v.idx()].is_valid()) index[v.idx()] = out.add_vertex(mesh.point(v));
  std::vector<Mesh::VertexHandle> face;
  for (auto f : mesh.faces()) {
    if (mesh.status(f).deleted()) continue;
    face.clear();
    for (auto v : mesh.fv_range(f)) face.push_back(index[v.idx()]);
    out.add_face(face);
  }
  return out;
}

}  // namespace

double geometry_cap_factor(const SimplifyOptions& options) {
  if (options.geometry_cap) return *options.geometry_cap;
  return options.target_vertices && options.order == CollapseOrder::perceptual ? kDefaultGeometryCap : 0.0;
}

SimplifyResult simplify(const Mesh& reference, Mesh& mesh, const SimplifyOptions& options) {
  if (options.metric == EngineMetric::msdm && (options.max_msdm2 > 0.0 || options.symmetric))
    throw Error("simplify: an MSDM2 budget or the symmetric MSDM2 with metric MSDM");
  if (options.metric == EngineMetric::msdm2 && options.max_msdm > 0.0)
    throw Error("simplify: an MSDM budget with metric MSDM2");
  const Surface r = Surface::from_mesh(reference);
  auto measure = [&](const Mesh& m) {
    const Surface d = Surface::from_mesh(m);
    if (options.metric == EngineMetric::msdm) {
      MsdmOptions o = options.msdm;
      o.project = true;
      return msdm(r, d, o).value;
    }
    return msdm2(r, d, options.symmetric, options.msdm2).value;
  };
  if (options.geometry_cap && *options.geometry_cap != 0.0) {
    if (!(*options.geometry_cap > 0.0 && std::isfinite(*options.geometry_cap)))
      throw Error("simplify: the geometry cap must be 0 or a positive number");
    if (!options.target_vertices || options.order != CollapseOrder::perceptual)
      throw Error("simplify: the geometry cap needs a target vertex count and the perceptual order");
  }
  const double cap_factor = geometry_cap_factor(options);
  if (options.relax_sweeps < 0) throw Error("simplify: the relaxation's sweeps must be 0 or more");
  const double budget = options.metric == EngineMetric::msdm ? options.max_msdm : options.max_msdm2;
  // The engine's state has OpenMesh's halfedge order of the working mesh; the
  // rebuilt mesh (and the written file) has the order of a fresh build. Both
  // metrics sum in flood order (rounding), and MSDM breaks exact
  // nearest-neighbour ties by it (eq. 11, SPEC): on meshes with exact ties
  // (symmetric synthetic ones) the re-measured value can then differ from the
  // tracked one. When it exceeds the budget, the run is repeated from the
  // same start with the budget lowered by twice the excess (at most 4 runs).
  const Mesh start = budget > 0.0 ? mesh : Mesh();
  SimplifyOptions attempt = options;
  SimplifyResult res;
  double cap = std::numeric_limits<double>::infinity();
  if (cap_factor > 0.0) {
    // The cap's unit: the largest quadric error plain quadric-order
    // decimation to the same count needs (no metric: fast).
    Mesh copy = mesh;
    SimplifyOptions quadric = options;
    quadric.order = CollapseOrder::quadric;
    quadric.geometry_cap = quadric.max_msdm2 = quadric.max_msdm = 0.0;
    quadric.progress = nullptr;
    if (options.cap_progress) quadric.progress = [&options](std::size_t left, double) { options.cap_progress(left); };
    quadric.ranking_progress = nullptr;
    cap = cap_factor * Simplifier(reference, copy, quadric).run().max_quadric_error;
  }
  for (int run = 1;; ++run) {
    {
      Simplifier s(reference, mesh, attempt, cap);
      res = s.run();
    }
    mesh = rebuilt(mesh, options.number_by_faces);
    res.value = measure(mesh);
    res.runs = run;
    if (!(budget > 0.0) || res.value <= budget || run == 4) break;
    const double lowered = (options.metric == EngineMetric::msdm ? attempt.max_msdm : attempt.max_msdm2) -
                           2.0 * (res.value - budget);
    if (!(lowered > 0.0)) break;
    (options.metric == EngineMetric::msdm ? attempt.max_msdm : attempt.max_msdm2) = lowered;
    mesh = start;
  }
  return res;
}

}  // namespace msdm
