// MSDM (SPEC "MSDM (2006)") and the seed's psychometric mapping.
#include "metric/msdm.h"
#include "support.h"

#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

using namespace msdm;

namespace {
Surface sphere(double noise, unsigned seed, int levels = 4) {
  return Surface::from_mesh(test::add_noise(test::make_sphere(1.0, levels), noise, seed));
}
}  // namespace

TEST_CASE("zero self-distance, in both modes") {
  const Surface s = sphere(0.01, 1);
  // Exactly 0: identical windows give S = 0 exactly (structure_terms; with
  // sigma_x * sigma_y it was ~1e-6, the cube root of ~1e-17 terms).
  CHECK(msdm::msdm(s, s).value == 0.0);
  MsdmOptions o;
  o.project = true;
  CHECK(msdm::msdm(s, s, o).value == 0.0);
  CHECK(msdm::msdm(s, s).moment_L == 0.0);
  CHECK(msdm::msdm(s, s).moment_C == 0.0);
}

TEST_CASE("options: weights and radii that are not finite and positive are refused") {
  const Surface s = sphere(0.0, 1, 2);
  for (const double bad : {std::nan(""), std::numeric_limits<double>::infinity(), -0.1}) {
    CAPTURE(bad);
    MsdmOptions o;
    o.weights.alpha = bad;
    CHECK_THROWS_AS(msdm::msdm(s, s, o), Error);
    o = MsdmOptions{};
    o.window_radius = bad;
    CHECK_THROWS_AS(msdm::msdm(s, s, o), Error);
  }
  MsdmOptions zero;
  zero.weights = {0.0, 0.0, 0.0};
  CHECK_THROWS_AS(msdm::msdm(s, s, zero), Error);
  zero.weights = {0.0, 0.0, 1.0};  // one weight is enough: S alone, exactly 0 on itself
  CHECK(msdm::msdm(s, s, zero).value == 0.0);
}

TEST_CASE("the three pooled moments re-weight without recomputing (eq. 15)") {
  const Surface a = sphere(0.0, 1), b = sphere(0.01, 2);
  const MsdmResult r = msdm::msdm(a, b);
  MsdmOptions o;
  o.weights = {0.7, 0.1, 0.2};
  const MsdmResult s = msdm::msdm(a, b, o);
  CHECK(s.value == doctest::Approx(r.value_with(o.weights)).epsilon(1e-12));
  CHECK(r.value == doctest::Approx(std::cbrt(0.4 * r.moment_L + 0.4 * r.moment_C + 0.2 * r.moment_S)).epsilon(1e-12));
  // local values pool to the global one (eq. 15)
  double s3 = 0;
  for (double l : r.local) s3 += l * l * l;
  CHECK(r.value == doctest::Approx(std::cbrt(s3 / r.windows)).epsilon(1e-12));
}

TEST_CASE("more noise is more visible; thread count does not matter") {
  const Surface ref = sphere(0.0, 1);
  double previous = 0;
  for (double a : {0.001, 0.004, 0.016}) {
    MsdmOptions one, two;
    one.threads = 1;
    two.threads = 2;
    const Surface deg = sphere(a, 3);
    const MsdmResult r1 = msdm::msdm(ref, deg, one), r2 = msdm::msdm(ref, deg, two);
    CHECK(r1.value == r2.value);
    CHECK(r1.value > previous);
    previous = r1.value;
  }
}

TEST_CASE("different connectivity is refused with a message naming MSDM2 and --project") {
  const Surface a = sphere(0.0, 1, 4), b = sphere(0.0, 1, 3);
  try {
    msdm::msdm(a, b);
    FAIL("expected msdm::Error");
  } catch (const Error& e) {
    const std::string m = e.what();
    CHECK(m.find("MSDM2") != std::string::npos);
    CHECK(m.find("--project") != std::string::npos);
  }
  MsdmOptions o;
  o.project = true;
  const MsdmResult r = msdm::msdm(a, b, o);  // a coarser sphere: visible, finite
  CHECK(r.value > 0.0);
  CHECK(std::isfinite(r.value));
}

TEST_CASE("Gaussian-weighted windows are an option, not the default") {
  const Surface a = sphere(0.0, 1), b = sphere(0.01, 2);
  MsdmOptions g;
  g.gaussian = true;
  const double plain = msdm::msdm(a, b).value, weighted = msdm::msdm(a, b, g).value;
  CHECK(plain != weighted);
  CHECK(weighted > 0.0);
}

TEST_CASE("psychometric mapping of the seed (eq. 17)") {
  // Phi(1.5521) from a normal table: Phi(1.55) = 0.93943, Phi(1.56) = 0.94062.
  const double phi = 0.93943 + 0.21 * (0.94062 - 0.93943);
  CHECK(psychometric(0.0) == doctest::Approx(1.0 - phi).epsilon(2e-3));
  // a + b x = 0 at x = a / -b: Phi(0) = 1/2.
  CHECK(psychometric(1.5521 / 4.2613) == doctest::Approx(0.5).epsilon(1e-12));
  CHECK(psychometric(0.2) < psychometric(0.6));
  for (double x : {0.05, 0.3, 0.8}) CHECK(psychometric_inverse(psychometric(x)) == doctest::Approx(x).epsilon(1e-9));
  CHECK_THROWS_AS(psychometric_inverse(1.5), Error);
}

// The windows' nearest-neighbour search (msdm::detail::nearest_indices) must
// give exactly the answer of the plain scan it replaced.

namespace {
// The former search: every point in order, strict `<` (ties: the first).
std::size_t nearest_by_scan(const std::vector<Vec3>& pts, const Vec3& q) {
  std::size_t best = 0;
  double bd = std::numeric_limits<double>::infinity();
  for (std::size_t j = 0; j < pts.size(); ++j) {
    const double d = (q - pts[j]).squaredNorm();
    if (d < bd) {
      bd = d;
      best = j;
    }
  }
  return best;
}

std::size_t mismatches(const std::vector<Vec3>& pts, const std::vector<Vec3>& queries) {
  std::vector<std::size_t> got;
  msdm::detail::nearest_indices(pts, queries, got);
  REQUIRE(got.size() == queries.size());
  std::size_t bad = 0;
  for (std::size_t i = 0; i < queries.size(); ++i) bad += got[i] != nearest_by_scan(pts, queries[i]);
  return bad;
}
}  // namespace

TEST_CASE("the search's squared distance is Eigen's squaredNorm, bit for bit") {
  // The grid search computes ((dx^2 + dy^2) + dz^2) (two at a time with SSE2).
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::size_t differ = 0;
  for (int i = 0; i < 200000; ++i) {
    const Vec3 a(unit(rng), 1e-3 * unit(rng), 30.0 * unit(rng)), b(unit(rng), unit(rng), unit(rng));
    const double dx = a.x() - b.x(), dy = a.y() - b.y(), dz = a.z() - b.z();
    differ += (dx * dx + dy * dy) + dz * dz != (a - b).squaredNorm();
  }
  CHECK(differ == 0);
}

TEST_CASE("window nearest-neighbour search equals the plain scan, ties and duplicates included") {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<int> lattice(-4, 4);
  std::size_t bad = 0, tied = 0, total = 0;
  for (int trial = 0; trial < 360; ++trial) {
    const int n = 1 + int(rng() % 700);
    const int kind = trial % 6;
    std::vector<Vec3> pts, queries;
    for (int i = 0; i < n; ++i) {
      Vec3 p;
      switch (kind) {
        case 0:  // a volume
          p = Vec3(unit(rng), unit(rng), unit(rng));
          break;
        case 1:  // a thin patch, like a window
          p = Vec3(unit(rng), 0.3 * unit(rng), 1e-3 * unit(rng));
          break;
        case 2:  // a lattice: many exact ties and duplicates
          p = Vec3(lattice(rng), lattice(rng), lattice(rng)) * 0.25;
          break;
        case 3:  // a planar lattice across the two widest axes
          p = Vec3(lattice(rng), 0.0, lattice(rng)) * 0.5;
          break;
        case 4:  // collinear
          p = Vec3(0.5, unit(rng), 0.5);
          break;
        default:  // nearly all at one position
          p = Vec3(0.1, -0.2, 0.3) + Vec3(unit(rng), unit(rng), unit(rng)) * (i % 7 == 0 ? 1e-9 : 0.0);
      }
      pts.push_back(p);
      if (i % 3 == 0) pts.push_back(pts[rng() % pts.size()]);  // exact duplicates
    }
    const int nq = trial % 5 == 0 ? 1 + int(rng() % 40) : 400;  // also fewer queries than points
    for (int i = 0; i < nq; ++i) {
      Vec3 q;
      if (kind == 2 || kind == 3) {
        // lattice points and midpoints: equidistant from several points
        q = Vec3(lattice(rng), lattice(rng), lattice(rng)) * (kind == 2 ? 0.125 : 0.25);
        if (kind == 3 && i % 2) q.y() = 0.0;
      } else if (i % 4 == 0) {
        q = pts[rng() % pts.size()];  // at distance 0 from one or more points
      } else {
        q = Vec3(unit(rng), unit(rng), unit(rng)) * (i % 5 == 0 ? 5.0 : 1.1);  // some far outside
      }
      queries.push_back(q);
    }
    // how many queries have several nearest points (the tie rule decides)
    for (const Vec3& q : queries) {
      const double d = (q - pts[nearest_by_scan(pts, q)]).squaredNorm();
      int at = 0;
      for (const Vec3& p : pts) at += (q - p).squaredNorm() == d;
      tied += at > 1;
    }
    total += queries.size();
    bad += mismatches(pts, queries);
  }
  CHECK(bad == 0);
  CHECK(tied > total / 10);  // the ties are really exercised
}

TEST_CASE("window nearest-neighbour search: a dense cluster and a few far points stay exact and cheap") {
  // A degenerate window: nearly every point within 1e-9 of one position and a
  // few at distance 1, so that a uniform grid over the bounding box puts the
  // cluster in one cell (the search then measured every pair: 81 s for MSDM
  // on a 2,904-vertex mesh shrunk to a point but for one vertex).
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (const bool line : {false, true}) {
    std::vector<Vec3> pts;
    const int n = 3000;
    for (int i = 0; i < n; ++i) {
      const double t = unit(rng);
      pts.push_back(line ? Vec3(t, t, 0.0) * 1e-9 : Vec3(unit(rng), unit(rng), 0.01 * unit(rng)) * 1e-9);
      if (i % 10 == 0) pts.push_back(pts.back());  // exact duplicates too
    }
    for (int i = 0; i < 4; ++i) pts.push_back(Vec3(unit(rng), unit(rng), unit(rng)));
    std::vector<Vec3> queries(pts.begin(), pts.begin() + n);
    CHECK(mismatches(pts, queries) == 0);
    std::vector<std::size_t> got;
    const std::size_t measured = msdm::detail::nearest_indices(pts, queries, got);
    // A scan per query measures n * |pts| (9.9M) distances. A 2-D spread
    // cluster gets balanced cells; a cluster along a line falls on the
    // diagonal cells of the quantile grid (about sqrt(|pts| / 4) points each).
    CHECK(measured < std::size_t(n) * (line ? 600 : 100));
    MESSAGE("distances measured for ", n, " queries (", std::string(line ? "line" : "patch"), "): ", measured);
  }
}

TEST_CASE("window nearest-neighbour search: NaN, huge and tiny coordinates as the plain scan") {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (const double scale : {1e-300, 1e-160, 1.0, 1e150, 1e200}) {
    std::vector<Vec3> pts, queries;
    for (int i = 0; i < 200; ++i) pts.push_back(Vec3(unit(rng), unit(rng), 0.1 * unit(rng)) * scale);
    for (int i = 0; i < 100; ++i) queries.push_back(Vec3(unit(rng), unit(rng), unit(rng)) * scale);
    CHECK(mismatches(pts, queries) == 0);
    std::vector<Vec3> with_nan = pts;
    with_nan[17].y() = std::numeric_limits<double>::quiet_NaN();
    CHECK(mismatches(with_nan, queries) == 0);
    std::vector<Vec3> nan_query = queries;
    nan_query[3].x() = std::numeric_limits<double>::quiet_NaN();
    CHECK(mismatches(pts, nan_query) == 0);
  }
}

TEST_CASE("window nearest-neighbour search: a window against its coarsely quantized copy stays exact and cheap") {
  // The windows of a mesh quantized to 2 bits against the original's: one set
  // spread over a patch, the other piled on a few lattice positions (hundreds
  // of exact duplicates each). Both directions, as MSDM's eq. 12 asks.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const int n = 4000;
  std::vector<Vec3> patch, piled;
  for (int i = 0; i < n; ++i) {
    const double u = unit(rng), v = unit(rng);
    patch.push_back(Vec3(u, v, 0.2 * u * u - 0.1 * v));
    Vec3 q = patch.back();
    for (int a = 0; a < 3; ++a) q[a] = std::round(q[a] * 1.5) / 1.5;  // 4 lattice values over [-1, 1]
    piled.push_back(q);
  }
  for (const bool from_patch : {true, false}) {
    const std::vector<Vec3>& pts = from_patch ? piled : patch;
    const std::vector<Vec3>& queries = from_patch ? patch : piled;
    CHECK(mismatches(pts, queries) == 0);
    std::vector<std::size_t> got;
    const std::size_t measured = msdm::detail::nearest_indices(pts, queries, got);
    MESSAGE("distances measured for ", n, " queries from the ", std::string(from_patch ? "patch" : "lattice"), ": ",
            measured);
    // A scan per query measures n * n (16M).
    CHECK(measured < std::size_t(n) * 100);
  }
}

TEST_CASE("window nearest-neighbour search: a window far from the other stays exact and cheap") {
  // A mesh with most of its vertices squashed onto a line: its window at a
  // vertex is a few thousand points along the line, and the other mesh's
  // window at the same vertex a patch far from it. The search grids the
  // target over its two widest axes; the gaps along those axes to the query's
  // own column and row (a query outside the grid is clamped to them) and
  // along the third axis to all the target's points bound the distances.
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const int n = 3000;
  std::vector<Vec3> line, patch;
  for (int i = 0; i < n; ++i) line.push_back(Vec3(0.03 * unit(rng), 0.0, 0.0));
  for (int i = 0; i < 400; ++i) {
    const double u = unit(rng), v = unit(rng);
    patch.push_back(Vec3(0.01 * u, 0.2 + 0.01 * v, 0.3 + 0.002 * u * v));
  }
  for (const bool from_patch : {true, false}) {
    const std::vector<Vec3>& pts = from_patch ? line : patch;
    const std::vector<Vec3>& queries = from_patch ? patch : line;
    CHECK(mismatches(pts, queries) == 0);
    std::vector<std::size_t> got;
    const std::size_t measured = msdm::detail::nearest_indices(pts, queries, got);
    MESSAGE("distances measured for ", queries.size(), " queries from the ", std::string(from_patch ? "patch" : "line"),
            ": ", measured);
    // A scan per query measures 1.2M, which the search did before those gaps
    // (both ways); now 2,410 from the patch and 148,645 from the line.
    CHECK(measured < queries.size() * 100);
  }
}
