// Noise addition, Taubin smoothing and roughness regions (seed section 3.1.1).
#include "algorithms/distortions.h"

#include "metric/curvature.h"
#include "metric/flood.h"
#include "metric/parallel.h"
#include "metric/surface.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <numeric>

namespace msdm {

const char* region_name(Region region) {
  switch (region) {
    case Region::all: return "all";
    case Region::smooth: return "smooth";
    case Region::intermediate: return "intermediate";
    case Region::rough: return "rough";
  }
  return "all";
}

Region parse_region(const std::string& name) {
  for (Region r : {Region::all, Region::smooth, Region::intermediate, Region::rough})
    if (name == region_name(r)) return r;
  throw Error("unknown region '" + name + "' (all, smooth, intermediate or rough)");
}

std::vector<double> roughness(const Mesh& mesh, int threads) {
  const Surface s = Surface::from_mesh(mesh);
  const double maxdim = s.maxdim();
  const int n = static_cast<int>(s.vertex_count());
  double edge_sum = 0;
  std::size_t edges = 0;
  for (int v = 0; v < n; ++v)
    for (int k = s.adj_begin[v]; k < s.adj_end[v]; ++k) {
      edge_sum += (s.points[s.adj_target[k]] - s.points[v]).norm();
      ++edges;
    }
  const double edge = edges ? edge_sum / edges : 0.0;
  // Curvature field of both metrics (SPEC step 7), region radius 0.005 maxdim
  // (at least the mean edge length, so that coarse meshes get a ring).
  const std::vector<double> k = curvature_field(s, std::max(0.005 * maxdim, edge), maxdim, threads);
  const double r = std::max(0.015 * maxdim, 2.0 * edge), r2 = r * r;
  std::vector<double> out(n, 0.0);
#pragma omp parallel num_threads(resolve_threads(threads))
  {
    FloodScratch scratch;
#pragma omp for schedule(dynamic, 256)
    for (int v = 0; v < n; ++v) {
      if (s.isolated(v)) continue;
      // Window: the vertices reached from v through vertices within r of v
      // (geodesic-ish neighbourhood, as the MSDM window).
      const Vec3 o = s.points[v];
      double sum = k[v], sum2 = k[v] * k[v];
      int count = 1;
      flood_outward(s, v, scratch, [&](FloodWalk& walk, int, int, int q, const Vec3&, const Vec3&) {
        if ((s.points[q] - o).squaredNorm() > r2) return;
        if (walk.visit(q)) {
          sum += k[q];
          sum2 += k[q] * k[q];
          ++count;
        }
      });
      const double mean = sum / count;
      out[v] = std::max(0.0, sum2 / count - mean * mean);  // local variance of curvature
    }
  }
  return out;
}

std::vector<char> region_mask(const Mesh& mesh, Region region) {
  const std::size_t n = mesh.n_vertices();
  if (region == Region::all) return std::vector<char>(n, 1);
  const std::vector<double> rough = roughness(mesh);
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  // Ascending roughness, ties by index: a total order, so the terciles are
  // the same on every platform and thread count.
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return rough[a] != rough[b] ? rough[a] < rough[b] : a < b;
  });
  const std::size_t lo = n / 3, hi = (2 * n) / 3;
  const std::size_t begin = region == Region::smooth ? 0 : region == Region::intermediate ? lo : hi;
  const std::size_t end = region == Region::smooth ? lo : region == Region::intermediate ? hi : n;
  std::vector<char> mask(n, 0);
  for (std::size_t i = begin; i < end; ++i) mask[order[i]] = 1;
  return mask;
}

namespace {

void check_mask(const Mesh& mesh, const std::vector<char>* mask) {
  if (mask && mask->size() != mesh.n_vertices())
    throw Error("region mask has " + std::to_string(mask->size()) + " entries for a mesh of " +
                std::to_string(mesh.n_vertices()) + " vertices");
}

/// splitmix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mix.
std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// Uniform double in [0, 1) for stream `seed`, element `index`: the
/// counter-based splitmix64 output, 53 bits.
double uniform01(std::uint64_t seed, std::uint64_t index) {
  const std::uint64_t z = mix64(seed * 0x9E3779B97F4A7C15ull + (index + 1) * 0xD1B54A32D192ED03ull);
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

}  // namespace

void add_uniform_noise(Mesh& mesh, double amplitude, std::uint64_t seed, const std::vector<char>* mask) {
  if (!(amplitude >= 0.0) || !std::isfinite(amplitude))
    throw Error("noise amplitude must be a finite number >= 0");
  check_mask(mesh, mask);
  if (mesh.n_vertices() == 0) return;
  Mesh::Point lo = mesh.point(*mesh.vertices_begin()), hi = lo;
  for (auto v : mesh.vertices()) {
    lo.minimize(mesh.point(v));
    hi.maximize(mesh.point(v));
  }
  const Mesh::Point side = hi - lo;
  const double maxdim = std::max({side[0], side[1], side[2]});
  const double a = amplitude * maxdim;  // seed 3.1.1: maximum deviation relative to the largest bbox side
  for (auto v : mesh.vertices()) {
    const std::size_t i = v.idx();
    if (mask && !(*mask)[i]) continue;
    Mesh::Point& p = mesh.point(v);
    for (int c = 0; c < 3; ++c) p[c] += a * (2.0 * uniform01(seed, 3 * i + c) - 1.0);
  }
}

void taubin_smooth(Mesh& mesh, int iterations, const std::vector<char>* mask, double lambda, double mu) {
  if (iterations < 0) throw Error("Taubin iteration count must be >= 0");
  if (!std::isfinite(lambda) || !std::isfinite(mu)) throw Error("Taubin lambda and mu must be finite");
  check_mask(mesh, mask);
  const Surface s = Surface::from_mesh(mesh);  // for its adjacency (one neighbour list per vertex)
  const int n = static_cast<int>(s.vertex_count());
  std::vector<Vec3> p = s.points, next(n);
  auto step = [&](double factor) {
    // Jacobi update: every vertex reads the previous positions, so the result
    // does not depend on the order or the thread count.
#pragma omp parallel for schedule(static)
    for (int v = 0; v < n; ++v) {
      next[v] = p[v];
      if ((mask && !(*mask)[v]) || s.isolated(v)) continue;
      // The one-ring: every outgoing halfedge v -> q (boundary ones included).
      Vec3 sum = Vec3::Zero();
      const int b = s.adj_begin[v], e = s.adj_end[v];
      for (int k = b; k < e; ++k) sum += p[s.adj_target[k]];
      const Vec3 laplacian = sum / double(e - b) - p[v];  // umbrella operator L(p)
      next[v] = p[v] + factor * laplacian;                // Taubin 1995: p' = p + factor L(p)
    }
    std::swap(p, next);
  };
  for (int it = 0; it < iterations; ++it) {
    step(lambda);  // shrinking step
    step(mu);      // un-shrinking step (mu < -lambda)
  }
  for (auto v : mesh.vertices()) {
    const Vec3& q = p[v.idx()];
    mesh.set_point(v, Mesh::Point(q.x(), q.y(), q.z()));
  }
}

std::string Distortion::name() const {
  char buf[64];
  if (kind == Kind::noise) {
    // Four decimals (the corpus's 0.0010 ... 0.0040) where they name the
    // amplitude exactly; otherwise its shortest exact form (1e-05, 0.00125),
    // so that two amplitudes never share a name.
    std::snprintf(buf, sizeof buf, "noise_%s_%.4f", region_name(region), amplitude);
    for (int digits = 1; digits <= 17 && std::strtod(std::strrchr(buf, '_') + 1, nullptr) != amplitude; ++digits)
      std::snprintf(buf, sizeof buf, "noise_%s_%.*g", region_name(region), digits, amplitude);
  } else
    std::snprintf(buf, sizeof buf, "taubin_%s_%d", region_name(region), iterations);
  return buf;
}

std::vector<Distortion> seed_corpus() {
  std::vector<Distortion> out;
  for (Region r : {Region::all, Region::smooth, Region::intermediate, Region::rough})
    for (double a : {0.001, 0.002, 0.004}) out.push_back({Distortion::Kind::noise, r, a, 0});
  for (Region r : {Region::all, Region::intermediate, Region::rough})
    for (int it : {10, 30, 60}) out.push_back({Distortion::Kind::taubin, r, 0.0, it});
  return out;
}

void apply_distortion(Mesh& mesh, const Distortion& d, std::uint64_t seed) {
  const std::vector<char> mask = region_mask(mesh, d.region);
  const std::vector<char>* m = d.region == Region::all ? nullptr : &mask;
  if (d.kind == Distortion::Kind::noise)
    add_uniform_noise(mesh, d.amplitude, seed, m);
  else
    taubin_smooth(mesh, d.iterations, m);
}

}  // namespace msdm
