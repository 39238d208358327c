// Flat, read-only view of a triangle mesh for the metric's hot loops.
#pragma once

#include "metric/mesh.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace msdm {

using Vec3 = Eigen::Vector3d;

/// Axis-aligned bounding box of a point set; `maxdim` is its largest side
/// (SPEC, "Common ground").
struct BoundingBox {
  Vec3 min = Vec3::Constant(0.0);
  Vec3 max = Vec3::Constant(0.0);
  double maxdim() const { return (max - min).maxCoeff(); }
  double diagonal() const { return (max - min).norm(); }
  /// True when p lies on a face of the box (removing or moving it may shrink the box).
  bool on_face(const Vec3& p) const {
    for (int k = 0; k < 3; ++k)
      if (p[k] == min[k] || p[k] == max[k]) return true;
    return false;
  }
  bool contains(const Vec3& p) const {
    for (int k = 0; k < 3; ++k)
      if (!(p[k] >= min[k] && p[k] <= max[k])) return false;
    return true;
  }
};

/// Positions, triangles and an outgoing-halfedge adjacency, built from an
/// OpenMesh mesh. Vertex i and face f are OpenMesh's vertex i and face f
/// (file order; deleted faces are left out, deleted vertices have no
/// halfedge). For vertex v, its outgoing halfedges v -> q are the entries
/// adj_begin[v] .. adj_end[v]-1 of `adj_target` and `adj_beta`: contiguous
/// and in the locality order after from_mesh, anywhere in the arrays once the
/// incremental engine (metric/engine.h) has rewritten a vertex's ring.
struct Surface {
  std::vector<Vec3> points;
  std::vector<std::array<int, 3>> triangles;
  std::vector<int> adj_begin;         ///< size V
  std::vector<int> adj_end;           ///< size V
  std::vector<int> adj_target;        ///< q of halfedge v -> q
  /// beta of SPEC curvature step 3 for halfedge v -> q with its unclipped
  /// vector: asin(clamp(((n1 x n2) . e) / |e|, -1, 1)), n1 the face of q -> v,
  /// n2 the face of v -> q; 0 for boundary and zero-length edges.
  std::vector<double> adj_beta;
  BoundingBox bbox;
  /// The vertices in Morton order of their positions (from_mesh): the order
  /// in which the per-vertex loops take them, so that neighbouring vertices
  /// are worked on close together in time and share the caches (on a mesh
  /// whose file order is random, MSDM2 takes a third of the time). Never
  /// the order of a result: every vertex's work is its own. Empty: index order;
  /// otherwise it must be a permutation of the vertices (check_locality: the
  /// metrics and the curvature fields refuse another).
  std::vector<int> locality;

  std::size_t vertex_count() const { return points.size(); }
  /// The i-th vertex of the locality order (i itself without one).
  int vertex_in_locality_order(int i) const {
    return locality.size() == points.size() ? locality[i] : i;
  }
  std::size_t face_count() const { return triangles.size(); }
  bool isolated(int v) const { return adj_begin[v] == adj_end[v]; }
  double maxdim() const { return bbox.maxdim(); }

  /// Throws msdm::Error for coordinates out of the metrics' range
  /// (coordinate_range_problem).
  static Surface from_mesh(const Mesh& mesh);
};

/// Grows a box point by point (the first point sets it).
struct BoxBuilder {
  BoundingBox box;
  bool empty = true;
  void add(const Vec3& p) {
    if (empty) {
      box.min = box.max = p;
      empty = false;
    }
    box.min = box.min.cwiseMin(p);
    box.max = box.max.cwiseMax(p);
  }
};

BoundingBox bounding_box(const std::vector<Vec3>& points);

/// Coordinates that the metrics' double-precision arithmetic holds without
/// overflow or underflow: its clip quadratics, Heron areas and squared cross
/// products multiply up to four lengths, so magnitudes up to
/// kMaxCoordinate and a bounding box whose largest side is at least
/// kMinExtent (or 0: a mesh whose vertices coincide is refused where it
/// matters). The cow pair scaled by 2^300 gave MSDM2 NaN, by 2^-300 every
/// value 0; from 2^-15 to 2^195 the values are the same bit for bit (smaller
/// scales differ through SPEC curvature step 2's absolute epsilon, not
/// through range). Returns what is wrong, in a sentence, or an empty string.
constexpr double kMaxCoordinate = 1e60;
constexpr double kMinExtent = 1e-60;
std::string coordinate_range_problem(const BoundingBox& box);

/// Why a test mesh does not look to be in the reference's frame and units,
/// in a sentence that ends with that advice, or an empty string: their
/// bounding boxes are apart (by more than 1e-9 of the reference's diagonal),
/// or their largest sides differ by more than kFrameRatio times. The metrics
/// assume aligned meshes; a distortion, a simplification or a watermark
/// keeps the box where it was and about its size, but MSDM2 gives a number
/// even for a mesh 24 diagonals away (the cow pair, shifted: 0.568 against
/// 0.513), so callers say so.
constexpr double kFrameRatio = 10.0;
std::string frame_mismatch(const BoundingBox& reference, const BoundingBox& test);

/// Bounding box of the mesh's vertices that are not deleted (isolated ones
/// included, as the reference implementation reads them), leaving out vertex
/// `skip` too when it is >= 0.
BoundingBox bounding_box(const Mesh& mesh, int skip = -1);

/// beta of SPEC curvature step 3 for the edge vector e between the faces of
/// normals n1 (face of q -> p) and n2 (face of p -> q):
/// asin(clamp(((n1 x n2) . e) / |e|, -1, 1)); 0 for a zero-length edge.
double edge_beta(const Vec3& n1, const Vec3& n2, const Vec3& e);

/// Unit normal of mesh face f from `points` (triangle_normal of its vertices in
/// the face's own order).
Vec3 face_normal(const Mesh& mesh, Mesh::FaceHandle f, const std::vector<Vec3>& points);

/// The outgoing halfedges of vertex v in OpenMesh's order, as Surface stores
/// them: targets and betas appended to the two vectors (nothing for a deleted
/// or isolated vertex). Positions are read from `points`; face normals from
/// `face_normals` (indexed by face) when given, else computed.
void append_ring(const Mesh& mesh, Mesh::VertexHandle v, const std::vector<Vec3>& points,
                 std::vector<int>& targets, std::vector<double>& betas,
                 const std::vector<Vec3>* face_normals = nullptr);

/// What append_ring() will give for a vertex once `mesh.collapse(h)` has run
/// (h's from-vertex into its to-vertex), read from the mesh before it: the
/// same targets and betas in the same order, which the window walks follow
/// (SPEC's tie rules go by that order). The collapse's changes to the
/// connectivity (halfedge links, the faces of halfedges and the first
/// halfedges of vertices and faces) are made on a local record, step by step
/// as OpenMesh's PolyConnectivity::collapse makes them (collapse_edge, then
/// collapse_loop for each two-halfedge loop, with adjust_outgoing_halfedge
/// where it calls it); the ring is then circulated as OpenMesh's outgoing
/// circulator goes over that state. So a vertex met by several fans of faces
/// (several boundary gaps, which the Stanford scans have) gets its fans in
/// the order the collapsed mesh links them, the to-vertex and the two corners
/// included. Requires mesh.is_collapse_ok(h); the mesh must not change while
/// this is used.
class CollapsedRings {
 public:
  CollapsedRings(const Mesh& mesh, Mesh::HalfedgeHandle h);
  /// Appends p's ring after the collapse (nothing for the removed vertex).
  void ring(Mesh::VertexHandle p, const std::vector<Vec3>& points, std::vector<int>& targets,
            std::vector<double>& betas) const;

 private:
  using HalfedgeHandle = Mesh::HalfedgeHandle;
  using VertexHandle = Mesh::VertexHandle;
  using FaceHandle = Mesh::FaceHandle;
  static constexpr std::size_t kMaxRing = 1u << 20;  // a bound on a circulation (a broken mesh's loop)

  /// Changes of one kind, newest last (a lookup takes the newest). A
  /// collapse makes at most 12 of a kind: no allocation.
  template <class Key, class Value>
  struct Changes {
    std::array<std::pair<Key, Value>, 16> items;
    std::size_t n = 0;
    void add(Key k, Value v);
    Value find(Key k, Value otherwise) const;
  };
  HalfedgeHandle next(HalfedgeHandle x) const;
  HalfedgeHandle prev(HalfedgeHandle x) const;
  FaceHandle face(HalfedgeHandle x) const;
  HalfedgeHandle halfedge(VertexHandle v) const;
  HalfedgeHandle halfedge(FaceHandle f) const;
  VertexHandle to(HalfedgeHandle x) const;
  void set_next(HalfedgeHandle x, HalfedgeHandle y);
  void adjust_outgoing(VertexHandle v);
  void collapse_edge(HalfedgeHandle h);
  void collapse_loop(HalfedgeHandle h0);

  const Mesh& mesh_;
  VertexHandle removed_, kept_;  // the from-vertex, read as the to-vertex
  Changes<HalfedgeHandle, HalfedgeHandle> next_, prev_;
  Changes<HalfedgeHandle, FaceHandle> face_;
  Changes<VertexHandle, HalfedgeHandle> vertex_;
  Changes<FaceHandle, HalfedgeHandle> face_start_;
};

/// CollapsedRings(mesh, h).ring(p, ...).
void collapsed_ring(const Mesh& mesh, Mesh::HalfedgeHandle h, Mesh::VertexHandle p, const std::vector<Vec3>& points,
                    std::vector<int>& targets, std::vector<double>& betas);

/// Unit normal of triangle (a, b, c), or the zero vector when it has no area
/// (a degenerate triangle must not produce NaN: SPEC, "Common ground").
Vec3 triangle_normal(const Vec3& a, const Vec3& b, const Vec3& c);

/// True when some triangle has a non-zero area (the cross product of its
/// edge vectors is not the zero vector, the test loading makes). A mesh of
/// segments and points only has no surface: no curvature, projection or
/// window means anything on it; loading refuses such a file, and the metrics
/// refuse such a mesh.
bool has_area(const Surface& s);
bool has_area(const Mesh& mesh);

/// Throws msdm::Error starting with `what` when s.locality is neither empty
/// nor a permutation of s's vertices (a loop in that order would take some
/// vertex twice, from two threads, and another never).
void check_locality(const Surface& s, const std::string& what);

/// Throws msdm::Error naming `metric` and the mesh when the reference or the
/// test mesh has no face, or no face of non-zero area (has_area false), or a
/// locality check_locality refuses.
void check_metric_input(const char* metric, const Surface& reference, const Surface& test);

}  // namespace msdm
