#include "metric/curvature.h"

#include "metric/mesh.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cfloat>
#include <cmath>

namespace msdm {

namespace {

/// SPEC curvature step 2: clip e (from p) to the sphere (o, r). Returns the
/// factor that scales e and whether the edge counts as clipped.
struct Clip {
  double t;
  bool clipped;
};
/// `dq` is |w + e|^2, |q - o|^2 as the flood computes it.
inline Clip clip_to_sphere(double r2, const Vec3& w, const Vec3& e, double dq) {
  // q well inside the sphere: the larger root is certainly >= 1 (see
  // msdm2.cpp's window clip), no need to solve the quadratic.
  if (dq < r2 * (1.0 - 1e-9)) return {1.0, false};
  const double a = e.dot(e);
  if (a < DBL_EPSILON) return {1.0, false};
  const double b = 2.0 * e.dot(w);
  const double c = w.dot(w) - r2;
  const double disc = b * b - 4.0 * a * c;
  if (disc < 0.0) return {1.0, true};
  const double t = (-b + std::sqrt(disc)) / (2.0 * a);  // larger root of |p - o + t e| = r
  if (t >= 1.0) return {1.0, false};
  return {t, true};
}

/// Steps 5-6: the principal curvatures of a region's tensor.
PrincipalCurvatures principal_from_tensor(Eigen::Matrix3d tensor, double r) {
  tensor /= M_PI * r * r;  // step 5

  // Step 6: eigenvalues sorted by decreasing absolute value.
  double l[3];
  if (tensor(0, 1) == 0.0 && tensor(0, 2) == 0.0 && tensor(1, 2) == 0.0) {
    l[0] = tensor(0, 0);
    l[1] = tensor(1, 1);
    l[2] = tensor(2, 2);
  } else {
    // Closed form (trigonometric) eigenvalues: 4x faster than the iterative
    // solver. Its error is ~1e-14 of the tensor's norm, up to ~5e-9 where
    // kmax and kmin nearly coincide, and there kmax + |kmin| (all the metrics
    // use) is the trace less the well-separated normal eigenvalue, accurate.
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    solver.computeDirect(tensor, Eigen::EigenvaluesOnly);
    const auto& ev = solver.eigenvalues();
    l[0] = ev(0);
    l[1] = ev(1);
    l[2] = ev(2);
  }
  auto by_abs = [](double x, double y) { return std::fabs(x) > std::fabs(y); };
  if (by_abs(l[1], l[0])) std::swap(l[0], l[1]);
  if (by_abs(l[2], l[1])) std::swap(l[1], l[2]);
  if (by_abs(l[1], l[0])) std::swap(l[0], l[1]);
  PrincipalCurvatures c;
  if (l[0] > 0) {
    c.kmax = l[0];
    c.kmin = l[1];
  } else {
    c.kmax = -l[0];
    c.kmin = -l[1];
  }
  return c;
}

}  // namespace

void vertex_curvatures(const Surface& s, int o, const double* r, int count, FloodScratch& scratch,
                       PrincipalCurvatures* out) {
  for (int j0 = 0; j0 < count; j0 += kFloodRegions) {  // at most kFloodRegions radii per walk
    const int m = std::min(kFloodRegions, count - j0);
    if (s.isolated(o)) {
      for (int j = 0; j < m; ++j) out[j0 + j] = {};
      continue;
    }
    double r2[kFloodRegions];
    // Each radius's tensor, its lower triangle only (xx, yx, zx, yy, zy, zz):
    // the tensor is symmetric and the eigenvalues read the lower triangle
    // alone, so a third fewer loads and stores per edge and scale.
    double lower[kFloodRegions][6];
    for (int j = 0; j < m; ++j) {
      r2[j] = r[j0 + j] * r[j0 + j];
      std::fill(lower[j], lower[j] + 6, 0.0);
    }
    // The regions of the radii are nested: one walk serves them all.
    flood_nested(
        s, o, (1u << m) - 1, scratch, [&s](int i) -> const Vec3& { return s.points[i]; },
        [&](int, int k, int, const Vec3& e, const Vec3& w, unsigned bits, unsigned) {
          const double dq = (w + e).squaredNorm();
          const double beta = s.adj_beta[k];
          unsigned enter = 0;
          for (unsigned b = bits; b != 0; b &= b - 1) {
            const int j = __builtin_ctz(b);
            const Clip clip = clip_to_sphere(r2[j], w, e, dq);
            if (beta != 0.0) {
              // Step 3: add (beta / |e|) e e^T for the clipped e. beta was
              // computed with the unclipped e; a clip factor t scales
              // (n1 x n2) . e / |e| by sign(t).
              const Vec3 ec = clip.t * e;
              const double len = ec.norm();
              if (len > 0.0) {
                const double f = (clip.t < 0.0 ? -beta : beta) / len;
                // f e e^T, entry (i, k) made as (f e_i) e_k (as Eigen's f * (e * e^T) does).
                const double fx = f * ec.x(), fy = f * ec.y(), fz = f * ec.z();
                double* t = lower[j];
                t[0] += fx * ec.x();
                t[1] += fy * ec.x();
                t[2] += fz * ec.x();
                t[3] += fy * ec.y();
                t[4] += fz * ec.y();
                t[5] += fz * ec.z();
              }
            }
            if (!clip.clipped) enter |= 1u << j;  // step 4
          }
          return enter;
        });
    for (int j = 0; j < m; ++j) {
      const double* t = lower[j];
      Eigen::Matrix3d tensor;
      tensor << t[0], t[1], t[2], t[1], t[3], t[4], t[2], t[4], t[5];
      out[j0 + j] = principal_from_tensor(tensor, r[j0 + j]);
    }
  }
}

PrincipalCurvatures vertex_curvature(const Surface& s, int o, double r, FloodScratch& scratch) {
  PrincipalCurvatures c;
  vertex_curvatures(s, o, &r, 1, scratch, &c);
  return c;
}

std::vector<PrincipalCurvatures> principal_curvatures(const Surface& s, double r, int threads) {
  check_locality(s, "curvature: the mesh");
  const int n = int(s.vertex_count());
  std::vector<PrincipalCurvatures> out(n);
#pragma omp parallel num_threads(resolve_threads(threads))
  {
    FloodScratch scratch;
#pragma omp for schedule(dynamic, 512)
    for (int i = 0; i < n; ++i) {
      const int v = s.vertex_in_locality_order(i);
      out[v] = vertex_curvature(s, v, r, scratch);
    }
  }
  return out;
}

std::vector<double> curvature_field(const Surface& s, double r, double maxdim, int threads) {
  const std::vector<PrincipalCurvatures> c = principal_curvatures(s, r, threads);
  std::vector<double> out(c.size());
  for (std::size_t v = 0; v < c.size(); ++v) out[v] = curvature_scalar(c[v], maxdim);
  return out;
}

void curvature_fields(const Surface& s, const std::vector<double>& radii, double maxdim, int threads, double* out,
                      std::size_t vertex_stride, std::size_t radius_stride) {
  const int count = int(radii.size());
  for (int j = 1; j < count; ++j)
    if (!(radii[j] > radii[j - 1])) throw Error("curvature_fields: the radii must increase");
  if (count == 0) return;
  check_locality(s, "curvature: the mesh");
  const int n = int(s.vertex_count());
#pragma omp parallel num_threads(resolve_threads(threads))
  {
    FloodScratch scratch;
    std::vector<PrincipalCurvatures> c(count);
#pragma omp for schedule(dynamic, 512)
    for (int i = 0; i < n; ++i) {
      const int v = s.vertex_in_locality_order(i);
      vertex_curvatures(s, v, radii.data(), count, scratch, c.data());
      for (int j = 0; j < count; ++j) out[v * vertex_stride + j * radius_stride] = curvature_scalar(c[j], maxdim);
    }
  }
}

std::vector<double> curvature_fields(const Surface& s, const std::vector<double>& radii, double maxdim,
                                     int threads) {
  std::vector<double> out(s.vertex_count() * radii.size());
  curvature_fields(s, radii, maxdim, threads, out.data(), radii.size(), 1);
  return out;
}

}  // namespace msdm
