// MSDM (Lavoue, Drelie Gelasca, Dupont, Baskurt, Ebrahimi 2006, "Perceptually
// driven 3D distance metrics with application to watermarking"), as SPEC
// "MSDM (2006)" defines it.
#pragma once

#include "metric/closest_point.h"
#include "metric/surface.h"

#include <cstddef>
#include <memory>
#include <vector>

namespace msdm {

/// alpha, beta, gamma of eq. 14 (the seed's values by default).
struct MsdmWeights {
  double alpha = 0.4, beta = 0.4, gamma = 0.2;
};

struct MsdmOptions {
  MsdmWeights weights;
  /// Windows of the test mesh centred at the closest point to each reference
  /// vertex (any connectivity). Without it both meshes must share connectivity.
  bool project = false;
  /// Gaussian weighting of the window's points (sigma `gaussian_sigma` of
  /// maxdim), as the reference implementation; plain means by default (eq. 10).
  bool gaussian = false;
  double gaussian_sigma = 0.008;
  double curvature_radius = 0.005;  ///< of maxdim (reference implementation's default)
  double window_radius = 0.015;     ///< of maxdim (paper section 2.2.2)
  int threads = 0;
  /// The incremental engine (MsdmTracker) keeps the reference windows of its
  /// recent updates, about this many window points in all (32 bytes each
  /// without the Gaussian, 40 with it); 0: none kept. No effect on values.
  std::size_t window_cache_points = std::size_t(1) << 19;
};

struct MsdmResult {
  double value = 0.0;  ///< eq. 15 with the options' weights
  /// Pooled moments mean(L^3), mean(C^3), mean(S^3) over the windows: with
  /// them MSDM(w)^3 = alpha mL + beta mC + gamma mS for any weights.
  double moment_L = 0.0, moment_C = 0.0, moment_S = 0.0;
  std::vector<double> local;  ///< LMSDM per vertex of the reference (0 when isolated)
  std::size_t windows = 0;    ///< windows pooled (non-isolated reference vertices)
  std::size_t samples = 0;    ///< window points, both meshes
  double value_with(const MsdmWeights& w) const;
};

/// MSDM from its three pooled moments (eq. 15 with eq. 14 inside the power, a = 3).
double msdm_from_moments(double mL, double mC, double mS, const MsdmWeights& w);

/// True when both surfaces have the same vertex count and the same triangles.
bool same_connectivity(const Surface& a, const Surface& b);

/// MSDM of `test` against `reference` (maxdim of the reference). Throws
/// msdm::Error, naming MSDM2 and the projection mode, when the connectivity
/// differs and options.project is off.
MsdmResult msdm(const Surface& reference, const Surface& test, const MsdmOptions& options = {});

/// The seed's psychometric mapping (eq. 17): M = 1 - Phi(a + b x), Phi the
/// standard normal CDF; a = 1.5521, b = -4.2613 fitted on the watermarking
/// corpus. The result is a predicted normalised opinion score in [0, 1].
double psychometric(double x, double a = 1.5521, double b = -4.2613);

namespace detail {
/// For each query, the index of its Euclidean-nearest point (ties: the lowest
/// index), by the exact grid search of MSDM's covariance (eq. 11). Exposed so
/// that the tests can compare it with a plain scan. Returns the number of
/// squared distances it measured.
std::size_t nearest_indices(const std::vector<Vec3>& points, const std::vector<Vec3>& queries,
                            std::vector<std::size_t>& out);
}  // namespace detail

namespace detail {

/// One window pair of MSDM (eqs. 9-14): the cubed comparison terms and the
/// number of points of both windows.
struct MsdmTerms {
  double L3 = 0.0, C3 = 0.0, S3 = 0.0;
  std::size_t samples = 0;
};

/// The points of one local window (paper section 2.2.2): positions, their
/// curvature and weights (none stored without the Gaussian: all 1), in order
/// of insertion, and its weighted moments (what msdm_terms' `reference`
/// keeps between calls).
struct MsdmWindow {
  std::vector<Vec3> p;
  std::vector<double> c;
  std::vector<double> w;
  double mu = 0.0, var = 0.0, wsum = 0.0;
  void clear() {
    p.clear();
    c.clear();
    w.clear();
  }
};

/// Per-thread buffers of msdm_terms (no allocation once warm).
class MsdmScratch {
 public:
  MsdmScratch();
  ~MsdmScratch();
  MsdmScratch(MsdmScratch&&) noexcept;
  struct Impl;
  std::unique_ptr<Impl> impl;
};

/// The terms of reference vertex v: x's window around v (curvature kx, radius
/// rw, Gaussian sigma or 0 for plain means) against y's window around y's
/// vertex v (`projection` null: same connectivity) or around `projection`, the
/// closest point of y to v (projection mode). What msdm() computes per
/// vertex; the incremental engine calls it for the windows an edit reaches.
///
/// `reference`, when given, holds x's window around v with its moments: built
/// there first unless `reference_ready`, read from there if it is (the
/// engine keeps the windows of recent updates: x does not change).
MsdmTerms msdm_terms(const Surface& x, const std::vector<double>& kx, const Surface& y, const std::vector<double>& ky,
                     int v, const SurfacePoint* projection, double rw, double sigma, MsdmScratch& scratch,
                     MsdmWindow* reference = nullptr, bool reference_ready = false);

/// Throws msdm::Error unless the weights are finite, non-negative and not all
/// 0, and the radii (and the Gaussian sigma, when used) finite and positive.
void check_options(const MsdmOptions& options);

/// LMSDM of eq. 14 (a = 3) from the terms.
double lmsdm(const MsdmTerms& terms, const MsdmWeights& weights);

}  // namespace detail

/// Inverse of psychometric() in x (b != 0), for budgets given as scores.
double psychometric_inverse(double score, double a = 1.5521, double b = -4.2613);

}  // namespace msdm
