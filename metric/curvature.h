// Principal curvatures by the normal cycle over a clipped geodesic region
// (Cohen-Steiner & Morvan 2003, averaged as in Alliez et al. 2003), exactly as
// SPEC "Curvature" defines it.
#pragma once

#include "metric/flood.h"
#include "metric/parallel.h"
#include "metric/surface.h"

#include <vector>

namespace msdm {

struct PrincipalCurvatures {
  double kmax = 0.0;  ///< SPEC step 6: |l0|
  double kmin = 0.0;  ///< SPEC step 6: l1 with the sign that makes kmax positive
};

/// Curvatures of vertex o over the sphere of radius r around it (SPEC steps
/// 1-6). An isolated vertex gets 0.
PrincipalCurvatures vertex_curvature(const Surface& s, int o, double r, FloodScratch& scratch);

/// vertex_curvature of o for the radii r[0] < ... < r[count - 1], in one walk
/// per kFloodRegions radii (their regions are nested, flood_nested): out[j] is
/// bit for bit vertex_curvature(s, o, r[j]).
void vertex_curvatures(const Surface& s, int o, const double* r, int count, FloodScratch& scratch,
                       PrincipalCurvatures* out);

/// vertex_curvature for every vertex, in parallel (threads <= 0: all cores).
std::vector<PrincipalCurvatures> principal_curvatures(const Surface& s, double r, int threads = 0);

/// The scalar field of both metrics (SPEC step 7):
/// k(v) = (kmax * maxdim + |kmin * maxdim|) / 2.
inline double curvature_scalar(const PrincipalCurvatures& c, double maxdim) {
  const double kmin = c.kmin * maxdim;
  return (c.kmax * maxdim + (kmin < 0 ? -kmin : kmin)) / 2.0;
}

/// k(v) for every vertex with region radius r.
std::vector<double> curvature_field(const Surface& s, double r, double maxdim, int threads = 0);

/// curvature_field for increasing radii at once (vertex_curvatures), the same
/// values bit for bit: out[v * radii.size() + j] is k(v) with radius radii[j].
/// Throws Error unless the radii increase.
std::vector<double> curvature_fields(const Surface& s, const std::vector<double>& radii, double maxdim,
                                     int threads = 0);
/// The same into out[v * vertex_stride + j * radius_stride] (a layout of the
/// caller's, no temporary).
void curvature_fields(const Surface& s, const std::vector<double>& radii, double maxdim, int threads, double* out,
                      std::size_t vertex_stride, std::size_t radius_stride);

}  // namespace msdm
