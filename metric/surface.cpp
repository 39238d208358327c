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

void collapsed_ring(const Mesh& mesh, Mesh::HalfedgeHandle h, Mesh::VertexHandle p, const std::vector<Vec3>& points,
                    std::vector<int>& targets, std::vector<double>& betas) {
  const Mesh::HalfedgeHandle o = mesh.opposite_halfedge_handle(h);
  const int v0 = mesh.from_vertex_handle(h).idx(), v1 = mesh.to_vertex_handle(h).idx(), c = p.idx();
  const Mesh::FaceHandle fl = mesh.face_handle(h), fr = mesh.face_handle(o);
  const int vl = fl.is_valid() ? mesh.to_vertex_handle(mesh.next_halfedge_handle(h)).idx() : -1;
  const int vr = fr.is_valid() ? mesh.to_vertex_handle(mesh.next_halfedge_handle(o)).idx() : -1;
  // The faces around p after the collapse, in their own vertex order (a
  // face's first vertex does not change), v0 read as v1.
  struct Tri {
    int t[3];
  };
  static thread_local std::vector<Tri> tris;
  tris.clear();
  auto gather = [&](int around) {
    for (auto f : mesh.vf_range(Mesh::VertexHandle(around))) {
      if (f == fl || f == fr) continue;
      Tri tr;
      int k = 0;
      for (auto v : mesh.fv_range(f)) tr.t[k++] = v.idx() == v0 ? v1 : v.idx();
      tris.push_back(tr);
    }
  };
  gather(c);
  if (c == v1) gather(v0);
  // The face holding the directed edge a -> b, and its third corner.
  auto face_of = [&](int a, int b, int& third) -> const Tri* {
    for (const Tri& tr : tris)
      for (int i = 0; i < 3; ++i)
        if (tr.t[i] == a && tr.t[(i + 1) % 3] == b) {
          third = tr.t[(i + 2) % 3];
          return &tr;
        }
    return nullptr;
  };
  // The target of p's boundary halfedge (no face on it), or -1.
  auto boundary_target = [&]() {
    int third = 0;
    for (const Tri& tr : tris)
      for (int i = 0; i < 3; ++i)
        if (tr.t[i] == c && !face_of(c, tr.t[(i + 2) % 3], third)) return tr.t[(i + 2) % 3];
    return -1;
  };
  int start;
  if (c == v1 || c == vl || c == vr) {
    start = boundary_target();
    if (start < 0) start = c == v1 ? vr : v1;
  } else {
    start = mesh.to_vertex_handle(mesh.halfedge_handle(p)).idx();
    if (start == v0) start = v1;
  }
  auto normal = [&](const Tri& tr) { return triangle_normal(points[tr.t[0]], points[tr.t[1]], points[tr.t[2]]); };
  // The halfedges the collapse relinks: h, its opposite, and those of the
  // two faces it removes. Elsewhere a boundary halfedge keeps its next.
  auto relinked = [&](Mesh::HalfedgeHandle x) {
    if (x == h || x == o) return true;
    const Mesh::FaceHandle f = mesh.face_handle(x), g = mesh.face_handle(mesh.opposite_halfedge_handle(x));
    return (f.is_valid() && (f == fl || f == fr)) || (g.is_valid() && (g == fl || g == fr));
  };
  // After the boundary halfedge q -> p: where its boundary loop goes on from
  // p (OpenMesh's next halfedge, which the collapse leaves alone away from the
  // edge), so that a vertex met by several fans of faces (several boundary
  // gaps) is circled through all of them, as the mesh's circulator does; p's
  // one boundary halfedge otherwise.
  auto after_gap = [&](int q) {
    for (const int qa : {q, q == v1 ? v0 : -1})
      for (const int ca : {c, c == v1 ? v0 : -1}) {
        if (qa < 0 || ca < 0) continue;
        const Mesh::HalfedgeHandle in = mesh.find_halfedge(Mesh::VertexHandle(qa), Mesh::VertexHandle(ca));
        if (!in.is_valid() || !mesh.is_boundary(in) || relinked(in)) continue;
        const Mesh::HalfedgeHandle out = mesh.next_halfedge_handle(in);
        if (relinked(out)) continue;
        int r = mesh.to_vertex_handle(out).idx();
        if (r == v0) r = v1;
        int third = 0;
        if (r != c && !face_of(c, r, third)) return r;  // still a boundary halfedge of p
      }
    return boundary_target();
  };
  // OpenMesh's outgoing circulator turns clockwise: from p -> q to the next
  // halfedge of q -> p's face; past a boundary, the boundary loop's next.
  int q = start;
  for (std::size_t step = 0; step <= 2 * tris.size() + 1; ++step) {
    int next = -1, third = 0;
    const Tri* f1 = face_of(q, c, next);   // face of q -> p
    const Tri* f2 = face_of(c, q, third);  // face of p -> q
    targets.push_back(q);
    betas.push_back(f1 && f2 ? edge_beta(normal(*f1), normal(*f2), points[q] - points[c]) : 0.0);
    if (!f1) next = after_gap(q);
    if (next < 0 || next == start) return;
    q = next;
  }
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
