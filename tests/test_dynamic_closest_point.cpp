// DynamicClosestPoint and QueryGrid (metric/dynamic_closest_point.h) against
// brute force and against ClosestPointIndex, before and after random edits.
#include "metric/dynamic_closest_point.h"
#include "metric/positions.h"
#include "support.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <set>

using msdm::ClosestPointIndex;
using msdm::ClosestPointTolerance;
using msdm::DynamicClosestPoint;
using msdm::QueryGrid;
using msdm::SurfacePoint;
using msdm::Vec3;
using Triangles = std::vector<std::array<int, 3>>;

namespace {

// A triangle soup under edit, as the engine holds it.
struct Soup {
  std::vector<Vec3> points;
  Triangles triangles;
  std::vector<char> alive;
};

Soup soup_of(const msdm::Mesh& mesh) {
  const msdm::Surface s = msdm::Surface::from_mesh(mesh);
  return {s.points, s.triangles, std::vector<char>(s.triangles.size(), 1)};
}

// The SPEC tie rule written out plainly over the live faces: every triangle,
// the minimum, then the lowest face index within 1e-12 * dmin + abs_tol.
SurfacePoint brute_force(const Soup& s, double abs_tol, const Vec3& q) {
  double dmin = std::numeric_limits<double>::infinity();
  std::vector<double> d(s.triangles.size(), std::numeric_limits<double>::quiet_NaN());
  std::vector<Vec3> p(s.triangles.size());
  for (std::size_t f = 0; f < s.triangles.size(); ++f) {
    if (!s.alive[f]) continue;
    const auto& t = s.triangles[f];
    p[f] = msdm::closest_point_on_triangle(q, s.points[t[0]], s.points[t[1]], s.points[t[2]]);
    d[f] = (q - p[f]).norm();
    dmin = std::min(dmin, d[f]);
  }
  SurfacePoint out;
  for (std::size_t f = 0; f < s.triangles.size(); ++f)
    if (s.alive[f] && d[f] <= dmin + 1e-12 * dmin + abs_tol) {
      out.face = int(f);
      out.point = p[f];
      out.distance = d[f];
      break;
    }
  return out;
}

bool same(const SurfacePoint& a, const SurfacePoint& b) {
  return a.face == b.face && a.point == b.point && a.distance == b.distance;
}

// Compares the dynamic index with brute force and with a ClosestPointIndex
// over the live faces (same tolerances), bit for bit. Returns the mismatches.
int compare_all(const DynamicClosestPoint& index, const Soup& s, const std::vector<Vec3>& queries,
                const ClosestPointTolerance& tol) {
  Triangles compact;
  std::vector<int> original;
  for (std::size_t f = 0; f < s.triangles.size(); ++f)
    if (s.alive[f]) compact.push_back(s.triangles[f]), original.push_back(int(f));
  const ClosestPointIndex reference(s.points, compact, tol);
  int bad_brute = 0, bad_static = 0;
  for (const Vec3& q : queries) {
    const SurfacePoint got = index.closest(q);
    const SurfacePoint brute = brute_force(s, tol.absolute_tolerance, q);
    SurfacePoint fixed = reference.closest(q);
    fixed.face = fixed.face >= 0 ? original[fixed.face] : -1;
    bad_brute += !same(got, brute);
    bad_static += !same(got, fixed);
  }
  CHECK(bad_brute == 0);
  CHECK(bad_static == 0);
  return bad_brute + bad_static;
}

std::vector<Vec3> random_points(std::size_t n, const Vec3& lo, const Vec3& hi, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> out(n);
  for (auto& p : out)
    for (int k = 0; k < 3; ++k) p[k] = lo[k] + (hi[k] - lo[k]) * u(rng);
  return out;
}

// Queries where ties happen: vertices, edge midpoints and barycentric points
// of live faces, half of them exactly on the surface, the others pushed off by
// up to `offset`; plus random points of the (grown) bounding box and a few far
// outside.
std::vector<Vec3> make_queries(const Soup& s, std::size_t n, double offset, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<int> live;
  Vec3 lo = Vec3::Constant(1e300), hi = -lo;
  for (std::size_t f = 0; f < s.triangles.size(); ++f)
    if (s.alive[f]) {
      live.push_back(int(f));
      for (int k = 0; k < 3; ++k) lo = lo.cwiseMin(s.points[s.triangles[f][k]]), hi = hi.cwiseMax(s.points[s.triangles[f][k]]);
    }
  std::uniform_int_distribution<std::size_t> pick(0, live.size() - 1);
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& t = s.triangles[live[pick(rng)]];
    Vec3 p;
    switch (i % 4) {
      case 0: p = s.points[t[0]]; break;
      case 1: p = 0.5 * (s.points[t[0]] + s.points[t[1]]); break;
      default: {
        const double a = std::sqrt(u(rng)), b = u(rng);
        p = (1 - a) * s.points[t[0]] + a * (1 - b) * s.points[t[1]] + a * b * s.points[t[2]];
      }
    }
    if (i % 8 >= 4) p += offset * u(rng) * Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
    out.push_back(p);
  }
  const Vec3 mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo) + Vec3::Constant(1e-3);
  const auto box = random_points(n / 4, mid - 1.2 * half, mid + 1.2 * half, rng);
  out.insert(out.end(), box.begin(), box.end());
  const double size = (hi - lo).norm();
  for (double scale : {3.0, 30.0, 1e4}) {
    const auto far = random_points(8, mid - Vec3::Constant(scale * size), mid + Vec3::Constant(scale * size), rng);
    out.insert(out.end(), far.begin(), far.end());
  }
  return out;
}

// Live faces using vertex v.
std::vector<int> faces_of(const Soup& s, int v) {
  std::vector<int> out;
  for (std::size_t f = 0; f < s.triangles.size(); ++f)
    if (s.alive[f] && (s.triangles[f][0] == v || s.triangles[f][1] == v || s.triangles[f][2] == v))
      out.push_back(int(f));
  return out;
}

// The box of faces' current geometry, grown into [lo, hi].
void grow_box(const Soup& s, const std::vector<int>& faces, Vec3& lo, Vec3& hi) {
  for (int f : faces)
    for (int k = 0; k < 3; ++k) lo = lo.cwiseMin(s.points[s.triangles[f][k]]), hi = hi.cwiseMax(s.points[s.triangles[f][k]]);
}

// One random edit applied to the soup and the index; [lo, hi] receives the box
// of the old and new geometry of the changed faces.
void random_edit(Soup& s, DynamicClosestPoint& index, double step, std::mt19937_64& rng, Vec3& lo, Vec3& hi) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  hi = -lo;
  std::vector<int> live;
  for (std::size_t f = 0; f < s.triangles.size(); ++f)
    if (s.alive[f]) live.push_back(int(f));
  const int f0 = live[std::size_t(u(rng) * live.size()) % live.size()];
  const int kind = live.size() <= 8 ? 0 : int(u(rng) * 5);  // keep a few faces
  if (kind <= 1) {  // move a vertex: remove its faces, move it, insert them
    const int v = s.triangles[f0][int(u(rng) * 3) % 3];
    const auto faces = faces_of(s, v);
    grow_box(s, faces, lo, hi);
    for (int f : faces) index.remove_face(f);
    s.points[v] += step * Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
    for (int f : faces) index.insert_face(f);
    grow_box(s, faces, lo, hi);
  } else if (kind <= 3) {  // collapse halfedge v0 -> v1 to the midpoint
    const int v0 = s.triangles[f0][0], v1 = s.triangles[f0][1];
    auto faces = faces_of(s, v0);
    const auto f1 = faces_of(s, v1);
    faces.insert(faces.end(), f1.begin(), f1.end());
    std::sort(faces.begin(), faces.end());
    faces.erase(std::unique(faces.begin(), faces.end()), faces.end());
    grow_box(s, faces, lo, hi);
    for (int f : faces) index.remove_face(f);
    s.points[v1] = 0.5 * (s.points[v0] + s.points[v1]);
    std::vector<int> survivors;
    for (int f : faces) {
      auto& t = s.triangles[f];
      const bool has0 = t[0] == v0 || t[1] == v0 || t[2] == v0;
      const bool has1 = t[0] == v1 || t[1] == v1 || t[2] == v1;
      if (has0 && has1) {
        s.alive[f] = 0;  // the (up to two) faces of the collapsed edge
        continue;
      }
      for (int& v : t)
        if (v == v0) v = v1;
      survivors.push_back(f);
    }
    for (int f : survivors) index.insert_face(f);
    grow_box(s, survivors, lo, hi);
  } else {  // delete a face, or bring back / append one
    if (u(rng) < 0.5) {
      grow_box(s, {f0}, lo, hi);
      index.remove_face(f0);
      s.alive[f0] = 0;
    } else {
      // A new point near the face and a new face on it (both arrays grow).
      const auto t = s.triangles[f0];
      const Vec3 centre = (s.points[t[0]] + s.points[t[1]] + s.points[t[2]]) / 3.0;
      s.points.push_back(centre + step * Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5));
      s.triangles.push_back({t[2], t[1], int(s.points.size()) - 1});
      s.alive.push_back(1);
      const int f = int(s.triangles.size()) - 1;
      index.insert_face(f);
      grow_box(s, {f}, lo, hi);
    }
  }
}

// Random edits, comparing after each batch.
void edit_and_compare(Soup s, double step, unsigned seed, int batches, int edits_per_batch) {
  std::mt19937_64 rng(seed);
  const ClosestPointTolerance tol = msdm::closest_point_tolerance(s.points, s.triangles, s.alive);
  DynamicClosestPoint index(s.points, s.triangles, s.alive, tol.absolute_tolerance, tol.slack);
  compare_all(index, s, make_queries(s, 600, step, rng), tol);
  Vec3 lo, hi;
  for (int b = 0; b < batches; ++b) {
    for (int e = 0; e < edits_per_batch; ++e) random_edit(s, index, step, rng, lo, hi);
    int live = 0;
    for (char a : s.alive) live += a;
    REQUIRE(index.face_count() == live);
    compare_all(index, s, make_queries(s, 400, step, rng), tol);
  }
}

// A sphere with every fourth vertex moved onto vertex 0 (a writer's pile):
// their faces are spikes from that point to the rest of the surface.
Soup piled_sphere(int level) { return soup_of(msdm::test::pile_vertices(msdm::test::make_sphere(1.0, level), 4)); }

int wide_faces(const DynamicClosestPoint& index, const Soup& s) {
  int n = 0;
  std::array<Vec3, 3> corners;
  for (std::size_t f = 0; f < s.triangles.size(); ++f)
    if (s.alive[f] && index.wide_corners(int(f), corners)) {
      ++n;
      for (int k = 0; k < 3; ++k) CHECK(corners[k] == s.points[s.triangles[f][k]]);
    }
  return n;
}

}  // namespace

TEST_CASE("DynamicClosestPoint matches brute force and ClosestPointIndex on static surfaces") {
  std::mt19937_64 rng(1);
  SUBCASE("noisy sphere") {
    Soup s = soup_of(msdm::test::add_noise(msdm::test::make_sphere(1.0, 4), 0.004, 2));
    const auto tol = msdm::closest_point_tolerance(s.points, s.triangles);
    DynamicClosestPoint index(s.points, s.triangles, {}, tol.absolute_tolerance, tol.slack);
    CHECK(index.face_count() == int(s.triangles.size()));
    compare_all(index, s, make_queries(s, 3000, 0.02, rng), tol);
  }
  SUBCASE("jittered patch far from the origin") {
    const Vec3 shift(1e5, -2e5, 3e5);
    Soup s = soup_of(msdm::test::make_patch(
        [&](double u, double v) {
          return msdm::Mesh::Point(shift[0] + u, shift[1] + v, shift[2] + 0.3 * std::sin(3 * u) * std::cos(2 * v));
        },
        1.0, 0.05, 0.3, 4));
    const auto tol = msdm::closest_point_tolerance(s.points, s.triangles);
    DynamicClosestPoint index(s.points, s.triangles, {}, tol.absolute_tolerance, tol.slack);
    compare_all(index, s, make_queries(s, 2000, 0.05, rng), tol);
  }
  SUBCASE("regular grid: queries exactly on shared edges and vertices") {
    Soup s = soup_of(msdm::test::make_plane(2.0, 24));
    const auto tol = msdm::closest_point_tolerance(s.points, s.triangles);
    DynamicClosestPoint index(s.points, s.triangles, {}, tol.absolute_tolerance, tol.slack);
    std::vector<Vec3> queries = make_queries(s, 2000, 0.1, rng);
    for (const Vec3& p : s.points) queries.push_back(p + Vec3(0, 0, 0.25));  // above a vertex: 6 faces tie
    compare_all(index, s, queries, tol);
  }
  SUBCASE("coplanar duplicates: every face twice, the copy reversed") {
    Soup s = soup_of(msdm::test::add_noise(msdm::test::make_sphere(1.0, 3), 0.01, 9));
    const std::size_t nf = s.triangles.size();
    for (std::size_t f = 0; f < nf; ++f) s.triangles.push_back({s.triangles[f][2], s.triangles[f][1], s.triangles[f][0]});
    s.alive.assign(s.triangles.size(), 1);
    const auto tol = msdm::closest_point_tolerance(s.points, s.triangles);
    DynamicClosestPoint index(s.points, s.triangles, {}, tol.absolute_tolerance, tol.slack);
    const auto queries = make_queries(s, 2000, 0.05, rng);
    compare_all(index, s, queries, tol);
    int copies = 0;
    for (const Vec3& q : queries) copies += index.closest(q).face >= int(nf);
    CHECK(copies == 0);  // a copy ties with its original, whose index is lower
  }
  SUBCASE("huge and tiny triangles, degenerate triangles, a subset alive") {
    Soup s = soup_of(msdm::test::make_sphere(1.0, 3));
    const int nv = int(s.points.size());
    s.points.push_back(Vec3(-50, -50, 0.2));
    s.points.push_back(Vec3(50, -50, 0.2));
    s.points.push_back(Vec3(0, 60, 0.2));
    s.triangles.push_back({nv, nv + 1, nv + 2});        // a huge triangle through the sphere
    s.triangles.push_back({0, 0, 1});                   // degenerate: a segment
    s.triangles.push_back({2, 2, 2});                   // a point
    s.alive.assign(s.triangles.size(), 1);
    for (std::size_t f = 0; f < s.alive.size(); f += 7) s.alive[f] = 0;
    const auto tol = msdm::closest_point_tolerance(s.points, s.triangles, s.alive);
    DynamicClosestPoint index(s.points, s.triangles, s.alive, tol.absolute_tolerance, tol.slack);
    compare_all(index, s, make_queries(s, 2000, 0.3, rng), tol);
  }
}

TEST_CASE("DynamicClosestPoint follows random edits: vertex moves, halfedge collapses, deletions, new faces") {
  SUBCASE("noisy sphere, small steps") {
    edit_and_compare(soup_of(msdm::test::add_noise(msdm::test::make_sphere(1.0, 3), 0.003, 5)), 0.02, 11, 8, 40);
  }
  SUBCASE("jittered patch, large steps leaving the initial box") {
    Soup s = soup_of(msdm::test::make_patch(
        [](double u, double v) { return msdm::Mesh::Point(u, v, 0.2 * u * v); }, 1.0, 0.08, 0.3, 6));
    edit_and_compare(s, 0.8, 12, 8, 40);
  }
  SUBCASE("regular grid: exact ties throughout") {
    edit_and_compare(soup_of(msdm::test::make_plane(1.0, 16)), 0.05, 13, 8, 40);
  }
  SUBCASE("down to a few faces by collapses") {
    edit_and_compare(soup_of(msdm::test::make_sphere(1.0, 2)), 0.1, 14, 6, 50);
  }
}

TEST_CASE("DynamicClosestPoint: spikes from vertices piled at one point, listed only in the cells they pass") {
  // The spikes' boxes cover most of the grid; listed there, every query would
  // test hundreds of them. They are listed in the cells they may meet and
  // evaluated once per query (a stamp): the answers must stay those of brute
  // force and of ClosestPointIndex, also at the pile itself (every spike ties
  // at distance 0) and while edits move, collapse and add spikes.
  std::mt19937_64 rng(41);
  Soup s = piled_sphere(4);  // 2,562 vertices, 640 of them piled
  const auto tol = msdm::closest_point_tolerance(s.points, s.triangles);
  DynamicClosestPoint index(s.points, s.triangles, {}, tol.absolute_tolerance, tol.slack);
  const int wide = wide_faces(index, s);
  MESSAGE(wide << " wide faces of " << s.triangles.size());
  CHECK(wide > 1000);  // about 6 spikes per piled vertex, most of them wide
  std::vector<Vec3> queries = make_queries(s, 3000, 0.05, rng);
  for (int i = 0; i < 50; ++i) queries.push_back(s.points[0]);
  compare_all(index, s, queries, tol);
  edit_and_compare(piled_sphere(3), 0.05, 42, 8, 40);
  edit_and_compare(piled_sphere(3), 0.8, 43, 6, 40);  // steps that carry spikes out of the box
}

TEST_CASE("DynamicClosestPoint: concurrent queries give the serial answers") {
  Soup s = soup_of(msdm::test::add_noise(msdm::test::make_sphere(1.0, 4), 0.004, 31));
  const auto tol = msdm::closest_point_tolerance(s.points, s.triangles);
  DynamicClosestPoint index(s.points, s.triangles, {}, tol.absolute_tolerance, tol.slack);
  std::mt19937_64 rng(32);
  const auto queries = make_queries(s, 20000, 0.05, rng);
  std::vector<SurfacePoint> serial(queries.size()), parallel(queries.size());
  for (std::size_t i = 0; i < queries.size(); ++i) serial[i] = index.closest(queries[i]);
  const std::int64_t n = std::int64_t(queries.size());
#pragma omp parallel for num_threads(2) schedule(dynamic, 64)
  for (std::int64_t i = 0; i < n; ++i) parallel[i] = index.closest(queries[i]);
  int differ = 0;
  for (std::size_t i = 0; i < queries.size(); ++i) differ += !same(serial[i], parallel[i]);
  CHECK(differ == 0);
}

TEST_CASE("DynamicClosestPoint: edge cases and bad input") {
  Soup s = soup_of(msdm::test::make_sphere(1.0, 1));
  const auto tol = msdm::closest_point_tolerance(s.points, s.triangles);
  DynamicClosestPoint index(s.points, s.triangles, {}, tol.absolute_tolerance, tol.slack);
  CHECK_THROWS_AS(index.insert_face(0), msdm::Error);   // already indexed
  CHECK_THROWS_AS(index.insert_face(-1), msdm::Error);
  CHECK_THROWS_AS(index.insert_face(int(s.triangles.size())), msdm::Error);  // not in the array
  index.remove_face(3);
  CHECK_FALSE(index.indexed(3));
  CHECK_THROWS_AS(index.remove_face(3), msdm::Error);
  index.insert_face(3);
  CHECK(index.indexed(3));
  // NaN query: no finite distance.
  const SurfacePoint nan = index.closest(Vec3(std::nan(""), 0, 0));
  CHECK(nan.face == -1);
  CHECK(std::isnan(nan.distance));
  // Everything removed: no face.
  for (int f = 0; f < int(s.triangles.size()); ++f) index.remove_face(f);
  CHECK(index.face_count() == 0);
  CHECK(index.closest(Vec3(0.1, 0.2, 0.3)).face == -1);
  index.insert_face(5);
  CHECK(index.closest(Vec3(0.1, 0.2, 0.3)).face == 5);
  // Construction refuses bad input.
  CHECK_THROWS_AS(DynamicClosestPoint(s.points, s.triangles, std::vector<char>(3, 1), 0.0, 0.0), msdm::Error);
  CHECK_THROWS_AS(DynamicClosestPoint(s.points, s.triangles, {}, -1.0, 0.0), msdm::Error);
  CHECK_THROWS_AS(ClosestPointIndex(s.points, s.triangles, ClosestPointTolerance{std::nan(""), 0.0}), msdm::Error);
  CHECK_THROWS_AS(msdm::closest_point_tolerance(s.points, s.triangles, std::vector<char>(s.triangles.size(), 0)),
                  msdm::Error);  // no live triangle
  Triangles bad = s.triangles;
  bad[2][1] = int(s.points.size());
  CHECK_THROWS_AS(DynamicClosestPoint(s.points, bad, {}, 0.0, 0.0), msdm::Error);
  std::vector<char> alive(bad.size(), 1);
  alive[2] = 0;  // the bad face is not indexed: accepted
  CHECK_NOTHROW(DynamicClosestPoint(s.points, bad, alive, 0.0, 0.0));
}

TEST_CASE("QueryGrid: affected() covers every query whose closest point changes, and few others") {
  // D: a noisy sphere under edit; R: a finer noisy sphere whose vertices are
  // the queries, re-projected the way the engine does it.
  Soup s = soup_of(msdm::test::add_noise(msdm::test::make_sphere(1.0, 3), 0.004, 21));
  const std::vector<Vec3> queries =
      msdm::Surface::from_mesh(msdm::test::add_noise(msdm::test::make_sphere(1.0, 4), 0.01, 22)).points;
  const auto tol = msdm::closest_point_tolerance(s.points, s.triangles);
  DynamicClosestPoint index(s.points, s.triangles, {}, tol.absolute_tolerance, tol.slack);
  QueryGrid grid(queries, tol.absolute_tolerance, tol.slack);
  std::vector<int> out;
  grid.affected(Vec3::Zero(), Vec3::Zero(), out);
  CHECK(out.size() == queries.size());  // no distance known yet: all affected

  std::vector<SurfacePoint> current(queries.size());
  for (std::size_t i = 0; i < queries.size(); ++i) {
    current[i] = index.closest(queries[i]);
    grid.set_distance(int(i), current[i].distance);
  }
  grid.affected(Vec3::Zero(), Vec3::Zero(), out);
  CHECK(out.empty());  // the sphere's centre is far from every query

  std::mt19937_64 rng(23);
  int missed = 0, changed_total = 0;
  std::size_t affected_total = 0, affected_max = 0;
  const int edits = 150;
  for (int e = 0; e < edits; ++e) {
    Vec3 lo, hi;
    random_edit(s, index, 0.05, rng, lo, hi);
    grid.affected(lo, hi, out);
    REQUIRE(std::is_sorted(out.begin(), out.end()));
    affected_total += out.size();
    affected_max = std::max(affected_max, out.size());
    const std::set<int> hit(out.begin(), out.end());
    // Every projection after the edit, from an independent static index.
    Triangles compact;
    std::vector<int> original;
    for (std::size_t f = 0; f < s.triangles.size(); ++f)
      if (s.alive[f]) compact.push_back(s.triangles[f]), original.push_back(int(f));
    const ClosestPointIndex fresh(s.points, compact, tol);
    for (std::size_t i = 0; i < queries.size(); ++i) {
      SurfacePoint now = fresh.closest(queries[i]);
      now.face = original[now.face];
      if (!same(now, current[i])) {
        ++changed_total;
        missed += !hit.count(int(i));
      }
      current[i] = now;
    }
    // The engine's update: re-project the affected queries only (the others
    // are unchanged, checked above).
    for (int i : out) grid.set_distance(i, index.closest(queries[i]).distance);
  }
  MESSAGE(edits << " edits: " << changed_total << " closest points changed, affected() returned " << affected_total
                << " in all (at most " << affected_max << " for one edit) out of " << queries.size() << " queries");
  CHECK(missed == 0);
  CHECK(changed_total > edits);             // the edits did change projections
  CHECK(affected_max < queries.size() / 10);  // local edits stay local
  CHECK(double(affected_total) < 20.0 * changed_total);
}

TEST_CASE("QueryGrid: affected() of a triangle keeps the queries within reach of the triangle itself") {
  // The criterion of the class comment, written out: query i can change only
  // if the triangle lies within radius(d_i) = (d_i + tie_tolerance(d_i) +
  // slack)(1 + 1e-9) of it. The box's answer is a superset; the triangle's
  // must hold every query within that radius and only those (up to rounding).
  const std::vector<Vec3> queries =
      msdm::Surface::from_mesh(msdm::test::add_noise(msdm::test::make_sphere(1.0, 4), 0.01, 51)).points;
  const double abs_tol = 1e-9, slack = 1e-7;
  QueryGrid grid(queries, abs_tol, slack);
  std::mt19937_64 rng(52);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> dist(queries.size());
  for (std::size_t i = 0; i < queries.size(); ++i) {
    dist[i] = i % 97 == 0 ? 3.0 : 0.08 * u(rng);  // a few far queries (tested one by one)
    grid.set_distance(int(i), dist[i]);
  }
  auto radius = [&](double d) { return (d + msdm::tie_tolerance(d, abs_tol) + slack) * (1.0 + 1e-9); };
  auto on_sphere = [&]() {
    const Vec3 p(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
    return Vec3(p / p.norm());
  };
  std::vector<int> exact, box;
  std::size_t exact_total = 0, box_total = 0;
  int missed = 0, extra = 0;
  for (int t = 0; t < 60; ++t) {
    // Spikes from one point to two others of the sphere, and small triangles.
    const Vec3 a = t % 3 == 2 ? on_sphere() : queries[0];
    const Vec3 b = on_sphere();
    const Vec3 c = t % 3 == 2 ? Vec3(a + 0.05 * on_sphere()) : Vec3(b + 0.05 * on_sphere());
    const std::array<Vec3, 3> tri = {a, b, c};
    grid.affected(tri, exact);
    grid.affected(a.cwiseMin(b).cwiseMin(c), a.cwiseMax(b).cwiseMax(c), box);
    REQUIRE(std::is_sorted(exact.begin(), exact.end()));
    CHECK(std::includes(box.begin(), box.end(), exact.begin(), exact.end()));
    exact_total += exact.size();
    box_total += box.size();
    const std::set<int> kept(exact.begin(), exact.end());
    for (std::size_t i = 0; i < queries.size(); ++i) {
      const Vec3& q = queries[i];
      const double d = (q - msdm::closest_point_on_triangle(q, a, b, c)).norm();
      if (d <= radius(dist[i])) missed += !kept.count(int(i));
      else if (kept.count(int(i)) && d > radius(dist[i]) * (1.0 + 1e-6)) ++extra;
    }
  }
  MESSAGE("affected by 60 triangles: " << exact_total << " queries, their boxes " << box_total);
  CHECK(missed == 0);
  CHECK(extra == 0);
  CHECK(2 * exact_total < box_total);  // the spikes' boxes hold many queries they are far from
  // A corner that is not finite: the box's answer.
  const std::array<Vec3, 3> bad = {queries[0], Vec3(std::nan(""), 0, 0), queries[1]};
  grid.affected(bad, exact);
  grid.affected(queries[0].cwiseMin(bad[1]).cwiseMin(queries[1]), queries[0].cwiseMax(bad[1]).cwiseMax(queries[1]), box);
  CHECK(exact == box);
  CHECK(!exact.empty());
}

TEST_CASE("QueryGrid: distances and far queries") {
  std::vector<Vec3> queries = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(100, 0, 0)};
  QueryGrid grid(queries, 0.0, 0.0);
  std::vector<int> out;
  grid.set_distance(0, 0.1);
  grid.set_distance(1, 0.1);
  grid.set_distance(2, 0.1);
  grid.set_distance(3, 99.95);  // far: tested one by one
  grid.affected(Vec3(0.05, -0.01, -0.01), Vec3(0.06, 0.01, 0.01), out);
  CHECK(out == std::vector<int>{0, 3});
  grid.affected(Vec3(-0.5, 0.5, 0), Vec3(-0.5, 0.5, 0), out);
  CHECK(out.empty());
  grid.set_distance(2, std::nan(""));  // unknown: always affected
  grid.affected(Vec3(-0.5, 0.5, 0), Vec3(-0.5, 0.5, 0), out);
  CHECK(out == std::vector<int>{2});
  CHECK(std::isinf(grid.distance(2)));
  CHECK_THROWS_AS(grid.set_distance(4, 1.0), msdm::Error);
  CHECK_THROWS_AS(QueryGrid({Vec3(0, std::nan(""), 0)}, 0.0, 0.0), msdm::Error);
}

TEST_CASE("first_at_position: the first point at each position, -0 and +0 the same or apart") {
  // The projection tracker searches each position once (signed zeros apart:
  // an answer computed from -0 may differ in the sign of a zero from one
  // computed from +0); mesh loading counts duplicates with them together.
  const std::vector<Vec3> p = {Vec3(1, 2, 3), Vec3(0.0, 1, 1), Vec3(1, 2, 3), Vec3(-0.0, 1, 1),
                               Vec3(1, 2, 3 + 1e-15), Vec3(0.0, 1, 1), Vec3(1, 2, 3)};
  const std::vector<std::uint32_t> together = msdm::first_at_position(p);
  CHECK(together == std::vector<std::uint32_t>{0, 1, 0, 1, 4, 1, 0});
  const std::vector<std::uint32_t> apart = msdm::first_at_position(p, true);
  CHECK(apart == std::vector<std::uint32_t>{0, 1, 0, 3, 4, 1, 0});
  CHECK(msdm::first_at_position(std::vector<Vec3>{}).empty());
}
