// Closest-point queries (metric/closest_point.h) against brute force.
#include "metric/closest_point.h"
#include "support.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

using msdm::ClosestPointIndex;
using msdm::SurfacePoint;
using msdm::Vec3;
using Triangles = std::vector<std::array<int, 3>>;

namespace {

// The SPEC's tie rule written out plainly: every triangle, the minimum, then
// the lowest face index within 1e-12 * dmin + 1e-14 * diagonal of it (the
// diagonal of the vertices the triangles use).
SurfacePoint brute_force(const std::vector<Vec3>& points, const Triangles& triangles, const Vec3& q) {
  Vec3 lo = points[triangles[0][0]], hi = lo;
  for (const auto& t : triangles)
    for (int k = 0; k < 3; ++k) {
      lo = lo.cwiseMin(points[t[k]]);
      hi = hi.cwiseMax(points[t[k]]);
    }
  const double abs_tol = 1e-14 * (hi - lo).norm();
  std::vector<double> d(triangles.size());
  std::vector<Vec3> p(triangles.size());
  double dmin = std::numeric_limits<double>::infinity();
  for (std::size_t f = 0; f < triangles.size(); ++f) {
    const auto& t = triangles[f];
    p[f] = msdm::closest_point_on_triangle(q, points[t[0]], points[t[1]], points[t[2]]);
    d[f] = (q - p[f]).norm();
    dmin = std::min(dmin, d[f]);
  }
  SurfacePoint out;
  for (std::size_t f = 0; f < triangles.size(); ++f)
    if (d[f] <= dmin + 1e-12 * dmin + abs_tol) {
      out.face = int(f);
      out.point = p[f];
      out.distance = d[f];
      break;
    }
  return out;
}

void compare_with_brute_force(const std::vector<Vec3>& points, const Triangles& triangles,
                              const std::vector<Vec3>& queries) {
  const ClosestPointIndex index(points, triangles);
  const auto found = msdm::closest_points(index, queries, 2);
  int face_mismatch = 0, distance_mismatch = 0;
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const SurfacePoint expected = brute_force(points, triangles, queries[i]);
    if (found[i].face != expected.face) ++face_mismatch;
    if (!(std::abs(found[i].distance - expected.distance) <= 1e-12 * std::max(1.0, expected.distance)))
      ++distance_mismatch;
    if (found[i].face == expected.face) CHECK((found[i].point - expected.point).norm() <= 1e-12);
  }
  CHECK(face_mismatch == 0);
  CHECK(distance_mismatch == 0);
}

std::vector<Vec3> random_points(std::size_t n, const Vec3& lo, const Vec3& hi, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> out(n);
  for (auto& p : out)
    for (int k = 0; k < 3; ++k) p[k] = lo[k] + (hi[k] - lo[k]) * u(rng);
  return out;
}

// Points on the surface (random barycentric points of random faces, vertices
// and edge midpoints) moved by up to `offset` in a random direction: the
// queries where ties and near-ties happen.
std::vector<Vec3> near_surface(const std::vector<Vec3>& points, const Triangles& triangles, std::size_t n,
                               double offset, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uniform_int_distribution<std::size_t> pick(0, triangles.size() - 1);
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& t = triangles[pick(rng)];
    Vec3 p;
    switch (i % 4) {
      case 0: p = points[t[0]]; break;
      case 1: p = 0.5 * (points[t[0]] + points[t[1]]); break;
      default: {
        double s = std::sqrt(u(rng)), r = u(rng);
        p = (1 - s) * points[t[0]] + s * (1 - r) * points[t[1]] + s * r * points[t[2]];
      }
    }
    if (i % 8 < 4) {  // half of them exactly on the surface
      Vec3 dir(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
      p += offset * u(rng) * dir;
    }
    out.push_back(p);
  }
  return out;
}

msdm::Surface surface_of(const msdm::Mesh& mesh) { return msdm::Surface::from_mesh(mesh); }

}  // namespace

TEST_CASE("closest_point_on_triangle: each Voronoi region") {
  const Vec3 a(0, 0, 0), b(2, 0, 0), c(0, 2, 0);
  auto cp = [&](const Vec3& p) { return msdm::closest_point_on_triangle(p, a, b, c); };
  CHECK((cp(Vec3(-1, -1, 3)) - a).norm() == 0.0);                     // vertex a
  CHECK((cp(Vec3(3, -1, -2)) - b).norm() == 0.0);                     // vertex b
  CHECK((cp(Vec3(-1, 3, 1)) - c).norm() == 0.0);                      // vertex c
  CHECK((cp(Vec3(1, -1, 1)) - Vec3(1, 0, 0)).norm() < 1e-15);         // edge ab
  CHECK((cp(Vec3(-1, 1, 1)) - Vec3(0, 1, 0)).norm() < 1e-15);         // edge ac
  CHECK((cp(Vec3(2, 2, 1)) - Vec3(1, 1, 0)).norm() < 1e-15);          // edge bc
  CHECK((cp(Vec3(0.5, 0.5, -4)) - Vec3(0.5, 0.5, 0)).norm() < 1e-15); // interior
  CHECK((cp(Vec3(0.5, 0.5, 0)) - Vec3(0.5, 0.5, 0)).norm() < 1e-15);  // on the face
}

TEST_CASE("closest_point_on_triangle: degenerate triangles give the closest point of the segments") {
  const Vec3 p(0.3, 1.0, 0.5);
  // Collinear: the triangle is the segment [(0,0,0), (2,0,0)].
  Vec3 q = msdm::closest_point_on_triangle(p, Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0));
  CHECK((q - Vec3(0.3, 0, 0)).norm() < 1e-15);
  q = msdm::closest_point_on_triangle(Vec3(3, 1, 0), Vec3(0, 0, 0), Vec3(2, 0, 0), Vec3(1, 0, 0));
  CHECK((q - Vec3(2, 0, 0)).norm() < 1e-15);
  // Two repeated vertices.
  q = msdm::closest_point_on_triangle(p, Vec3(0, 0, 0), Vec3(0, 0, 0), Vec3(0, 0, 4));
  CHECK((q - Vec3(0, 0, 0.5)).norm() < 1e-15);
  // A point.
  q = msdm::closest_point_on_triangle(p, Vec3(1, 1, 1), Vec3(1, 1, 1), Vec3(1, 1, 1));
  CHECK((q - Vec3(1, 1, 1)).norm() == 0.0);
  // Nearly collinear (area at rounding level): no NaN, a point of the segment.
  q = msdm::closest_point_on_triangle(p, Vec3(0, 0, 0), Vec3(1, 1e-17, 0), Vec3(2, 0, 0));
  CHECK(q.allFinite());
  CHECK((q - Vec3(0.3, 0, 0)).norm() < 1e-12);
}

TEST_CASE("ClosestPointIndex matches brute force on a noisy sphere") {
  const msdm::Surface s = surface_of(msdm::test::add_noise(msdm::test::make_sphere(1.0, 3), 0.01, 7));
  auto queries = random_points(400, Vec3::Constant(-1.5), Vec3::Constant(1.5), 1);
  auto close = near_surface(s.points, s.triangles, 800, 0.05, 2);
  queries.insert(queries.end(), close.begin(), close.end());
  queries.insert(queries.end(), s.points.begin(), s.points.begin() + 200);  // the vertices themselves
  compare_with_brute_force(s.points, s.triangles, queries);
}

TEST_CASE("ClosestPointIndex matches brute force far from the origin") {
  // Coordinates around 1e4 with a unit-size mesh: rounding of the coordinates
  // is larger than the distances' own rounding near the surface.
  msdm::Surface s = surface_of(msdm::test::add_noise(msdm::test::make_sphere(1.0, 3), 0.01, 8));
  for (Vec3& p : s.points) p += Vec3(1e4, -2e4, 3e4);
  auto queries = near_surface(s.points, s.triangles, 1000, 0.02, 9);
  queries.insert(queries.end(), s.points.begin(), s.points.begin() + 300);
  compare_with_brute_force(s.points, s.triangles, queries);
}

TEST_CASE("ClosestPointIndex matches brute force beyond the range of floats") {
  // The index keeps its boxes and spheres in floats rounded outwards; a
  // surface whose coordinates floats cannot hold (1e39) gets boxes that
  // reach to infinity and spheres of infinite radius: they prune less, and
  // the answers stay exact.
  msdm::Surface s = surface_of(msdm::test::add_noise(msdm::test::make_sphere(1.0, 2), 0.01, 21));
  for (Vec3& p : s.points) p = 1e39 * p + Vec3(3e39, 0.0, -2e39);
  auto queries = near_surface(s.points, s.triangles, 400, 2e37, 22);
  queries.insert(queries.end(), s.points.begin(), s.points.begin() + 100);
  compare_with_brute_force(s.points, s.triangles, queries);
}

TEST_CASE("a query that is not finite: no triangle for NaN, an infinite distance for infinity") {
  const msdm::Surface s = surface_of(msdm::test::make_sphere(1.0, 2));
  const ClosestPointIndex index(s);
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const SurfacePoint a = index.closest(Vec3(nan, 0.0, 0.0));
  CHECK(a.face == -1);
  CHECK(std::isnan(a.distance));
  const SurfacePoint b = index.closest(Vec3(inf, 0.0, 0.0));
  CHECK(b.distance == inf);
  CHECK(b.face == brute_force(s.points, s.triangles, Vec3(inf, 0.0, 0.0)).face);
  const SurfacePoint c = index.closest(Vec3(0.0, 0.5, 0.0));  // and the index still answers
  CHECK(c.face == brute_force(s.points, s.triangles, Vec3(0.0, 0.5, 0.0)).face);
}

TEST_CASE("ClosestPointIndex matches brute force on huge and tiny triangles mixed") {
  std::vector<Vec3> points;
  Triangles tris;
  auto add = [&](const Vec3& a, const Vec3& b, const Vec3& c) {
    const int i = int(points.size());
    points.insert(points.end(), {a, b, c});
    tris.push_back({i, i + 1, i + 2});
  };
  // Two huge triangles (size 1000) forming a square under a field of tiny ones.
  add(Vec3(-500, -500, 0), Vec3(500, -500, 0), Vec3(500, 500, 0));
  add(Vec3(-500, -500, 0), Vec3(500, 500, 0), Vec3(-500, 500, 0));
  // A tiny sphere (radius 0.01) and a tiny grid slightly above the plane,
  // with a medium slanted triangle and a huge sliver crossing the region.
  const msdm::Surface tiny = surface_of(msdm::test::make_sphere(0.01, 2));
  for (const auto& t : tiny.triangles)
    add(tiny.points[t[0]] + Vec3(0.2, 0.1, 0.02), tiny.points[t[1]] + Vec3(0.2, 0.1, 0.02),
        tiny.points[t[2]] + Vec3(0.2, 0.1, 0.02));
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j) {
      const double h = 1e-3;
      const Vec3 o(i * h, j * h, 0.001 + 1e-4 * std::sin(i + j));
      add(o, o + Vec3(h, 0, 0), o + Vec3(h, h, 0));
      add(o, o + Vec3(h, h, 0), o + Vec3(0, h, 0));
    }
  add(Vec3(-1, -1, 0.5), Vec3(1, -1, 0.6), Vec3(0, 1, 0.3));
  add(Vec3(-300, 0.05, 0.01), Vec3(300, 0.05, 0.01), Vec3(0, 0.0500001, 0.01));
  auto queries = random_points(500, Vec3(-0.1, -0.1, -0.1), Vec3(0.4, 0.4, 0.3), 3);
  auto wide = random_points(200, Vec3(-600, -600, -50), Vec3(600, 600, 50), 4);
  auto close = near_surface(points, tris, 600, 1e-3, 5);
  queries.insert(queries.end(), wide.begin(), wide.end());
  queries.insert(queries.end(), close.begin(), close.end());
  compare_with_brute_force(points, tris, queries);
}

TEST_CASE("ClosestPointIndex matches brute force on a random triangle soup with degenerate triangles") {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> points;
  Triangles tris;
  for (int f = 0; f < 1500; ++f) {
    const Vec3 centre(u(rng), u(rng), u(rng));
    const double size = std::pow(10.0, -4.0 + 4.0 * u(rng));  // 1e-4 .. 1
    Vec3 v[3];
    for (auto& x : v) x = centre + size * Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
    switch (f % 10) {
      case 0: v[2] = v[0] + 0.37 * (v[1] - v[0]); break;  // collinear
      case 1: v[1] = v[0]; break;                         // repeated vertex
      case 2: v[1] = v[2] = v[0]; break;                  // a point
      default: break;
    }
    const int i = int(points.size());
    points.insert(points.end(), {v[0], v[1], v[2]});
    tris.push_back({i, i + 1, i + 2});
  }
  // Shared vertices too: a few triangles reuse earlier vertices.
  for (int f = 0; f < 300; ++f) {
    std::uniform_int_distribution<int> pick(0, int(points.size()) - 1);
    tris.push_back({pick(rng), pick(rng), pick(rng)});
  }
  // Exact duplicates (same vertices, other order): exact ties, lowest index wins.
  for (int f = 0; f < 200; f += 2) tris.push_back({tris[f][2], tris[f][0], tris[f][1]});
  auto queries = random_points(600, Vec3::Constant(-0.2), Vec3::Constant(1.2), 12);
  auto close = near_surface(points, tris, 600, 1e-3, 13);
  queries.insert(queries.end(), close.begin(), close.end());
  compare_with_brute_force(points, tris, queries);
}

TEST_CASE("ClosestPointIndex: the nearest vertex need not belong to the nearest triangle") {
  // Face 0 is small, and its vertex (1.2, 0, 1.5) is the vertex nearest to q
  // (distance 1.30). Face 1 is large, with vertices ~14 away, but its
  // interior lies right under q (distance 1).
  const std::vector<Vec3> points = {Vec3(1.2, 0, 1.5), Vec3(5, 0, 5),  Vec3(5, 1, 5),
                                    Vec3(-10, -10, 0), Vec3(10, -10, 0), Vec3(0, 10, 0)};
  const Triangles tris = {{0, 1, 2}, {3, 4, 5}};
  const ClosestPointIndex index(points, tris);
  const Vec3 q(0, 0, 1);
  const SurfacePoint hit = index.closest(q);
  CHECK(hit.face == 1);
  CHECK(hit.distance == doctest::Approx(1.0).epsilon(1e-15));
  CHECK((hit.point - Vec3(0, 0, 0)).norm() < 1e-15);
  double nearest_vertex = std::numeric_limits<double>::infinity();
  int which = -1;
  for (int v = 0; v < 6; ++v)
    if ((points[v] - q).norm() < nearest_vertex) nearest_vertex = (points[v] - q).norm(), which = v;
  CHECK(which == 0);  // the construction does what it claims
}

TEST_CASE("ClosestPointIndex tie rule: a point outside a convex mesh nearest to a shared vertex or edge") {
  // The icosahedron: by symmetry the outward radial direction at a vertex lies
  // inside its normal cone, so a point on that ray is equally close to all
  // five incident faces; the lowest incident face index must win.
  const msdm::Surface s = surface_of(msdm::test::make_sphere(1.0, 0));
  const ClosestPointIndex index(s);
  for (int v = 0; v < int(s.points.size()); ++v) {
    int lowest = std::numeric_limits<int>::max(), incident = 0;
    for (int f = 0; f < int(s.triangles.size()); ++f)
      for (int k = 0; k < 3; ++k)
        if (s.triangles[f][k] == v) lowest = std::min(lowest, f), ++incident;
    REQUIRE(incident == 5);
    for (double scale : {1.0, 1.001, 2.0, 50.0}) {
      const SurfacePoint hit = index.closest(scale * s.points[v]);
      CHECK(hit.face == lowest);
      CHECK(hit.distance == doctest::Approx((scale - 1.0) * s.points[v].norm()).epsilon(1e-12));
    }
  }
  // Edge midpoints pushed outwards: two faces tied, the lower index wins.
  for (int f = 0; f < int(s.triangles.size()); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = s.triangles[f][k], b = s.triangles[f][(k + 1) % 3];
      int lowest = std::numeric_limits<int>::max();
      for (int g = 0; g < int(s.triangles.size()); ++g) {
        int shared = 0;
        for (int m = 0; m < 3; ++m) shared += (s.triangles[g][m] == a) + (s.triangles[g][m] == b);
        if (shared == 2) lowest = std::min(lowest, g);
      }
      const Vec3 mid = 0.5 * (s.points[a] + s.points[b]);
      CHECK(index.closest(1.5 * mid).face == lowest);
    }
}

TEST_CASE("ClosestPointIndex: isolated vertices are ignored, bad input is refused") {
  msdm::Surface s = surface_of(msdm::test::make_sphere(1.0, 2));
  std::vector<Vec3> points = s.points;
  points.push_back(Vec3(0.1, 0.2, 0.3));  // inside the sphere, used by no triangle
  points.push_back(Vec3(0.9, 0.0, 0.0));
  auto queries = random_points(300, Vec3::Constant(-1.2), Vec3::Constant(1.2), 21);
  queries.push_back(Vec3(0.1, 0.2, 0.3));
  queries.push_back(Vec3(0.9, 0.0, 0.0));
  compare_with_brute_force(points, s.triangles, queries);

  CHECK_THROWS_AS(ClosestPointIndex(points, Triangles{}), msdm::Error);
  CHECK_THROWS_AS(ClosestPointIndex(points, Triangles{{0, 1, int(points.size())}}), msdm::Error);
}

TEST_CASE("closest_points does not depend on the thread count, of the queries or of the index's build") {
  const msdm::Surface s = surface_of(msdm::test::add_noise(msdm::test::make_sphere(1.0, 4), 0.003, 3));
  const ClosestPointIndex index(s, 1);
  auto queries = near_surface(s.points, s.triangles, 20000, 0.02, 31);
  const auto one = msdm::closest_points(index, queries, 1);
  for (int threads : {2, 3, 0}) {
    const ClosestPointIndex built_so(s, threads);
    for (const ClosestPointIndex* searched : {&index, &built_so}) {
      const auto other = msdm::closest_points(*searched, queries, threads);
      int differ = 0;
      for (std::size_t i = 0; i < queries.size(); ++i)
        differ += !(one[i].face == other[i].face && one[i].distance == other[i].distance &&
                    one[i].point == other[i].point);
      CHECK(differ == 0);
    }
  }
}

TEST_CASE("closest points on a 100k-face surface: a few exact triangle tests per query, answers as brute force") {
  // Cylinder of 400 x 125 quads: 50400 vertices, 100000 faces; queries are the
  // vertices of a finer noisy cylinder plus random points near the surface.
  const msdm::Surface s = surface_of(msdm::test::add_noise(msdm::test::make_cylinder(1.0, 3.0, 400, 125), 1e-3, 5));
  const msdm::Surface other = surface_of(msdm::test::add_noise(msdm::test::make_cylinder(1.0, 3.0, 500, 100), 2e-3, 6));
  std::vector<Vec3> queries = other.points;
  auto extra = near_surface(s.points, s.triangles, 100000 - queries.size(), 0.01, 7);
  queries.insert(queries.end(), extra.begin(), extra.end());
  const ClosestPointIndex index(s);
  // The work, counted (deterministic; the time is bench/'s): a fall back to
  // brute force would test 100000 triangles a query.
  const std::uint64_t before = msdm::detail::closest_point_tests();
  std::vector<SurfacePoint> found;
  for (const Vec3& q : queries) found.push_back(index.closest(q));
  const double per_query = double(msdm::detail::closest_point_tests() - before) / double(queries.size());
  MESSAGE("exact triangle tests per query: " << per_query);
  CHECK(per_query < 30.0);
  const auto parallel = msdm::closest_points(index, queries, 2);  // the same on 2 threads
  std::size_t differ = 0;
  for (std::size_t i = 0; i < queries.size(); ++i)
    differ += parallel[i].face != found[i].face || parallel[i].distance != found[i].distance;
  CHECK(differ == 0);
  // Spot-check against brute force.
  for (std::size_t i = 0; i < queries.size(); i += 5003) {
    const SurfacePoint expected = brute_force(s.points, s.triangles, queries[i]);
    CHECK(found[i].face == expected.face);
    CHECK(found[i].distance == expected.distance);
  }
}

TEST_CASE("thousands of point triangles stacked at one point: exact, and a query there tests a few of them") {
  // Junk of a broken exporter: 5,000 triangles whose corners all sit at one
  // point (their own vertices), beside a sphere. Every one of them is at the
  // same distance from any query; the first wins (lowest face index). Before
  // they were left out of the index, a query near them tested all 5,000.
  const msdm::Surface sphere = surface_of(msdm::test::add_noise(msdm::test::make_sphere(1.0, 3), 1e-3, 8));
  std::vector<Vec3> points = sphere.points;
  Triangles tris = sphere.triangles;
  const Vec3 junk(0.2, -0.1, 0.05);
  for (int k = 0; k < 5000; ++k) {
    const int i = int(points.size());
    points.insert(points.end(), {junk, junk, junk});
    tris.push_back({i, i + 1, i + 2});
    if (k == 2500) tris.push_back({0, 1, 2});  // a real triangle between them
  }
  std::vector<Vec3> queries = random_points(300, Vec3::Constant(-1.2), Vec3::Constant(1.2), 9);
  for (int k = 0; k < 100; ++k) queries.push_back(junk + 1e-3 * Vec3(k % 3, k % 5, k % 7));
  queries.push_back(junk);
  compare_with_brute_force(points, tris, queries);
  const ClosestPointIndex index(points, tris);
  const std::uint64_t before = msdm::detail::closest_point_tests();
  const SurfacePoint at = index.closest(junk);
  CHECK(msdm::detail::closest_point_tests() - before < 100);
  CHECK(at.face == int(sphere.triangles.size()));  // the first of the stack
  CHECK(at.distance == 0.0);
}

TEST_CASE("queries far above a flat surface: exact, and the work per query stays bounded") {
  // A mesh flattened onto a plane and compared from afar: seen from a query
  // 4 sizes above, the bounding spheres of a whole disc of triangles reach
  // within the best distance, and a search by spheres alone tested thousands
  // per query (4,608 for bimba flattened). The index's boxes of a flat
  // surface have no thickness: the same answers, a few dozen tests.
  const msdm::Surface plane = surface_of(msdm::test::make_plane(1.0, 60));  // 7,200 triangles on z = 0
  std::vector<Vec3> queries = random_points(200, Vec3(-0.6, -0.6, 3.5), Vec3(0.6, 0.6, 4.5), 11);
  for (int k = 0; k < 20; ++k) queries.push_back(plane.points[std::size_t(k * 97) % plane.points.size()] + Vec3(0, 0, 4));
  compare_with_brute_force(plane.points, plane.triangles, queries);  // ties above vertices and edges included
  const ClosestPointIndex index(plane.points, plane.triangles);
  std::uint64_t most = 0;
  for (const Vec3& q : queries) {
    const std::uint64_t before = msdm::detail::closest_point_tests();
    index.closest(q);
    most = std::max(most, msdm::detail::closest_point_tests() - before);
  }
  CHECK(most < 100);
  MESSAGE("most exact tests for one query 4 sizes above the plane: ", most);
}

TEST_CASE("thousands of segment triangles stacked along a few segments: exact, and a query there tests a few") {
  // What a mesh quantized to 2 bits is made of: faces collapsed onto the
  // segments between a few lattice positions, thousands on each, with their
  // corners in a few orders. A copy of an earlier flat triangle (the same
  // corners in the same order) is left out of the index; before, a query
  // near the segments tested every copy.
  const msdm::Surface sphere = surface_of(msdm::test::add_noise(msdm::test::make_sphere(1.0, 3), 1e-3, 8));
  std::vector<Vec3> points = sphere.points;
  Triangles tris = sphere.triangles;
  const Vec3 p(0.2, -0.1, 0.05), q(0.45, 0.1, -0.05), r(0.2, 0.3, 0.05);
  const std::array<std::array<Vec3, 3>, 5> shapes = {{{p, p, q}, {p, q, q}, {q, p, p}, {p, q, p}, {q, r, r}}};
  for (int k = 0; k < 6000; ++k) {
    const int i = int(points.size());
    const std::array<Vec3, 3>& s3 = shapes[std::size_t(k % 5)];
    points.insert(points.end(), {s3[0], s3[1], s3[2]});
    tris.push_back({i, i + 1, i + 2});
    if (k == 3000) {  // a real triangle (not flat) among them, twice: both stay
      points.insert(points.end(), {r, r + Vec3(0.1, 0.0, 0.0), r + Vec3(0.0, 0.1, 0.02)});
      tris.push_back({i + 3, i + 4, i + 5});
      tris.push_back({i + 3, i + 4, i + 5});
    }
  }
  std::vector<Vec3> queries = random_points(300, Vec3::Constant(-1.2), Vec3::Constant(1.2), 10);
  for (int k = 0; k < 200; ++k) queries.push_back(p + (q - p) * (k / 199.0) + 1e-3 * Vec3(k % 3, k % 5, k % 7));
  queries.push_back(p);
  queries.push_back(0.5 * (p + q));
  compare_with_brute_force(points, tris, queries);
  const ClosestPointIndex index(points, tris);
  const std::uint64_t before = msdm::detail::closest_point_tests();
  const SurfacePoint at = index.closest(0.5 * (p + q) + Vec3(0.0, 0.0, 1e-4));
  // 1,200 copies of each shape: a query near p-q tested 4,800 of them before.
  CHECK(msdm::detail::closest_point_tests() - before < 300);
  CHECK(at.face == int(sphere.triangles.size()));  // the first (p, p, q) of the stack
}

TEST_CASE("a mesh with a third of its vertices moved onto one point: exact, and a few tests per query") {
  // Vertices a broken writer left at one point (two points here): their
  // faces become long spikes from there to the rest of the mesh, thousands
  // of them overlapping everywhere. Their spheres and boxes are mostly empty,
  // so a query near the original surface tested hundreds of them (550 per
  // query here); past the sphere search's budget the queries go to the
  // fallback trees, where the triangles sharing a corner position with
  // hundreds of others are bounded by their cones from it (31 per query).
  const msdm::Surface sphere = surface_of(msdm::test::add_noise(msdm::test::make_sphere(1.0, 4), 1e-3, 12));
  std::vector<Vec3> points = sphere.points;
  const Vec3 p1 = sphere.points[7], p2 = sphere.points[900] * 0.5;  // one on the surface, one inside
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (Vec3& x : points) {
    const double r = u(rng);
    if (r < 0.25) x = p1;
    else if (r < 0.33) x = p2;
  }
  // Queries: points of the original sphere (where the Hausdorff samples of
  // the original fall), random points, and points at and around p1 and p2
  // (where every spike of a fan is at the same distance: the tie rule).
  std::vector<Vec3> queries = near_surface(sphere.points, sphere.triangles, 1200, 0.01, 14);
  const std::vector<Vec3> box = random_points(200, Vec3::Constant(-1.3), Vec3::Constant(1.3), 15);
  queries.insert(queries.end(), box.begin(), box.end());
  const std::vector<Vec3> far = random_points(100, Vec3::Constant(-5.0), Vec3::Constant(5.0), 16);  // behind the apexes too
  queries.insert(queries.end(), far.begin(), far.end());
  for (const Vec3& c : {p1, p2}) {
    queries.push_back(c);
    for (int k = 0; k < 50; ++k) queries.push_back(c + 1e-3 * Vec3(k % 3 - 1.0, k % 5 - 2.0, k % 7 - 3.0));
  }
  compare_with_brute_force(points, sphere.triangles, queries);
  const ClosestPointIndex index(points, sphere.triangles);
  const std::uint64_t before = msdm::detail::closest_point_tests();
  for (std::size_t i = 0; i < 1200; ++i) index.closest(queries[i]);
  const double per_query = double(msdm::detail::closest_point_tests() - before) / 1200.0;
  MESSAGE("exact triangle tests per query near the original surface: " << per_query);
  CHECK(per_query < 60.0);
  // At the apex every triangle of its fan is at distance 0: the first wins.
  const SurfacePoint at = index.closest(p1);
  CHECK(at.distance == 0.0);
  CHECK(at.face == brute_force(points, sphere.triangles, p1).face);
}

TEST_CASE("a corner position shared by hundreds of wide triangles only: exact, no empty fan") {
  // Hundreds of triangles with a right angle at one position (a coarse
  // lattice makes such corners) are all too wide for a cone from there, so
  // that position's fan has no member. A bundle of a thousand spikes from
  // another point, whose boxes and spheres all hold a query among them,
  // makes the index build its fallback trees, fans included.
  const msdm::Surface plane = surface_of(msdm::test::make_plane(1.0, 60));  // 7,200 triangles on z = 0
  std::vector<Vec3> points = plane.points;
  Triangles tris = plane.triangles;
  const Vec3 p(0.1, 0.1, -1.0);
  for (int k = 0; k < 300; ++k) {
    const int i = int(points.size());
    const double s = 0.001 * (k + 1);
    points.insert(points.end(), {p, p + Vec3(s, 0.0, 0.0), p + Vec3(0.0, s, 0.0)});
    tris.push_back({i, i + 1, i + 2});
  }
  const Vec3 apex(-0.3, 0.2, -2.0), target(0.3, -0.2, -0.2);
  for (int k = 0; k < 1000; ++k) {
    const int i = int(points.size());
    const double t = 0.00628 * k;
    const Vec3 b = target + 0.05 * Vec3(std::cos(t), std::sin(t), 0.0);
    points.insert(points.end(), {apex, b, b + Vec3(1e-3, 0.0, 1e-3)});
    tris.push_back({i, i + 1, i + 2});
  }
  std::vector<Vec3> queries = random_points(200, Vec3(-0.6, -0.6, 3.5), Vec3(0.6, 0.6, 4.5), 17);
  const std::vector<Vec3> below = random_points(100, Vec3(-0.2, -0.2, -1.5), Vec3(0.4, 0.4, -0.5), 18);
  queries.insert(queries.end(), below.begin(), below.end());
  queries.push_back(p);
  const Vec3 among = 0.5 * (apex + target) + Vec3(0.0, 0.0, 0.01);  // inside the bundle
  for (int k = 0; k < 50; ++k) queries.push_back(among + 0.01 * Vec3(k % 3 - 1.0, k % 5 - 2.0, k % 7 - 3.0));
  compare_with_brute_force(points, tris, queries);
  // A query among the spikes runs past the tree search's budget (512 exact
  // tests) into the fallback: counted, so that this test keeps building it.
  const ClosestPointIndex index(points, tris);
  const std::uint64_t before = msdm::detail::closest_point_tests();
  const SurfacePoint at = index.closest(among);
  CHECK(msdm::detail::closest_point_tests() - before > 512);
  CHECK(at.face == brute_force(points, tris, among).face);
}
