// MSDM2 (SPEC "MSDM2 (2011)"): conformance with the reference implementation
// and properties that any correct implementation has.
#include "metric/baselines.h"
#include "metric/closest_point.h"
#include "metric/curvature.h"
#include "metric/mesh_io.h"
#include "metric/msdm.h"
#include "metric/msdm2.h"
#include "metric/structure_terms.h"
#include "support.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <fstream>

using namespace msdm;

namespace {

Surface noisy_sphere(double amplitude, unsigned seed, int levels = 4) {
  return Surface::from_mesh(test::add_noise(test::make_sphere(1.0, levels), amplitude, seed));
}

/// s with every point p moved to f(p), rebuilt as a mesh so that every
/// derived quantity (normals, beta, bounding box) is recomputed.
template <class F>
Surface mapped(const Surface& s, F&& f) {
  Mesh m;
  std::vector<Mesh::VertexHandle> vh;
  for (const Vec3& p : s.points) {
    const Vec3 q = f(p);
    vh.push_back(m.add_vertex(Mesh::Point(q.x(), q.y(), q.z())));
  }
  for (const auto& t : s.triangles) m.add_face(vh[t[0]], vh[t[1]], vh[t[2]]);
  return Surface::from_mesh(m);
}

Surface transformed(const Surface& s, double scale, const Vec3& shift) {
  // A quarter turn about z permutes the bounding box's sides, so maxdim (and
  // every radius) scales with `scale` only.
  const Eigen::Matrix3d rot = Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()).toRotationMatrix();
  return mapped(s, [&](const Vec3& p) -> Vec3 { return scale * (rot * p) + shift; });
}

/// s with every coordinate multiplied by `factor` (exact for a power of two).
Surface scaled(const Surface& s, double factor) {
  return mapped(s, [factor](const Vec3& p) -> Vec3 { return factor * p; });
}

}  // namespace

TEST_CASE("conformance: cow -> cow_simp matches the reference implementation") {
  if (!test::require_shared("MSDM2 conformance on the cow pair")) return;
  const Surface ref = Surface::from_mesh(load_mesh(test::shared_data("mepp2/cow.off")));
  const Surface deg = Surface::from_mesh(load_mesh(test::shared_data("mepp2/cow_simp.off")));
  const Msdm2Result r = msdm2(ref, deg, false);
  const double expected = 0.51294271678159875;  // printed by the reference implementation (SPEC)
  CHECK(std::fabs(r.value - expected) / expected < 1e-6);

  std::ifstream in(test::shared_data("reference/cow_to_cow_simp.msdm2_L3.local.txt"));
  std::vector<double> local;
  for (double v; in >> v;) local.push_back(v);
  REQUIRE(local.size() == deg.vertex_count());
  double worst = 0;
  for (std::size_t i = 0; i < local.size(); ++i)
    worst = std::max(worst, std::fabs(r.forward.local[i] - local[i]) / std::max(std::fabs(local[i]), 1e-12));
  INFO("largest relative error of a local value: " << worst);
  CHECK(worst < 1e-6);
}

TEST_CASE("conformance: every pair of the reference data runs, both interpolations") {
  if (!test::require_shared("MSDM2 on every pair of ../shared/data/mepp2")) return;
  const char* pairs[][2] = {{"cow.off", "cow_simp.off"},
                            {"bimba_original.off", "bimba_deformed.obj"},
                            {"armadillo.obj", "armadillo_simplified.obj"}};
  for (auto& p : pairs) {
    const Surface ref = Surface::from_mesh(load_mesh(test::shared_data(std::string("mepp2/") + p[0])));
    const Surface deg = Surface::from_mesh(load_mesh(test::shared_data(std::string("mepp2/") + p[1])));
    Msdm2Options opt;
    const Msdm2Result a = msdm2(ref, deg, true, opt);
    opt.interpolation = Interpolation::barycentric;
    const Msdm2Result b = msdm2(ref, deg, true, opt);
    INFO(p[0] << " / " << p[1] << ": reference " << a.forward.value << " barycentric " << b.forward.value);
    CHECK(a.forward.value > 0.0);
    CHECK(a.forward.value < 1.0);
    CHECK(a.value == doctest::Approx(0.5 * (a.forward.value + a.backward.value)));
    // The two interpolations agree where no tie decides: within a few percent.
    CHECK(std::fabs(a.forward.value - b.forward.value) < 0.05 * a.forward.value);
  }
}

TEST_CASE("zero self-distance on a mesh without duplicate vertices") {
  const Surface s = noisy_sphere(0.01, 3);
  const Msdm2Result r = msdm2(s, s, true);
  // Exactly 0 (SPEC): identical windows give S = 0 exactly (structure_terms).
  CHECK(r.forward.value == 0.0);
  CHECK(r.backward.value == 0.0);
  CHECK(*std::max_element(r.forward.local.begin(), r.forward.local.end()) == 0.0);
}

TEST_CASE("more than 64 scales are refused (the windows' scale masks hold 64)") {
  const Surface s = noisy_sphere(0.0, 1, 2);
  Msdm2Options o;
  o.scales = 65;
  CHECK_THROWS_AS(msdm2(s, s, false, o), Error);
  o.scales = 0;
  CHECK_THROWS_AS(msdm2(s, s, false, o), Error);
}

TEST_CASE("more noise is more visible") {
  const Surface ref = noisy_sphere(0.0, 1);
  double previous = 0.0;
  for (double a : {0.001, 0.004, 0.016}) {
    const Surface deg = Surface::from_mesh(test::add_noise(test::make_sphere(1.0, 4), a, 9));
    const double v = msdm2(ref, deg, false).value;
    INFO("noise " << a << ": " << v);
    CHECK(v > previous);
    previous = v;
  }
}

TEST_CASE("invariant to translation, uniform scaling and axis-permuting rotation of both meshes") {
  const Surface ref = noisy_sphere(0.002, 4);
  const Surface deg = noisy_sphere(0.01, 5);
  const double v = msdm2(ref, deg, false).value;
  const double w = msdm2(transformed(ref, 7.5, Vec3(3, -2, 10)), transformed(deg, 7.5, Vec3(3, -2, 10)), false).value;
  CHECK(w == doctest::Approx(v).epsilon(1e-9));
}

TEST_CASE("a power-of-two scale changes no value, bit for bit, across the range of coordinates accepted") {
  // Scaling by 2^k is exact in floating point, and every radius is a fraction
  // of maxdim, so nothing may change, down to the last bit, while no product
  // of lengths overflows or underflows (kMaxCoordinate, kMinExtent) and the
  // edges stay above SPEC curvature step 2's absolute epsilon (|e| ~ 0.1
  // here: 2^-12 keeps |e|^2 ~ 6e-10 above it).
  const Surface ref = noisy_sphere(0.002, 4, 3), deg = noisy_sphere(0.01, 5, 3);
  const Msdm2Result v = msdm2(ref, deg, true);
  const MsdmResult m = msdm::msdm(ref, deg);
  const HausdorffResult h = hausdorff(ref, deg);
  for (const int k : {-12, -1, 1, 60, 190}) {
    CAPTURE(k);
    const Surface r = scaled(ref, std::ldexp(1.0, k)), d = scaled(deg, std::ldexp(1.0, k));
    const Msdm2Result w = msdm2(r, d, true);
    CHECK(w.value == v.value);
    CHECK(w.forward.local == v.forward.local);
    CHECK(w.backward.local == v.backward.local);
    CHECK(msdm::msdm(r, d).value == m.value);
    const HausdorffResult g = hausdorff(r, d);
    CHECK(g.symmetric.max == h.symmetric.max);
    CHECK(g.symmetric.rms == h.symmetric.rms);
  }
  // Out of the range: refused, where the values would be NaN or 0.
  for (const int k : {-210, 210}) {
    CAPTURE(k);
    CHECK_THROWS_AS(scaled(ref, std::ldexp(1.0, k)), Error);
  }
  CHECK(coordinate_range_problem(ref.bbox).empty());
  BoundingBox far = ref.bbox;
  far.max.x() = 2e60;
  CHECK(coordinate_range_problem(far).find("too large") != std::string::npos);
  BoundingBox tiny;
  tiny.max = Vec3(1e-61, 0.0, 0.0);
  CHECK(coordinate_range_problem(tiny).find("too small") != std::string::npos);
}

TEST_CASE("symmetric value is the mean of both directions, and swapping the meshes swaps them") {
  const Surface a = noisy_sphere(0.003, 6);
  const Surface b = Surface::from_mesh(test::add_noise(test::make_sphere(1.0, 3), 0.01, 7));
  const Msdm2Result ab = msdm2(a, b, true), ba = msdm2(b, a, true);
  CHECK(ab.value == doctest::Approx(0.5 * (ab.forward.value + ab.backward.value)));
  CHECK(ab.forward.value == ba.backward.value);
  CHECK(ab.backward.value == ba.forward.value);
  CHECK(ab.forward.local.size() == b.vertex_count());
}

TEST_CASE("results do not depend on the thread count") {
  const Surface a = noisy_sphere(0.0, 1);
  const Surface b = noisy_sphere(0.01, 8);
  Msdm2Options one, two;
  one.threads = 1;
  two.threads = 2;
  const Msdm2Result r1 = msdm2(a, b, false, one), r2 = msdm2(a, b, false, two);
  CHECK(r1.value == r2.value);
  CHECK(r1.forward.local == r2.forward.local);
  CHECK(r1.forward.samples == r2.forward.samples);
}

TEST_CASE("the locality order is an order of work only: any order gives the same bits") {
  // from_mesh puts the vertices in Morton order for the per-vertex loops
  // (curvature, projection, windows); every vertex's work is its own, so the
  // order given, reversed, shuffled or none (index order) changes nothing.
  const Surface a = noisy_sphere(0.002, 11, 3);
  const Surface b = noisy_sphere(0.01, 12, 3);
  REQUIRE(a.locality.size() == a.vertex_count());
  std::vector<int> sorted = a.locality;
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < int(sorted.size()); ++i) REQUIRE(sorted[i] == i);  // a permutation
  CHECK(a.locality != sorted);  // and not the index order (the test would prove nothing)
  const Msdm2Result base = msdm2(a, b, true);
  const MsdmResult base_msdm = msdm::msdm(a, b);
  MsdmOptions projected;
  projected.project = true;
  const MsdmResult base_projected = msdm::msdm(a, b, projected);
  const std::vector<double> base_k = curvature_field(a, 0.004 * a.maxdim(), a.maxdim(), 2);
  for (int variant = 0; variant < 3; ++variant) {
    CAPTURE(variant);
    Surface x = a, y = b;
    for (Surface* s : {&x, &y}) {
      if (variant == 0) std::reverse(s->locality.begin(), s->locality.end());
      if (variant == 1) s->locality.clear();
      if (variant == 2) std::rotate(s->locality.begin(), s->locality.begin() + 37, s->locality.end());
    }
    const Msdm2Result r = msdm2(x, y, true);
    CHECK(r.value == base.value);
    CHECK(r.forward.local == base.forward.local);
    CHECK(r.backward.local == base.backward.local);
    CHECK(r.forward.samples == base.forward.samples);
    const MsdmResult m = msdm::msdm(x, y);
    CHECK(m.value == base_msdm.value);
    CHECK(m.local == base_msdm.local);
    const MsdmResult mp = msdm::msdm(x, y, projected);  // closest_points in the locality order
    CHECK(mp.value == base_projected.value);
    CHECK(mp.local == base_projected.local);
    CHECK(curvature_field(x, 0.004 * x.maxdim(), x.maxdim(), 2) == base_k);
  }
}

TEST_CASE("a locality order that is not a permutation is refused, not trusted") {
  // With an entry repeated, the per-vertex loops would take one vertex twice
  // (from two threads) and another never: every entry point refuses it.
  const Surface a = noisy_sphere(0.002, 11, 3);
  const Surface b = noisy_sphere(0.01, 12, 3);
  MsdmOptions projected;
  projected.project = true;
  for (int variant = 0; variant < 3; ++variant) {
    CAPTURE(variant);
    Surface x = a;
    if (variant == 0) x.locality[5] = x.locality[6];   // one vertex twice, one never
    if (variant == 1) x.locality.pop_back();           // neither empty nor of the vertex count
    if (variant == 2) x.locality[0] = int(x.vertex_count());  // out of range
    for (bool x_is_reference : {true, false}) {
      const Surface& r = x_is_reference ? x : b;
      const Surface& t = x_is_reference ? b : x;
      CHECK_THROWS_WITH_AS(msdm2(r, t, false), doctest::Contains("not a permutation"), msdm::Error);
      CHECK_THROWS_WITH_AS(msdm2(r, t, true), doctest::Contains("not a permutation"), msdm::Error);
    }
    CHECK_THROWS_WITH_AS(msdm::msdm(x, a), doctest::Contains("reference mesh has a locality order"), msdm::Error);
    CHECK_THROWS_WITH_AS(msdm::msdm(a, x, projected), doctest::Contains("test mesh has a locality order"),
                         msdm::Error);
    CHECK_THROWS_WITH_AS(curvature_field(x, 0.004 * x.maxdim(), x.maxdim(), 2), doctest::Contains("not a permutation"),
                         msdm::Error);
  }
  // closest_points with an order of the queries' count that repeats one.
  std::vector<int> order = a.locality;
  order[1] = order[0];
  CHECK_THROWS_WITH_AS(closest_points(ClosestPointIndex(b), a.points, 2, &order), doctest::Contains("not a permutation"),
                       msdm::Error);
  order.pop_back();  // another size: ignored (a Morton order of the queries is made), as documented
  const auto with_other_size = closest_points(ClosestPointIndex(b), a.points, 2, &order);
  const auto without = closest_points(ClosestPointIndex(b), a.points, 2);
  REQUIRE(with_other_size.size() == without.size());
  for (std::size_t i = 0; i < without.size(); ++i) {
    CHECK(with_other_size[i].face == without[i].face);
    CHECK(with_other_size[i].distance == without[i].distance);
  }
}

TEST_CASE("the global value is the cubic mean of the local values; local values average the scales") {
  const Surface a = noisy_sphere(0.0, 1);
  const Surface b = noisy_sphere(0.008, 2);
  Msdm2Options o;
  o.scales = 2;
  const Msdm2Direction d = msdm2(a, b, false, o).forward;
  double s3 = 0;
  for (double l : d.local) s3 += l * l * l;
  CHECK(d.value == doctest::Approx(std::cbrt(s3 / d.local.size())).epsilon(1e-12));
  // local of 2 scales = mean of the per-scale window scores at h = 0.002 and
  // 0.003, recomputed here for a few vertices by a plain walk per scale, with
  // the C library's exp (the metric walks both scales at once).
  const ClosestPointIndex index(a);
  const double maxdim = b.maxdim();
  const std::size_t n = b.vertex_count();
  std::vector<Vec3> proj(n);
  std::vector<int> face(n);
  for (std::size_t v = 0; v < n; ++v) {
    const SurfacePoint sp = index.closest(b.points[v]);
    proj[v] = sp.point;
    face[v] = sp.face;
  }
  std::vector<double> expected(5, 0.0);
  FloodScratch flood;
  for (int s = 1; s <= 2; ++s) {
    const double h = msdm2_scale(s) * maxdim, rw = 5.0 * h, r2 = rw * rw, sigma = rw / 2.0;
    const std::vector<double> k1 = curvature_field(b, h, maxdim, 1), kr = curvature_field(a, h, maxdim, 1);
    std::vector<double> k2(n);
    for (std::size_t v = 0; v < n; ++v)
      k2[v] = matched_curvature(a, kr, face[v], b.points[v], proj[v], Interpolation::reference);
    for (int i = 0; i < 5; ++i) {
      const int v = i * 37;
      const Vec3 o = b.points[v], om = proj[v];
      std::vector<std::array<double, 4>> samples{{k1[v], k2[v], 1.0, 1.0}};  // k1, k2, w1, w2
      auto weight = [&](double d2) { return std::exp(-d2 / (2.0 * sigma * sigma)); };
      flood_outward(b, v, flood, [&](FloodWalk& walk, int p, int, int q, const Vec3& e, const Vec3& w) {
        // SPEC MSDM2 step 2: the window clip and its quirks.
        double t = 1.0;
        bool clipped = false;
        if ((w + e).squaredNorm() >= r2 * (1.0 - 1e-9)) {
          const double qa = e.dot(e), qb = 2.0 * e.dot(w), qc = w.dot(w) - r2, disc = qb * qb - 4.0 * qa * qc;
          if (qa == 0.0 || disc < 0.0) {
            clipped = true;
          } else {
            const double root = (-qb + std::sqrt(disc)) / (2.0 * qa);
            if (root < 0.0) {
              clipped = true;
            } else if (root < 1.0) {
              clipped = true;
              t = root < 1e-16 ? 0.01 : root;
            }
          }
        }
        if (!clipped) {
          if (walk.visit(q))
            samples.push_back({k1[q], k2[q], weight((b.points[q] - o).squaredNorm()), weight((proj[q] - om).squaredNorm())});
          return;
        }
        const Vec3 p2 = proj[p] + t * (proj[q] - proj[p]);
        samples.push_back({(1 - t) * k1[p] + t * k1[q], (1 - t) * k2[p] + t * k2[q],
                           weight((b.points[p] + t * e - o).squaredNorm()), weight((p2 - om).squaredNorm())});
      });
      double sw1 = 0, sw2 = 0, m1 = 0, m2 = 0, v1 = 0, v2 = 0, cov = 0;
      for (const auto& x : samples) sw1 += x[2], sw2 += x[3], m1 += x[2] * x[0], m2 += x[3] * x[1];
      m1 /= sw1;
      m2 /= sw2;
      for (const auto& x : samples)
        v1 += x[2] * (x[0] - m1) * (x[0] - m1), v2 += x[3] * (x[1] - m2) * (x[1] - m2),
            cov += x[3] * (x[0] - m1) * (x[1] - m2);
      WindowStats st;
      st.mu_x = m1;
      st.mu_y = m2;
      st.var_x = v1 / sw1;
      st.var_y = v2 / sw2;
      st.sigma_xy = cov / sw1;  // SPEC: normalised by the w1 sum
      const StructureTerms terms = structure_terms(st);
      expected[i] += (terms.L + terms.C + 0.5 * terms.S) / 2.5 / 2.0;
    }
  }
  for (int v = 0; v < 5; ++v) CHECK(d.local[v * 37] == doctest::Approx(expected[v]).epsilon(1e-12));
}

TEST_CASE("the scales' windows walked together give each scale the bits of its own walk") {
  // A long thin cylinder: windows of a few to some tens of samples.
  const Mesh tube = test::make_cylinder(0.05, 1.0, 40, 250);
  const Surface a = Surface::from_mesh(test::add_noise(tube, 0.0005, 1));
  const Surface b = Surface::from_mesh(test::add_noise(tube, 0.0005, 2));
  const double maxdim = b.maxdim();
  const int scales = 3;
  std::vector<double> h(scales), rw(scales);
  for (int s = 0; s < scales; ++s) h[s] = msdm2_scale(s + 1) * maxdim, rw[s] = 5.0 * h[s];
  const ClosestPointIndex index(a);
  const std::size_t n = b.vertex_count();
  std::vector<WindowPoint> point(n);
  std::vector<double> k(n * 2 * scales);
  const std::vector<double> kb = curvature_fields(b, h, maxdim, 1), ka = curvature_fields(a, h, maxdim, 1);
  // curvature_fields gives curvature_field's bits, radius by radius.
  for (int s = 0; s < scales; ++s) {
    const std::vector<double> single = curvature_field(b, h[s], maxdim, 1);
    int differ = 0;
    for (std::size_t v = 0; v < n; ++v) differ += kb[v * scales + s] != single[v];
    CHECK(differ == 0);
  }
  for (std::size_t v = 0; v < n; ++v) {
    const SurfacePoint sp = index.closest(b.points[v]);
    point[v] = {b.points[v], sp.point};
    for (int s = 0; s < scales; ++s) {
      k[(v * scales + s) * 2] = kb[v * scales + s];
      k[(v * scales + s) * 2 + 1] =
          matched_curvature(a, ka.data() + s, scales, sp.face, b.points[v], sp.point, Interpolation::reference);
    }
  }
  const WindowField field{&b, point.data(), k.data(), scales, rw.data()};
  Msdm2Scratch scratch;
  int larger = 0;
  for (int v = 0; v < int(n); v += 53) {
    double all[scales], one[scales];
    std::uint32_t all_n[scales], one_n[scales];
    msdm2_windows(field, v, 7u, scratch, all, all_n);
    for (int s = 0; s < scales; ++s) {
      msdm2_windows(field, v, 1u << s, scratch, one, one_n);
      CHECK(one[s] == all[s]);
      CHECK(one_n[s] == all_n[s]);
    }
    CHECK(all_n[0] <= all_n[2]);
    larger += all_n[0] < all_n[2];
  }
  CHECK(larger > 0);  // the larger windows hold more samples
}

TEST_CASE("isolated vertices are left out and never crash") {
  const Surface ref = noisy_sphere(0.0, 1);
  Mesh m = test::add_noise(test::make_sphere(1.0, 4), 0.01, 3);
  const Surface plain = Surface::from_mesh(m);
  m.add_vertex(Mesh::Point(0.1, 0.2, 0.0));  // inside the bounding box: maxdim unchanged
  const Surface with_isolated = Surface::from_mesh(m);
  const Msdm2Result a = msdm2(ref, plain, false), b = msdm2(ref, with_isolated, true);
  CHECK(b.forward.value == doctest::Approx(a.value).epsilon(1e-12));
  CHECK(b.forward.local.back() == 0.0);
  CHECK(std::isfinite(b.backward.value));
}

TEST_CASE("matched curvature: reference (Heron) and barycentric interpolation") {
  Mesh m;
  auto a = m.add_vertex({0, 0, 0}), b = m.add_vertex({1, 0, 0}), c = m.add_vertex({0, 1, 0});
  m.add_face(a, b, c);
  const Surface s = Surface::from_mesh(m);
  const std::vector<double> k = {1.0, 2.0, 4.0};
  // A point in the plane: both modes are barycentric interpolation.
  const Vec3 p(0.25, 0.25, 0.0);
  const double bary = 0.5 * 1.0 + 0.25 * 2.0 + 0.25 * 4.0;
  CHECK(matched_curvature(s, k, 0, p, p, Interpolation::barycentric) == doctest::Approx(bary));
  CHECK(matched_curvature(s, k, 0, p, p, Interpolation::reference) == doctest::Approx(bary));
  // Off the plane, the reference mode uses P itself: the areas of (P, x2, x3)...
  const Vec3 q(0.25, 0.25, 1.0);
  auto area = [](Vec3 x, Vec3 y, Vec3 z) { return 0.5 * (y - x).cross(z - x).norm(); };
  const Vec3 x1(0, 0, 0), x2(1, 0, 0), x3(0, 1, 0);
  const double A1 = area(q, x2, x3), A2 = area(q, x1, x3), A3 = area(q, x1, x2);
  CHECK(matched_curvature(s, k, 0, q, p, Interpolation::reference) ==
        doctest::Approx((A1 * 1.0 + A2 * 2.0 + A3 * 4.0) / (A1 + A2 + A3)));
  CHECK(matched_curvature(s, k, 0, q, p, Interpolation::barycentric) == doctest::Approx(bary));
}

#include "metric/fast_exp.h"
#include <random>

TEST_CASE("the windows' exp agrees with std::exp to a few ulp") {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-60.0, 0.0);
  double worst = 0;
  for (int i = 0; i < 200000; ++i) {
    const double x = i < 100 ? -i * 1e-3 : u(rng);
    worst = std::max(worst, std::fabs(exp_nonpositive(x) - std::exp(x)) / std::exp(x));
  }
  CHECK(worst < 1e-15);
  CHECK(exp_nonpositive(0.0) == 1.0);
  CHECK(exp_nonpositive(-800.0) == 0.0);
}

TEST_CASE("boundaries, several components and degenerate triangles are handled") {
  // Two spheres (two components) and an open grid (boundary) in one mesh, plus
  // a zero-area triangle.
  Mesh m = test::make_sphere(1.0, 3);
  test::append_moved(m, test::make_sphere(0.5, 3), Mesh::Point(3, 0, 0));
  test::append_moved(m, test::make_plane(2.0, 12), Mesh::Point(-4, -1, 0));
  auto a = m.add_vertex({0, 0, 5}), b = m.add_vertex({1, 0, 5}), c = m.add_vertex({2, 0, 5});
  m.add_face(a, b, c);
  const Surface ref = Surface::from_mesh(m);
  const Surface deg = Surface::from_mesh(test::add_noise(m, 0.01, 4));
  const Msdm2Result self = msdm2(ref, ref, true);
  CHECK(self.value < 1e-12);
  const Msdm2Result r = msdm2(ref, deg, true);
  CHECK(std::isfinite(r.value));
  CHECK(r.value > 0.0);
  for (double l : r.forward.local) CHECK(std::isfinite(l));
}

TEST_CASE("the steps' seconds are measured: each within the call's own time, both directions") {
  const Surface ref = noisy_sphere(0.0, 1, 5);
  const Surface deg = noisy_sphere(0.004, 3, 5);
  const auto t0 = std::chrono::steady_clock::now();
  const Msdm2Result r = msdm2(ref, deg, true);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (const Msdm2Direction* d : {&r.forward, &r.backward}) {
    const Msdm2Phases& p = d->phases;
    INFO("index " << p.index << " projection " << p.projection << " curvature " << p.curvature << " windows "
                  << p.windows << ", the call " << wall);
    // Every step takes time (a clock tick at least: the sphere has 10k vertices).
    CHECK(p.index > 0.0);
    CHECK(p.projection > 0.0);
    CHECK(p.curvature > 0.0);
    CHECK(p.windows > 0.0);
  }
  // Both directions' steps happen within the call, one after the other.
  CHECK(r.forward.phases.total() + r.backward.phases.total() <= wall);
}
