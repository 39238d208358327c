// The three comparison terms shared by MSDM and MSDM2 (seed paper eqs. 11-13,
// with the reference implementation's constant 1 in each denominator: SPEC).
#pragma once

#include <algorithm>
#include <cmath>

namespace msdm {

/// Curvature statistics of a pair of windows x and y.
struct WindowStats {
  double mu_x = 0, mu_y = 0;    ///< means
  double var_x = 0, var_y = 0;  ///< variances (sigma^2)
  double sigma_xy = 0;          ///< covariance
};

/// Luminance-like, contrast-like and structure-like differences.
struct StructureTerms {
  double L = 0, C = 0, S = 0;
};

inline StructureTerms structure_terms(const WindowStats& w) {
  const double sigma_x = std::sqrt(w.var_x), sigma_y = std::sqrt(w.var_y);
  // sigma_x sigma_y as sqrt(var_x var_y): for two identical windows it is
  // var_x exactly (sqrt(a * a) == a in IEEE arithmetic), as sigma_xy is, so
  // that S of a window against itself is exactly 0; sqrt(a) * sqrt(a) is off
  // by an ulp, which left MSDM self-distances of about 1e-6 (the cube root of
  // ~1e-17 terms). Elsewhere the two differ by an ulp of the product.
  const double sigma_x_sigma_y = std::sqrt(w.var_x * w.var_y);
  StructureTerms t;
  t.L = std::fabs(w.mu_x - w.mu_y) / (std::max(w.mu_x, w.mu_y) + 1.0);
  t.C = std::fabs(sigma_x - sigma_y) / (std::max(sigma_x, sigma_y) + 1.0);
  t.S = std::fabs(sigma_x_sigma_y - w.sigma_xy) / (sigma_x_sigma_y + 1.0);
  return t;
}

}  // namespace msdm
