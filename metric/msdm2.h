// MSDM2 (Lavoue 2011, "A Multiscale Metric for 3D Mesh Visual Quality
// Assessment"), with the reference implementation's behaviour as SPEC
// "MSDM2 (2011) - reference behaviour" defines it.
#pragma once

#include "metric/closest_point.h"
#include "metric/flood.h"
#include "metric/surface.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace msdm {

/// How the reference curvature is carried to a projected point (SPEC MSDM2 step 2).
enum class Interpolation {
  reference,    ///< Heron areas of the triangles formed by P itself (reference implementation)
  barycentric,  ///< barycentric coordinates of the projection (continuous, tie-independent)
};

struct Msdm2Options {
  int scales = 3;  ///< scale s = 1..N uses h_s = 0.002 + 0.001 (s - 1) of maxdim
  Interpolation interpolation = Interpolation::reference;
  int threads = 0;  ///< <= 0: all cores; the result does not depend on it
};

/// Wall-clock seconds of the steps of one full evaluation (a profile, not
/// part of the result: no value depends on it).
struct Msdm2Phases {
  double index = 0.0;       ///< the windows' arrays set up, and the closest-point index over R built
  double projection = 0.0;  ///< the closest point on R of every vertex of D (step 1)
  double curvature = 0.0;   ///< D's and R's curvature fields and R's matched to D's vertices (step 2)
  double windows = 0.0;     ///< every window's statistics and scores, pooled (steps 2-3)
  double total() const { return index + projection + curvature + windows; }
};

/// One direction: the degraded mesh D's vertices against the reference R.
struct Msdm2Direction {
  double value = 0.0;          ///< (mean over non-isolated vertices of D of local^3)^(1/3)
  std::vector<double> local;   ///< per vertex of D: mean of the per-scale scores (0 when isolated)
  std::size_t samples = 0;     ///< window samples visited, all scales
  Msdm2Phases phases;          ///< msdm2_direction(): its steps' seconds
};

struct Msdm2Result {
  double value = 0.0;          ///< forward value, or the mean of both directions when symmetric
  Msdm2Direction forward;      ///< test -> reference (iterates the test mesh's vertices)
  Msdm2Direction backward;     ///< reference -> test; only when symmetric
  bool symmetric = false;
};

/// Radius factor h_s of scale s (1-based).
inline double msdm2_scale(int s) { return 0.002 + 0.001 * (s - 1); }

/// MSDM2 iterating D's vertices against R (SPEC).
Msdm2Direction msdm2_direction(const Surface& reference, const Surface& degraded, const Msdm2Options& options = {});

/// MSDM2 of `test` against `reference`; with `symmetric`, the mean of both
/// directions (SPEC MSDM2 step 4).
Msdm2Result msdm2(const Surface& reference, const Surface& test, bool symmetric, const Msdm2Options& options = {});

/// Curvature of R carried to a point P whose closest point on R lies in
/// triangle `tri` (SPEC MSDM2 step 2, "Matched curvature of P").
double matched_curvature(const Surface& reference, const std::vector<double>& k_reference, int tri,
                         const Vec3& p, const Vec3& projection, Interpolation mode);

/// matched_curvature with R's field read as k[v * stride] (a field of several
/// scales, interleaved).
double matched_curvature(const Surface& reference, const double* k_reference, int stride, int tri, const Vec3& p,
                         const Vec3& projection, Interpolation mode);

/// What a window reads of a vertex besides its curvatures: its position on
/// the surface the windows walk, and its closest point on the other mesh.
struct WindowPoint {
  Vec3 p;
  Vec3 proj;
};

/// The windows' view of the surface W they walk (D forward, R backward): W's
/// rings, each vertex's point, and per vertex and scale s the curvature of W
/// and the matched curvature of the other mesh, k[v * 2 scales + 2 s] and
/// k[v * 2 scales + 2 s + 1]; rw[s], the window radius of scale s, increases
/// with s.
struct WindowField {
  const Surface* rings = nullptr;
  const WindowPoint* point = nullptr;
  const double* k = nullptr;
  int scales = 0;
  const double* rw = nullptr;
};

/// The samples of one window, a column per quantity (curvature of W, matched
/// curvature, their weights). Grows by doubling: no allocation once warm.
struct WindowSamples {
  std::vector<double> k1, k2, w1, w2;
  std::size_t n = 0;
  void push(double a, double b, double c, double d) {
    if (n == k1.size()) {
      const std::size_t m = n < 128 ? 256 : 2 * n;
      k1.resize(m);
      k2.resize(m);
      w1.resize(m);
      w2.resize(m);
    }
    k1[n] = a;
    k2[n] = b;
    w1[n] = c;
    w2[n] = d;
    ++n;
  }
};

/// Per-thread buffers of the windows (reused, no allocation once warm).
struct Msdm2Scratch {
  FloodScratch flood;
  WindowSamples samples[kFloodRegions];
};

/// Local scores of vertex v (SPEC MSDM2 step 2) at the scales whose bit is set
/// in `mask`: for each, the window of radius rw[s] walked on W, Gaussian
/// weights of sigma rw[s] / 2, and (L + C + 0.5 S) / 2.5, in score[s]; its
/// number of samples in samples[s]. The windows are nested: one walk serves
/// kFloodRegions scales (flood_nested), and each scale gets the samples of its
/// own walk in its own order. v must not be isolated.
void msdm2_windows(const WindowField& field, int v, std::uint64_t mask, Msdm2Scratch& scratch, double* score,
                   std::uint32_t* samples);

}  // namespace msdm
