// Least-squares fits with Ceres of the seed's psychometric curve (Lavoue et
// al. 2006, eq. 17: predicted score / S = 1 - Phi(a + b x)) to opinion
// scores, for any metric x, and jointly of MSDM's weights alpha, beta, gamma
// (eq. 14) from the pooled moments (no mesh is recomputed).
#pragma once

#include "metric/msdm.h"

#include <array>
#include <string>
#include <vector>

namespace msdm {

struct FitOptions {
  /// Robust loss on the residuals: "none" (plain least squares), "huber",
  /// "cauchy" or "soft_l1" (Ceres' loss functions), of scale `loss_scale`
  /// in normalised score units (score / S).
  std::string loss = "none";
  double loss_scale = 0.1;
  int max_iterations = 500;
};

struct CurveFit {
  double a = 0.0, b = 0.0;
  double cost = 0.0;  ///< Ceres' final cost: 1/2 sum of (loss of) squared residuals
  bool converged = false;
};

struct WeightsFit {
  double a = 0.0, b = 0.0;
  MsdmWeights weights;
  double cost = 0.0;
  bool converged = false;
};

/// Throws msdm::Error when `pairs` are too few for the fit: 2 for the curve
/// (a, b), 4 with MSDM's weights (a, b and two free weights).
void check_fit_size(std::size_t pairs, bool weights);

/// Fits a, b of score = 1 - Phi(a + b x) (eq. 17) to `y` (scores divided by
/// their scale S). Levenberg-Marquardt from the seed's a = 1.5521,
/// b = -4.2613 and from the probit regression of y on x; the lower cost wins.
/// Throws msdm::Error when fewer than 2 pairs, the sizes differ, or x is
/// constant, or the loss name is unknown.
CurveFit fit_curve(const std::vector<double>& x, const std::vector<double>& y, const FitOptions& options = {});

/// Fits alpha, beta, gamma (>= 0, summing to 1) jointly with a, b:
/// score = 1 - Phi(a + b (alpha mL + beta mC + gamma mS)^(1/3)) (eqs. 14, 15,
/// 17 with a = 3). The weights are the squares of a unit vector kept on the
/// sphere by Ceres' SphereManifold, so both constraints hold exactly and a
/// weight can reach 0. Starts from the seed's weights (0.4, 0.4, 0.2) and
/// a few others (a fit from each, the lowest cost wins). Throws msdm::Error
/// when fewer than 4 pairs (4 free parameters), a moment is negative or
/// non-finite, or the loss name is unknown.
WeightsFit fit_weights(const std::vector<std::array<double, 3>>& moments, const std::vector<double>& y,
                       const FitOptions& options = {});

/// Probit start: a, b of the least-squares line Phi^-1(1 - y) = a + b x, y
/// clamped to [0.01, 0.99]. Returns the seed's values when x is constant.
std::pair<double, double> probit_start(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace msdm
