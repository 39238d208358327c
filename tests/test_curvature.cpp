// Curvature (SPEC "Curvature") against analytic values.
#include "metric/curvature.h"
#include "support.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>

using namespace msdm;

// SPEC's estimator considers only edges that point away from the centre, so
// edges that straddle the foot of the perpendicular from the centre are left
// out: its error shrinks like edge length / radius. The analytic checks
// therefore use regions about 100 edges across, on jittered patches (regular
// grids make e . (p - o) exactly 0 on whole rows) that are large enough to
// hold the region, and evaluate a few vertices near the centre.

namespace {
Mesh sphere_patch(double R, double extent, double spacing) {
  return test::make_patch(
      [R](double u, double v) {
        const double rho = std::hypot(u, v), phi = std::atan2(v, u);
        return Mesh::Point(R * std::sin(rho / R) * std::cos(phi), R * std::sin(rho / R) * std::sin(phi),
                           R * std::cos(rho / R));
      },
      extent, spacing, 0.2, 11);
}
Mesh cylinder_patch(double R, double extent, double spacing) {
  return test::make_patch(
      [R](double u, double v) { return Mesh::Point(R * std::cos(u / R), R * std::sin(u / R), v); }, extent,
      spacing, 0.2, 12);
}
/// Vertices within `near` of vertex 0 (the patch centre).
std::vector<int> near_centre(const Surface& s, double near) {
  std::vector<int> out;
  for (std::size_t v = 0; v < s.vertex_count() && out.size() < 12; ++v)
    if ((s.points[v] - s.points[0]).norm() < near) out.push_back(int(v));
  return out;
}
}  // namespace

TEST_CASE("sphere: both principal curvatures within 2% of 1/R") {
  for (double R : {1.0, 37.5}) {
    const double r = 0.1 * R;
    const Surface s = Surface::from_mesh(sphere_patch(R, 1.6 * r, r / 100));
    FloodScratch scratch;
    for (int v : near_centre(s, 0.2 * r)) {
      const PrincipalCurvatures c = vertex_curvature(s, v, r, scratch);
      INFO("R=" << R << " vertex " << v << " kmax*R=" << c.kmax * R << " kmin*R=" << c.kmin * R);
      CHECK(c.kmax * R == doctest::Approx(1.0).epsilon(0.02));
      CHECK(c.kmin * R == doctest::Approx(1.0).epsilon(0.02));
    }
  }
}

TEST_CASE("sphere: the estimate converges as the tessellation is refined") {
  const double R = 1.0, r = 0.1;
  double previous = 1.0;
  FloodScratch scratch;
  for (double edges_across : {10.0, 25.0, 60.0}) {
    const Surface s = Surface::from_mesh(sphere_patch(R, 1.6 * r, r / edges_across));
    const double err = std::fabs(vertex_curvature(s, 0, r, scratch).kmax * R - 1.0);
    INFO(edges_across << " edges per radius: error " << err);
    CHECK(err < previous);
    previous = err;
  }
}

TEST_CASE("cylinder: kmax near 1/R, kmin near 0") {
  const double R = 2.0, r = 0.1 * R;
  const Surface s = Surface::from_mesh(cylinder_patch(R, 1.6 * r, r / 100));
  FloodScratch scratch;
  for (int v : near_centre(s, 0.2 * r)) {
    const PrincipalCurvatures c = vertex_curvature(s, v, r, scratch);
    INFO("vertex " << v << " kmax*R=" << c.kmax * R << " kmin*R=" << c.kmin * R);
    CHECK(c.kmax * R == doctest::Approx(1.0).epsilon(0.02));
    CHECK(std::fabs(c.kmin * R) < 0.02);
  }
}

TEST_CASE("scale-free field: k = (kmax + |kmin|) maxdim / 2") {
  const double R = 3.0, r = 0.1 * R;
  const Surface s = Surface::from_mesh(sphere_patch(R, 1.6 * r, r / 60));
  FloodScratch scratch;
  const PrincipalCurvatures c = vertex_curvature(s, 0, r, scratch);
  CHECK(curvature_scalar(c, 10.0) == doctest::Approx((c.kmax + std::fabs(c.kmin)) * 5.0));
  CHECK(curvature_scalar({0.5, -0.25}, 4.0) == doctest::Approx(1.5));
}

TEST_CASE("plane: zero curvature everywhere") {
  const Surface s = Surface::from_mesh(test::make_plane(3.0, 40));
  for (const auto& k : principal_curvatures(s, 0.2, 1)) {
    CHECK(k.kmax == 0.0);
    CHECK(k.kmin == 0.0);
  }
}

TEST_CASE("curvature is invariant to rigid motion and independent of the thread count") {
  Mesh m = test::add_noise(test::make_sphere(1.0, 3), 0.01, 7);
  const Surface a = Surface::from_mesh(m);
  const Eigen::Matrix3d rot = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  for (auto v : m.vertices()) {
    const auto& p = m.point(v);
    Vec3 q = rot * Vec3(p[0], p[1], p[2]) + Vec3(5, -3, 2);
    m.set_point(v, Mesh::Point(q.x(), q.y(), q.z()));
  }
  const Surface b = Surface::from_mesh(m);
  const auto ca = principal_curvatures(a, 0.2, 1);
  const auto cb = principal_curvatures(b, 0.2, 2);
  const auto ca2 = principal_curvatures(a, 0.2, 2);
  for (std::size_t v = 0; v < ca.size(); ++v) {
    CHECK(cb[v].kmax == doctest::Approx(ca[v].kmax).epsilon(1e-9));
    CHECK(std::fabs(cb[v].kmin - ca[v].kmin) < 1e-9 * (1 + std::fabs(ca[v].kmax)));
    CHECK(ca2[v].kmax == ca[v].kmax);  // bitwise: threads only split the vertices
  }
}

TEST_CASE("isolated vertices get curvature 0 and degenerate faces produce no NaN") {
  Mesh m = test::make_sphere(1.0, 2);
  m.add_vertex(Mesh::Point(5, 5, 5));  // isolated
  // a zero-area triangle: three collinear new vertices glued to nothing else
  auto a = m.add_vertex(Mesh::Point(2, 0, 0)), b = m.add_vertex(Mesh::Point(3, 0, 0)),
       c = m.add_vertex(Mesh::Point(4, 0, 0));
  m.add_face(a, b, c);
  const Surface s = Surface::from_mesh(m);
  const auto k = curvature_field(s, 0.3, s.maxdim(), 1);
  for (double v : k) CHECK(std::isfinite(v));
  CHECK(k[s.vertex_count() - 4] == 0.0);
}

TEST_CASE("Surface::from_mesh lays out each ring as append_ring gives it, in the locality order") {
  // A noisy sphere with a hole (boundary edges, beta 0), an isolated vertex,
  // and collapsed edges left in place (deleted elements, not collected).
  Mesh m = test::add_noise(test::make_sphere(1.0, 4), 0.01, 3);
  m.request_vertex_status();
  m.request_edge_status();
  m.request_face_status();
  for (int f = 0; f < 6; ++f) m.delete_face(Mesh::FaceHandle(f * 97), false);
  int collapsed = 0;
  for (int e = 0; e < int(m.n_edges()) && collapsed < 20; e += 53) {
    const auto h = m.halfedge_handle(Mesh::EdgeHandle(e), 0);
    if (m.status(Mesh::EdgeHandle(e)).deleted() || !m.is_collapse_ok(h)) continue;
    m.collapse(h);
    ++collapsed;
  }
  m.add_vertex(Mesh::Point(3, 3, 3));
  REQUIRE(collapsed == 20);
  const Surface s = Surface::from_mesh(m);
  REQUIRE(s.locality.size() == m.n_vertices());
  int next = 0, boundary = 0, empty = 0;
  std::vector<int> targets;
  std::vector<double> betas;
  for (int i : s.locality) {
    targets.clear();
    betas.clear();
    append_ring(m, Mesh::VertexHandle(i), s.points, targets, betas);
    CHECK(s.adj_begin[i] == next);  // the slots follow the locality order, with no gap
    REQUIRE(s.adj_end[i] - s.adj_begin[i] == int(targets.size()));
    for (std::size_t k = 0; k < targets.size(); ++k) {
      CHECK(s.adj_target[s.adj_begin[i] + k] == targets[k]);
      CHECK(s.adj_beta[s.adj_begin[i] + k] == betas[k]);  // bitwise: the same normals and formula
      boundary += betas[k] == 0.0;
    }
    empty += targets.empty();
    next = s.adj_end[i];
  }
  CHECK(next == int(s.adj_target.size()));
  CHECK(boundary >= 6);   // the holes' edges
  CHECK(empty >= 21);     // the collapsed vertices and the isolated one
}
