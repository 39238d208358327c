#include "metric/msdm2.h"

#include "metric/curvature.h"
#include "metric/msdm2_tracker.h"
#include "metric/fast_exp.h"
#include "metric/structure_terms.h"

#include <algorithm>
#include <cmath>

namespace msdm {

namespace {

/// Window clip of the reference implementation (SPEC MSDM2 step 2, "Window
/// clip quirks"). Returns the clip fraction t and whether the edge counts as
/// clipped.
struct WindowClip {
  double t;
  bool clipped;
};
/// `dq` is |w + e|^2, |q - o|^2 as the flood computes it (shared by the scales).
inline WindowClip clip_window(double r2, const Vec3& w, const Vec3& e, double dq) {
  // q well inside the sphere: the larger root is certainly >= 1 (no
  // cancellation there), so the quadratic need not be solved. The margin
  // keeps the decision identical to the reference's at the boundary.
  if (dq < r2 * (1.0 - 1e-9)) return {1.0, false};
  const double a = e.dot(e);
  if (a == 0.0) return {1.0, true};  // zero-length edge: clipped, not shortened
  const double b = 2.0 * e.dot(w);
  const double c = w.dot(w) - r2;
  const double disc = b * b - 4.0 * a * c;
  if (disc < 0.0) return {1.0, true};
  double t = (-b + std::sqrt(disc)) / (2.0 * a);
  if (t < 0.0) return {1.0, true};
  if (t >= 1.0) return {1.0, false};  // q inside the sphere
  if (t < 1e-16) t = 0.01;
  return {t, true};
}

/// Heron area from squared side lengths' roots; a negative value under the
/// root counts as 0 (SPEC).
inline double heron(double a, double b, double c) {
  const double s = (a + b + c) / 2.0;
  const double q = s * (s - a) * (s - b) * (s - c);
  return q > 0.0 ? std::sqrt(q) : 0.0;
}

}  // namespace

double matched_curvature(const Surface& r, const double* k, int stride, int tri, const Vec3& p,
                         const Vec3& projection, Interpolation mode) {
  const auto& t = r.triangles[tri];
  const Vec3 &x1 = r.points[t[0]], &x2 = r.points[t[1]], &x3 = r.points[t[2]];
  const double c1 = k[std::size_t(t[0]) * stride], c2 = k[std::size_t(t[1]) * stride],
               c3 = k[std::size_t(t[2]) * stride];
  double a1, a2, a3;
  if (mode == Interpolation::reference) {
    // A_i: Heron area of the triangle formed by P and the two vertices other than x_i.
    const double l1 = (x3 - x2).norm(), l2 = (x1 - x3).norm(), l3 = (x1 - x2).norm();
    const double t1 = (x1 - p).norm(), t2 = (x2 - p).norm(), t3 = (x3 - p).norm();
    a1 = heron(l1, t2, t3);
    a2 = heron(l2, t1, t3);
    a3 = heron(l3, t1, t2);
  } else {
    // Barycentric coordinates of the projection: sub-triangle areas in the
    // triangle's plane, signed along its normal (the projection lies inside,
    // so all are >= 0 up to rounding).
    const Vec3 n = (x2 - x1).cross(x3 - x1);
    a1 = std::max(0.0, (x2 - projection).cross(x3 - projection).dot(n));
    a2 = std::max(0.0, (x3 - projection).cross(x1 - projection).dot(n));
    a3 = std::max(0.0, (x1 - projection).cross(x2 - projection).dot(n));
  }
  const double sum = a1 + a2 + a3;
  if (!(sum > 0.0)) return (c1 + c2 + c3) / 3.0;
  // A point on a vertex (the other two areas exactly 0): that vertex's value,
  // which the weighted mean is; (a1 c1) / a1 may round off by an ulp, which
  // made a mesh's distance to itself 1e-17 instead of 0 (SPEC: 0).
  if (a2 == 0.0 && a3 == 0.0) return c1;
  if (a1 == 0.0 && a3 == 0.0) return c2;
  if (a1 == 0.0 && a2 == 0.0) return c3;
  return (a1 * c1 + a2 * c2 + a3 * c3) / sum;
}

double matched_curvature(const Surface& r, const std::vector<double>& k, int tri, const Vec3& p,
                         const Vec3& projection, Interpolation mode) {
  return matched_curvature(r, k.data(), 1, tri, p, projection, mode);
}

namespace {

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__SANITIZE_ADDRESS__)
// An AVX2 copy chosen at run time where the processor has it. No FMA: the same
// roundings as the baseline copy, so the results do not depend on the machine.
#define MSDM_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define MSDM_VECTOR_CLONES
#endif

/// x[i] <- exp(-x[i] c) for i < n: the Gaussian weights from the squared
/// distances (exp_nonpositive, vectorised by the compiler).
MSDM_VECTOR_CLONES void gaussian_weights(double* __restrict x, std::size_t n, double c) {
  const double* table = detail::exp2_fractions().data();
  for (std::size_t i = 0; i < n; ++i) x[i] = exp_nonpositive(-x[i] * c, table);
}

/// Local score of one scale from its samples (SPEC MSDM2 step 2): weighted
/// means and deviations of both sides, the covariance normalised by the w1
/// sum, and (L + C + 0.5 S) / 2.5. Two passes over the samples, in order.
double window_score(const WindowSamples& c) {
  const std::size_t n = c.n;
  const double *k1 = c.k1.data(), *k2 = c.k2.data(), *w1 = c.w1.data(), *w2 = c.w2.data();
  double sw1 = 0, sw2 = 0, m1 = 0, m2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sw1 += w1[i];
    sw2 += w2[i];
    m1 += w1[i] * k1[i];
    m2 += w2[i] * k2[i];
  }
  m1 /= sw1;
  m2 /= sw2;
  double v1 = 0, v2 = 0, cov = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double d1 = k1[i] - m1, d2 = k2[i] - m2;
    v1 += w1[i] * d1 * d1;
    v2 += w2[i] * d2 * d2;
    cov += w2[i] * d1 * d2;
  }
  WindowStats st;
  st.mu_x = m1;
  st.mu_y = m2;
  st.var_x = v1 / sw1;
  st.var_y = v2 / sw2;
  st.sigma_xy = cov / sw1;  // normalised by the w1 sum: a quirk of the reference code (SPEC)
  const StructureTerms t = structure_terms(st);
  return (t.L + t.C + 0.5 * t.S) / 2.5;  // MSDM2 local score of one scale
}

}  // namespace

void msdm2_windows(const WindowField& f, int v, std::uint64_t mask, Msdm2Scratch& sc, double* score,
                   std::uint32_t* samples) {
  const WindowPoint* x = f.point;
  const int stride = 2 * f.scales;
  const Vec3 o = x[v].p;
  const Vec3 om = x[v].proj;
  for (int s0 = 0; s0 < f.scales; s0 += kFloodRegions) {
    const unsigned bits0 = unsigned((mask >> s0) & ((1u << kFloodRegions) - 1));
    if (bits0 == 0) continue;
    // This walk's scales s0 + j, j a bit of bits0: radii, and the "well
    // inside" bound of clip_window.
    double r2[kFloodRegions], inside[kFloodRegions];
    const double* k0 = f.k + 2 * s0;  // vertex i, scale s0 + j: k0[i * stride + 2 j] (W), + 1 (matched)
    // Each scale's columns held as plain pointers and counts during the walk
    // (WindowSamples::push re-reads its vector's size at every sample).
    struct Columns {
      double *k1, *k2, *w1, *w2;
      std::size_t n, cap;
    } col[kFloodRegions];
    auto bind = [&](int j) {
      WindowSamples& c = sc.samples[j];
      col[j] = {c.k1.data(), c.k2.data(), c.w1.data(), c.w2.data(), c.n, c.k1.size()};
    };
    auto put = [&](int j, double a, double b, double c, double d) {
      Columns& o = col[j];
      if (o.n == o.cap) {  // full: WindowSamples grows it
        sc.samples[j].n = o.n;
        sc.samples[j].push(a, b, c, d);
        bind(j);
        return;
      }
      o.k1[o.n] = a;
      o.k2[o.n] = b;
      o.w1[o.n] = c;
      o.w2[o.n] = d;
      ++o.n;
    };
    for (unsigned b = bits0; b != 0; b &= b - 1) {
      const int j = __builtin_ctz(b);
      r2[j] = f.rw[s0 + j] * f.rw[s0 + j];
      inside[j] = r2[j] * (1.0 - 1e-9);
      sc.samples[j].n = 0;
      const double* kv = k0 + std::size_t(v) * stride + 2 * j;
      sc.samples[j].push(kv[0], kv[1], 0.0, 0.0);  // the centre, at distance 0 on both sides (weight 1)
      bind(j);
    }
    // The samples' weights first hold squared distances (to P on W's side,
    // to P's projection on the other); they become Gaussian weights below.
    flood_nested(
        *f.rings, v, bits0, sc.flood, [x](int i) -> const Vec3& { return x[i].p; },
        [&](int p, int, int q, const Vec3& e, const Vec3& w, unsigned bits, unsigned reached) {
          const double dq = (w + e).squaredNorm();
          const double* kp = k0 + std::size_t(p) * stride;
          const double* kq = k0 + std::size_t(q) * stride;
          unsigned enter = 0;
          if (dq < inside[__builtin_ctz(bits)]) {
            // q well inside the smallest sphere of `bits`, so inside all of
            // them: clip_window's first test, for every scale at once.
            enter = bits;
          } else {
            for (unsigned b = bits; b != 0; b &= b - 1) {
              const int j = __builtin_ctz(b);
              const WindowClip clip = clip_window(r2[j], w, e, dq);
              if (!clip.clipped) {
                enter |= 1u << j;
                continue;
              }
              // An edge that leaves the sphere: one sample at the clip point,
              // curvature interpolated by the clip fraction, paired with
              // p1m + t (p2m - p1m) (paper eq. 9).
              const double t = clip.t;
              const Vec3 p2 = x[p].proj + t * (x[q].proj - x[p].proj);
              put(j, (1.0 - t) * kp[2 * j] + t * kq[2 * j], (1.0 - t) * kp[2 * j + 1] + t * kq[2 * j + 1],
                  (x[p].p + t * e - o).squaredNorm(), (p2 - om).squaredNorm());
            }
          }
          const unsigned fresh = enter & ~reached;  // newly reached vertex
          if (fresh) {
            const double d1 = (x[q].p - o).squaredNorm(), d2 = (x[q].proj - om).squaredNorm();
            for (unsigned b = fresh; b != 0; b &= b - 1) {
              const int j = __builtin_ctz(b);
              put(j, kq[2 * j], kq[2 * j + 1], d1, d2);
            }
          }
          return enter;
        });
    for (unsigned b = bits0; b != 0; b &= b - 1) {
      const int j = __builtin_ctz(b);
      WindowSamples& c = sc.samples[j];
      c.n = col[j].n;
      const double inv2s2 = 1.0 / (2.0 * (f.rw[s0 + j] / 2.0) * (f.rw[s0 + j] / 2.0));  // Gaussian of sigma rw / 2
      gaussian_weights(c.w1.data() + 1, c.n - 1, inv2s2);
      gaussian_weights(c.w2.data() + 1, c.n - 1, inv2s2);
      c.w1[0] = c.w2[0] = 1.0;  // the centre's weights are exactly 1
      score[s0 + j] = window_score(c);
      samples[s0 + j] = std::uint32_t(c.n);
    }
  }
}

Msdm2Direction msdm2_direction(const Surface& r, const Surface& d, const Msdm2Options& options) {
  // The incremental tracker with every vertex dirty, in its one-shot mode
  // (no state kept for updates, smallest memory): one copy of the formulas.
  return Msdm2Tracker(r, d, options, false).result();
}

Msdm2Result msdm2(const Surface& reference, const Surface& test, bool symmetric, const Msdm2Options& options) {
  Msdm2Result res;
  res.symmetric = symmetric;
  res.forward = msdm2_direction(reference, test, options);
  res.value = res.forward.value;
  if (symmetric) {
    res.backward = msdm2_direction(test, reference, options);
    res.value = 0.5 * (res.forward.value + res.backward.value);
  }
  return res;
}

}  // namespace msdm
