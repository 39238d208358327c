#include "metric/surface.h"

#include "metric/morton.h"
#include "metric/parallel.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace msdm {

BoundingBox bounding_box(const std::vector<Vec3>& points) {
  BoxBuilder b;
  for (const Vec3& p : points) b.add(p);
  return b.box;
}

BoundingBox bounding_box(const Mesh& mesh, int skip) {
  BoxBuilder b;
  for (auto v : mesh.vertices()) {
    if (mesh.status(v).deleted() || v.idx() == skip) continue;
    const auto& q = mesh.point(v);
    b.add(Vec3(q[0], q[1], q[2]));
  }
  return b.box;
}

Vec3 triangle_normal(const Vec3& a, const Vec3& b, const Vec3& c) {
  Vec3 n = (b - a).cross(c - a);
  double len = n.norm();
  if (!(len > 0.0) || !std::isfinite(len)) return Vec3::Zero();
  return n / len;
}

namespace {

bool nonzero_area(const Vec3& a, const Vec3& b, const Vec3& c) { return (b - a).cross(c - a) != Vec3::Zero(); }

}  // namespace

bool has_area(const Surface& s) {
  for (const auto& t : s.triangles)
    if (nonzero_area(s.points[t[0]], s.points[t[1]], s.points[t[2]])) return true;
  return false;
}

void check_metric_input(const char* metric, const Surface& reference, const Surface& test) {
  for (const Surface* s : {&reference, &test}) {
    const std::string which = std::string(metric) + ": the " + (s == &reference ? "reference" : "test") + " mesh";
    if (s->face_count() == 0) throw Error(which + " has no face");
    if (!has_area(*s))
      throw Error(which + " has no surface: all " + std::to_string(s->face_count()) + " triangles have zero area");
    check_locality(*s, which);
  }
}

void check_locality(const Surface& s, const std::string& what) {
  if (!s.locality.empty() && !is_permutation_of(s.locality, int(s.vertex_count())))
    throw Error(what + " has a locality order of " + std::to_string(s.locality.size()) +
                " entries that is not a permutation of its " + std::to_string(s.vertex_count()) + " vertices");
}

bool has_area(const Mesh& mesh) {
  for (auto f : mesh.faces()) {
    if (mesh.status(f).deleted()) continue;
    Vec3 p[3];
    int k = 0;
    for (auto v : mesh.fv_range(f)) {
      if (k == 3) break;
      const auto& q = mesh.point(v);
      p[k++] = Vec3(q[0], q[1], q[2]);
    }
    if (k == 3 && nonzero_area(p[0], p[1], p[2])) return true;
  }
  return false;
}

double edge_beta(const Vec3& n1, const Vec3& n2, const Vec3& e) {
  const double len = e.norm();
  if (!(len > 0.0)) return 0.0;
  // SPEC curvature step 3: beta = asin(clamp(((n1 x n2) . e) / |e|, -1, 1)).
  return std::asin(std::clamp(n1.cross(n2).dot(e) / len, -1.0, 1.0));
}

Vec3 face_normal(const Mesh& mesh, Mesh::FaceHandle f, const std::vector<Vec3>& points) {
  int t[3], k = 0;
  for (auto v : mesh.fv_range(f)) t[k++] = v.idx();
  return triangle_normal(points[t[0]], points[t[1]], points[t[2]]);
}

namespace {

/// v's ring, one call emit(q, beta) per outgoing halfedge v -> q in
/// OpenMesh's order (SPEC curvature step 3: beta 0 on a boundary edge).
template <class Emit>
void for_each_ring_edge(const Mesh& mesh, Mesh::VertexHandle v, const std::vector<Vec3>& points,
                        const std::vector<Vec3>* face_normals, Emit&& emit) {
  auto normal = [&](Mesh::FaceHandle f) {
    return face_normals ? (*face_normals)[f.idx()] : face_normal(mesh, f, points);
  };
  if (mesh.status(v).deleted()) return;
  const Vec3& p = points[v.idx()];
  for (auto h : mesh.voh_range(v)) {
    const int q = mesh.to_vertex_handle(h).idx();
    auto f2 = mesh.face_handle(h);                                 // face of p -> q
    auto f1 = mesh.face_handle(mesh.opposite_halfedge_handle(h));  // face of q -> p
    double beta = 0.0;
    if (f1.is_valid() && f2.is_valid())
      beta = edge_beta(normal(f1), normal(f2), points[q] - p);
    emit(q, beta);
  }
}

}  // namespace

void append_ring(const Mesh& mesh, Mesh::VertexHandle v, const std::vector<Vec3>& points,
                 std::vector<int>& targets, std::vector<double>& betas, const std::vector<Vec3>* face_normals) {
  for_each_ring_edge(mesh, v, points, face_normals, [&](int q, double beta) {
    targets.push_back(q);
    betas.push_back(beta);
  });
}

CollapsedRings::CollapsedRings(const Mesh& mesh, Mesh::HalfedgeHandle h) : mesh_(mesh) {
  // PolyConnectivity::collapse: the edge, then each loop of two halfedges it
  // leaves (the faces on either side of h, when they were triangles).
  const HalfedgeHandle h1 = next(h), o = mesh_.opposite_halfedge_handle(h), o1 = next(o);
  collapse_edge(h);
  if (next(next(h1)) == h1) collapse_loop(next(h1));
  if (next(next(o1)) == o1) collapse_loop(o1);
}

template <class Key, class Value>
void CollapsedRings::Changes<Key, Value>::add(Key k, Value v) {
  if (n == items.size()) throw Error("collapsed rings: more changes than a collapse makes");
  items[n++] = {k, v};
}

template <class Key, class Value>
Value CollapsedRings::Changes<Key, Value>::find(Key k, Value otherwise) const {
  for (std::size_t i = n; i-- > 0;)
    if (items[i].first == k) return items[i].second;
  return otherwise;
}

Mesh::HalfedgeHandle CollapsedRings::next(HalfedgeHandle x) const {
  return next_.find(x, mesh_.next_halfedge_handle(x));
}
Mesh::HalfedgeHandle CollapsedRings::prev(HalfedgeHandle x) const {
  return prev_.find(x, mesh_.prev_halfedge_handle(x));
}
Mesh::FaceHandle CollapsedRings::face(HalfedgeHandle x) const { return face_.find(x, mesh_.face_handle(x)); }
Mesh::HalfedgeHandle CollapsedRings::halfedge(VertexHandle v) const {
  return vertex_.find(v, mesh_.halfedge_handle(v));
}
Mesh::HalfedgeHandle CollapsedRings::halfedge(FaceHandle f) const {
  return face_start_.find(f, mesh_.halfedge_handle(f));
}
Mesh::VertexHandle CollapsedRings::to(HalfedgeHandle x) const {
  const VertexHandle v = mesh_.to_vertex_handle(x);
  return v == removed_ ? kept_ : v;
}
void CollapsedRings::set_next(HalfedgeHandle x, HalfedgeHandle y) {  // as ArrayKernel: also y's prev
  next_.add(x, y);
  prev_.add(y, x);
}

// PolyConnectivity::adjust_outgoing_halfedge: from v's halfedge, clockwise,
// the first outgoing halfedge without a face becomes v's halfedge.
void CollapsedRings::adjust_outgoing(VertexHandle v) {
  const HalfedgeHandle start = halfedge(v);
  if (!start.is_valid()) return;
  HalfedgeHandle x = start;
  for (std::size_t step = 0; step < kMaxRing; ++step) {
    if (!face(x).is_valid()) {
      vertex_.add(v, x);
      return;
    }
    x = next(mesh_.opposite_halfedge_handle(x));
    if (x == start) return;
  }
}

// PolyConnectivity::collapse_edge.
void CollapsedRings::collapse_edge(HalfedgeHandle h) {
  const HalfedgeHandle hn = next(h), hp = prev(h);
  const HalfedgeHandle o = mesh_.opposite_halfedge_handle(h), on = next(o), op = prev(o);
  const FaceHandle fh = face(h), fo = face(o);
  const VertexHandle vh = to(h), vo = to(o);
  removed_ = vo;  // every halfedge into vo now ends at vh
  kept_ = vh;
  set_next(hp, hn);
  set_next(op, on);
  if (fh.is_valid()) face_start_.add(fh, hn);
  if (fo.is_valid()) face_start_.add(fo, on);
  if (halfedge(vh) == o) vertex_.add(vh, hn);
  adjust_outgoing(vh);
  vertex_.add(vo, HalfedgeHandle());  // isolated
}

// PolyConnectivity::collapse_loop.
void CollapsedRings::collapse_loop(HalfedgeHandle h0) {
  const HalfedgeHandle h1 = next(h0);
  const HalfedgeHandle o0 = mesh_.opposite_halfedge_handle(h0), o1 = mesh_.opposite_halfedge_handle(h1);
  const VertexHandle v0 = to(h0), v1 = to(h1);
  const FaceHandle fo = face(o0);
  const HalfedgeHandle after = next(o0);
  set_next(h1, after);
  set_next(prev(o0), h1);
  face_.add(h1, fo);
  vertex_.add(v0, h1);
  adjust_outgoing(v0);
  vertex_.add(v1, o1);
  adjust_outgoing(v1);
  if (fo.is_valid() && halfedge(fo) == o0) face_start_.add(fo, h1);
}

void CollapsedRings::ring(VertexHandle p, const std::vector<Vec3>& points, std::vector<int>& targets,
                          std::vector<double>& betas) const {
  // face_normal() on the collapsed mesh: the corners in fv_range's order
  // (from the face's halfedge, its to-vertex first).
  auto normal = [&](FaceHandle f) {
    HalfedgeHandle x = halfedge(f);
    int t[3];
    for (int k = 0; k < 3; ++k, x = next(x)) t[k] = to(x).idx();
    return triangle_normal(points[t[0]], points[t[1]], points[t[2]]);
  };
  // for_each_ring_edge() on the collapsed mesh: OpenMesh's outgoing
  // circulator (clockwise: the next halfedge of the opposite one) from p's
  // halfedge.
  const HalfedgeHandle start = halfedge(p);
  if (!start.is_valid()) return;
  const Vec3& pp = points[p.idx()];
  HalfedgeHandle x = start;
  for (std::size_t step = 0; step < kMaxRing; ++step) {
    const HalfedgeHandle back = mesh_.opposite_halfedge_handle(x);
    const int q = to(x).idx();
    const FaceHandle f2 = face(x), f1 = face(back);  // faces of p -> q and of q -> p
    targets.push_back(q);
    betas.push_back(f1.is_valid() && f2.is_valid() ? edge_beta(normal(f1), normal(f2), points[q] - pp) : 0.0);
    x = next(back);
    if (x == start) return;
  }
}

void collapsed_ring(const Mesh& mesh, Mesh::HalfedgeHandle h, Mesh::VertexHandle p, const std::vector<Vec3>& points,
                    std::vector<int>& targets, std::vector<double>& betas) {
  CollapsedRings(mesh, h).ring(p, points, targets, betas);
}

std::string coordinate_range_problem(const BoundingBox& box) {
  const double largest = std::max(box.min.cwiseAbs().maxCoeff(), box.max.cwiseAbs().maxCoeff());
  if (!(largest <= kMaxCoordinate))
    return "coordinates up to " + message_number(largest, 3) + ", too large for double-precision metrics (at most " +
           message_number(kMaxCoordinate, 3) + "; scale the mesh down)";
  const double extent = box.maxdim();
  if (extent > 0.0 && extent < kMinExtent)
    return "a bounding box of largest side " + message_number(extent, 3) +
           ", too small for double-precision metrics (at least " + message_number(kMinExtent, 3) +
           "; scale the mesh up)";
  return {};
}

std::string frame_mismatch(const BoundingBox& reference, const BoundingBox& test) {
  // Distance between the boxes: per axis, the gap between the intervals.
  const std::string advice = "; the metrics assume both meshes in one frame and one unit (check the alignment)";
  const Vec3 gap = (reference.min - test.max).cwiseMax(test.min - reference.max).cwiseMax(0.0);
  const double diagonal = reference.diagonal();
  if (gap.norm() > 1e-9 * diagonal)
    return "its bounding box does not overlap the reference's (they are " +
           message_number(gap.norm() / diagonal, 3) + " reference diagonals apart)" + advice;
  const double r = reference.maxdim(), t = test.maxdim();
  if (r > 0 && t > 0 && (t > kFrameRatio * r || r > kFrameRatio * t))
    return "its bounding box's largest side is " + message_number(t, 3) + " against the reference's " +
           message_number(r, 3) + " (" + message_number(t > r ? t / r : r / t, 3) +
           (t > r ? " times larger)" : " times smaller)") + advice;
  return {};
}

Surface Surface::from_mesh(const Mesh& mesh) {
  Surface s;
  const int nv = int(mesh.n_vertices());
  const int nf = int(mesh.n_faces());
  const int threads = resolve_threads(0);
  s.points.resize(nv);
  for (auto v : mesh.vertices()) {
    const auto& p = mesh.point(v);
    s.points[v.idx()] = Vec3(p[0], p[1], p[2]);
  }
  s.bbox = bounding_box(mesh);
  if (const std::string problem = coordinate_range_problem(s.bbox); !problem.empty()) throw Error("mesh: " + problem);

  s.triangles.reserve(nf);
  for (auto f : mesh.faces()) {
    if (mesh.status(f).deleted()) continue;
    std::array<int, 3> t{};
    int k = 0;
    for (auto v : mesh.fv_range(f)) t[k++] = v.idx();
    s.triangles.push_back(t);
  }
  std::vector<Vec3> normals(nf, Vec3::Zero());  // once per face, for the betas
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int f = 0; f < nf; ++f) {
    const Mesh::FaceHandle fh(f);
    if (!mesh.status(fh).deleted()) normals[f] = face_normal(mesh, fh, s.points);
  }

  // The rings in the locality order, as the loops read them: each vertex's
  // slot from the valences, then the slots filled in parallel (the same
  // arrays as appending them one by one).
  s.locality = morton_order(nv, [&s](int i) -> const Vec3& { return s.points[i]; });
  s.adj_begin.assign(nv, 0);
  s.adj_end.assign(nv, 0);
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int v = 0; v < nv; ++v) {
    const Mesh::VertexHandle vh(v);
    s.adj_end[v] = mesh.status(vh).deleted() ? 0 : int(mesh.valence(vh));
  }
  int halfedges = 0;
  for (int i : s.locality) {
    s.adj_begin[i] = halfedges;
    halfedges += s.adj_end[i];
    s.adj_end[i] = halfedges;
  }
  s.adj_target.resize(halfedges);
  s.adj_beta.resize(halfedges);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 4096)
  for (int v = 0; v < nv; ++v) {
    int k = s.adj_begin[v];
    for_each_ring_edge(mesh, Mesh::VertexHandle(v), s.points, &normals, [&](int q, double beta) {
      s.adj_target[k] = q;
      s.adj_beta[k] = beta;
      ++k;
    });
  }
  return s;
}

}  // namespace msdm
