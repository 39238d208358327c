// Geometric baselines: surface-sampled Hausdorff distances, vertex RMS and the
// Karni-Gotsman geometric Laplacian distance.
#include "metric/baselines.h"

#include "metric/closest_point.h"
#include "metric/parallel.h"

#include <Eigen/Geometry>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace msdm {

namespace {

// ------------------------------------------------------------ sampling

// Counter-based random numbers (SplitMix64 finaliser): sample k of face f is a
// pure function of (seed, f, k), so the samples do not depend on the order in
// which threads produce them.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

double unit(std::uint64_t seed, std::uint64_t a, std::uint64_t b) {
  const std::uint64_t h = mix(mix(mix(seed) ^ a) ^ b);
  return double(h >> 11) * 0x1.0p-53;  // [0, 1)
}

// Partial sums of one fixed block of samples. Blocks are fixed by the data,
// not by the threads, and are combined in block order: the totals are the
// same for any thread count.
struct Accumulator {
  double max = 0.0, sum = 0.0, sum2 = 0.0;
  std::size_t count = 0;
  void add(double d) {
    max = std::max(max, d);
    sum += d;
    sum2 += d * d;
    ++count;
  }
  void add(const Accumulator& o) {
    max = std::max(max, o.max);
    sum += o.sum;
    sum2 += o.sum2;
    count += o.count;
  }
};

double triangle_area(const Surface& s, int f) {
  const auto& t = s.triangles[f];
  return 0.5 * (s.points[t[1]] - s.points[t[0]]).cross(s.points[t[2]] - s.points[t[0]]).norm();
}

// Distances from the samples of `sampled` to the surface behind `target`:
// every vertex used by a triangle, plus `extra` points spread over the faces
// in proportion to their area. The count of face f is fixed by systematic
// sampling of the cumulative area (one random offset), which gives each face
// floor or ceil of its share; inside the face, the points are uniform
// (barycentric (1 - sqrt r1, sqrt r1 (1 - r2), sqrt r1 r2)).
Accumulator sample_distances(const Surface& sampled, const ClosestPointIndex& target, const SamplingOptions& options) {
  const int nv = int(sampled.vertex_count());
  const int nf = int(sampled.face_count());
  const int threads = resolve_threads(options.threads);
  constexpr int kBlock = 2048;

  std::vector<char> used(nv, 0);
  for (const auto& t : sampled.triangles)
    for (int v : t) used[v] = 1;
  std::size_t used_count = 0;
  for (char u : used) used_count += u;

  std::vector<double> cumulative(nf + 1, 0.0);
  for (int f = 0; f < nf; ++f) cumulative[f + 1] = cumulative[f] + triangle_area(sampled, f);
  const double area = cumulative[nf];

  double extra = 0.0;
  if (options.density > 0.0) {
    const double d = sampled.bbox.diagonal();
    if (d > 0.0) extra = std::round(options.density * area / (d * d));
  } else {
    // Metro's default, 10 samples per face in total, the vertices included.
    extra = std::max(0.0, 10.0 * nf - double(used_count));
  }
  if (!(area > 0.0)) extra = 0.0;  // only degenerate faces: the vertices are the surface
  const double offset = unit(options.seed, ~0ULL, 0);
  auto face_start = [&](int f) {  // number of area samples on faces before f
    return std::floor(extra * (cumulative[f] / area) + offset);
  };

  Accumulator total;
  const int vertex_blocks = (nv + kBlock - 1) / kBlock;
  std::vector<Accumulator> vertex_part(vertex_blocks);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1)
  for (int b = 0; b < vertex_blocks; ++b)
    for (int v = b * kBlock; v < std::min(nv, (b + 1) * kBlock); ++v)
      if (used[v]) vertex_part[b].add(target.closest(sampled.points[v]).distance);
  for (const auto& part : vertex_part) total.add(part);

  if (extra > 0.0) {
    const int face_blocks = (nf + kBlock - 1) / kBlock;
    std::vector<Accumulator> face_part(face_blocks);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1)
    for (int b = 0; b < face_blocks; ++b)
      for (int f = b * kBlock; f < std::min(nf, (b + 1) * kBlock); ++f) {
        const long long count = (long long)(face_start(f + 1) - face_start(f));
        const auto& t = sampled.triangles[f];
        const Vec3 &a = sampled.points[t[0]], &p1 = sampled.points[t[1]], &p2 = sampled.points[t[2]];
        for (long long k = 0; k < count; ++k) {
          const double s = std::sqrt(unit(options.seed, std::uint64_t(f), 2 * std::uint64_t(k)));
          const double r = unit(options.seed, std::uint64_t(f), 2 * std::uint64_t(k) + 1);
          const Vec3 p = (1.0 - s) * a + (s * (1.0 - r)) * p1 + (s * r) * p2;
          face_part[b].add(target.closest(p).distance);
        }
      }
    for (const auto& part : face_part) total.add(part);
  }
  return total;
}

DistanceStats relative_stats(const Accumulator& acc, double diagonal) {
  DistanceStats s;
  s.samples = acc.count;
  if (acc.count == 0) return s;
  s.max = acc.max / diagonal;
  s.mean = acc.sum / double(acc.count) / diagonal;
  s.rms = std::sqrt(acc.sum2 / double(acc.count)) / diagonal;
  return s;
}

double reference_diagonal(const Surface& reference, const char* what) {
  const double d = reference.bbox.diagonal();
  if (!(d > 0.0) || !std::isfinite(d))
    throw Error(std::string(what) + ": the reference has a zero or non-finite bounding-box diagonal");
  return d;
}

void require_same_vertex_count(const Surface& reference, const Surface& test, const char* what) {
  if (reference.vertex_count() != test.vertex_count())
    throw Error(std::string(what) + ": the meshes must have the same vertices (reference has " +
                std::to_string(reference.vertex_count()) + ", test has " + std::to_string(test.vertex_count()) +
                "); use hausdorff or MSDM2 for meshes of different connectivity");
}

bool used_in(const Surface& reference, const Surface& test, int v) { return !reference.isolated(v) && !test.isolated(v); }

}  // namespace

HausdorffResult hausdorff(const Surface& reference, const Surface& test, const SamplingOptions& options) {
  const double diagonal = reference_diagonal(reference, "hausdorff");
  if (reference.face_count() == 0) throw Error("hausdorff: the reference has no triangle");
  if (test.face_count() == 0) throw Error("hausdorff: the test mesh has no triangle");
  const ClosestPointIndex reference_index(reference, options.threads);
  const ClosestPointIndex test_index(test, options.threads);

  const Accumulator forward = sample_distances(test, reference_index, options);
  const Accumulator backward = sample_distances(reference, test_index, options);

  HausdorffResult r;
  r.forward = relative_stats(forward, diagonal);
  r.backward = relative_stats(backward, diagonal);
  // As MESH (Aspert et al. 2002) reports the symmetric distance: the larger
  // of the two one-sided values, statistic by statistic. `samples` is the
  // total of both directions.
  r.symmetric.max = std::max(r.forward.max, r.backward.max);
  r.symmetric.mean = std::max(r.forward.mean, r.backward.mean);
  r.symmetric.rms = std::max(r.forward.rms, r.backward.rms);
  r.symmetric.samples = r.forward.samples + r.backward.samples;
  return r;
}

double vertex_rms(const Surface& reference, const Surface& test) {
  require_same_vertex_count(reference, test, "vertex_rms");
  const double diagonal = reference_diagonal(reference, "vertex_rms");
  double sum2 = 0.0;
  std::size_t n = 0;
  for (int v = 0; v < int(reference.vertex_count()); ++v) {
    if (!used_in(reference, test, v)) continue;  // isolated vertices are left out
    sum2 += (reference.points[v] - test.points[v]).squaredNorm();
    ++n;
  }
  if (n == 0) return 0.0;
  return std::sqrt(sum2 / double(n)) / diagonal;
}

namespace {

// Seed paper eq. 2 (Karni & Gotsman 2000): GL(v_i) = v_i - sum_j l_ij^-1 v_j /
// sum_j l_ij^-1 over the 1-ring, l_ij the edge lengths. A zero-length edge
// would weigh infinitely: it is skipped; a vertex left with no neighbour
// (isolated, or all its edges of zero length) gets GL = 0.
std::vector<Vec3> geometric_laplacian(const Surface& s) {
  const int nv = int(s.vertex_count());
  std::vector<Vec3> gl(nv, Vec3::Zero());
  for (int v = 0; v < nv; ++v) {
    Vec3 weighted = Vec3::Zero();
    double weights = 0.0;
    for (int k = s.adj_begin[v]; k < s.adj_end[v]; ++k) {
      const Vec3& q = s.points[s.adj_target[k]];
      const double len = (q - s.points[v]).norm();
      if (!(len > 0.0)) continue;
      const double w = 1.0 / len;
      if (!std::isfinite(w)) continue;  // subnormal length
      weighted += w * q;
      weights += w;
    }
    if (weights > 0.0) gl[v] = s.points[v] - weighted / weights;
  }
  return gl;
}

}  // namespace

double gld(const Surface& reference, const Surface& test) {
  require_same_vertex_count(reference, test, "gld");
  if (reference.triangles != test.triangles)
    throw Error("gld: the meshes must have the same connectivity (same triangles in the same order); "
                "use hausdorff or MSDM2 for meshes of different connectivity");
  // Seed paper eq. 3, Karni & Gotsman's (2000) "visual" metric:
  //   GL1 = 1/(2n) * ( ||v - v'|| + ||GL(v) - GL(v')|| ),
  // with v, v' the n x 3 arrays of all vertex positions and ||.|| the L2
  // (Frobenius) norm of such an array: the square root of the sum of squared
  // per-vertex distances. Karni & Gotsman define the metric on the geometry
  // vectors v and GL(v) of the whole mesh, hence one norm per array rather
  // than a sum of per-vertex norms (that reading would be up to sqrt(n)
  // larger). Absolute units, as in the papers: no bounding-box normalisation.
  // n counts the non-isolated vertices, the only ones that enter the sums
  // (SPEC: isolated vertices stay out of every pooled mean).
  const std::vector<Vec3> gl_ref = geometric_laplacian(reference);
  const std::vector<Vec3> gl_test = geometric_laplacian(test);
  double geometry2 = 0.0, laplacian2 = 0.0;
  std::size_t n = 0;
  for (int v = 0; v < int(reference.vertex_count()); ++v) {
    if (!used_in(reference, test, v)) continue;
    geometry2 += (reference.points[v] - test.points[v]).squaredNorm();
    laplacian2 += (gl_ref[v] - gl_test[v]).squaredNorm();
    ++n;
  }
  if (n == 0) return 0.0;
  return (std::sqrt(geometry2) + std::sqrt(laplacian2)) / (2.0 * double(n));
}

}  // namespace msdm
