#include "calibration/fit.h"

#include <ceres/ceres.h>
#include <ceres/sphere_manifold.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

namespace msdm {

namespace {

/// 1 - Phi(z) = erfc(z / sqrt 2) / 2, for doubles and Ceres Jets (eq. 17).
template <class T>
T upper_normal_tail(const T& z) {
  using std::erfc;
  return T(0.5) * erfc(z * T(M_SQRT1_2));
}

struct CurveResidual {
  double x, y;
  template <class T>
  bool operator()(const T* ab, T* r) const {
    r[0] = upper_normal_tail(ab[0] + ab[1] * T(x)) - T(y);  // eq. 17 residual
    return true;
  }
};

struct WeightsResidual {
  double m[3], y;
  template <class T>
  bool operator()(const T* ab, const T* q, T* r) const {
    using std::cbrt;
    // eq. 14/15 with a = 3: MSDM^3 = alpha mL + beta mC + gamma mS, weights q_i^2.
    const T cube = q[0] * q[0] * T(m[0]) + q[1] * q[1] * T(m[1]) + q[2] * q[2] * T(m[2]);
    const T x = cube > T(1e-300) ? cbrt(cube) : T(0.0);
    r[0] = upper_normal_tail(ab[0] + ab[1] * x) - T(y);
    return true;
  }
};

ceres::LossFunction* make_loss(const FitOptions& o) {
  if (o.loss == "none" || o.loss.empty()) return nullptr;
  if (!(o.loss_scale > 0)) throw Error("robust loss scale must be > 0");
  if (o.loss == "huber") return new ceres::HuberLoss(o.loss_scale);
  if (o.loss == "cauchy") return new ceres::CauchyLoss(o.loss_scale);
  if (o.loss == "soft_l1") return new ceres::SoftLOneLoss(o.loss_scale);
  throw Error("unknown robust loss '" + o.loss + "' (none, huber, cauchy, soft_l1)");
}

ceres::Solver::Options solver_options(const FitOptions& o) {
  ceres::Solver::Options s;
  s.minimizer_type = ceres::TRUST_REGION;
  s.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  s.linear_solver_type = ceres::DENSE_QR;
  s.max_num_iterations = o.max_iterations;
  s.function_tolerance = 1e-14;
  s.gradient_tolerance = 1e-14;
  s.parameter_tolerance = 1e-14;
  s.num_threads = 1;
  s.logging_type = ceres::SILENT;
  s.minimizer_progress_to_stdout = false;
  return s;
}

bool usable(const ceres::Solver::Summary& s) {
  return s.termination_type == ceres::CONVERGENCE || s.termination_type == ceres::NO_CONVERGENCE;
}

}  // namespace

std::pair<double, double> probit_start(const std::vector<double>& x, const std::vector<double>& y) {
  // z = Phi^-1(1 - y) = a + b x  <=>  y = 1 - Phi(a + b x).
  const std::size_t n = x.size();
  double mx = 0, mz = 0;
  std::vector<double> z(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double yi = std::clamp(y[i], 0.01, 0.99);
    z[i] = psychometric_inverse(yi, 0.0, 1.0);  // 1 - Phi(t) = yi  =>  t
    mx += x[i];
    mz += z[i];
  }
  mx /= n;
  mz /= n;
  double sxz = 0, sxx = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sxz += (x[i] - mx) * (z[i] - mz);
    sxx += (x[i] - mx) * (x[i] - mx);
  }
  if (!(sxx > 0)) return {1.5521, -4.2613};
  const double b = sxz / sxx;
  return {mz - b * mx, b};
}

void check_fit_size(std::size_t pairs, bool weights) {
  if (!weights && pairs < 2) throw Error("curve fit needs at least 2 pairs");
  if (weights && pairs < 4) throw Error("weights fit needs at least 4 pairs (a, b and two free weights)");
}

CurveFit fit_curve(const std::vector<double>& x, const std::vector<double>& y, const FitOptions& o) {
  if (x.size() != y.size()) throw Error("curve fit: metric values and scores differ in number");
  check_fit_size(x.size(), false);
  if (*std::max_element(x.begin(), x.end()) == *std::min_element(x.begin(), x.end()))
    throw Error("curve fit: the metric has the same value on every pair");
  delete make_loss(o);  // validate the name before solving
  const auto [pa, pb] = probit_start(x, y);
  CurveFit best;
  best.cost = std::numeric_limits<double>::infinity();
  for (const auto& start : {std::pair<double, double>{1.5521, -4.2613}, std::pair<double, double>{pa, pb}}) {
    double ab[2] = {start.first, start.second};
    ceres::Problem problem;
    for (std::size_t i = 0; i < x.size(); ++i)
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<CurveResidual, 1, 2>(new CurveResidual{x[i], y[i]}),
                               make_loss(o), ab);
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options(o), &problem, &summary);
    if (usable(summary) && std::isfinite(summary.final_cost) && summary.final_cost < best.cost) {
      best = {ab[0], ab[1], summary.final_cost, summary.termination_type == ceres::CONVERGENCE};
    }
  }
  if (!std::isfinite(best.cost)) throw Error("curve fit failed (Ceres found no usable solution)");
  return best;
}

WeightsFit fit_weights(const std::vector<std::array<double, 3>>& moments, const std::vector<double>& y,
                       const FitOptions& o) {
  if (moments.size() != y.size()) throw Error("weights fit: moments and scores differ in number");
  check_fit_size(moments.size(), true);
  for (const auto& m : moments)
    for (double v : m)
      if (!(v >= 0) || !std::isfinite(v)) throw Error("weights fit: a pooled moment is negative or not finite");
  delete make_loss(o);
  const std::array<MsdmWeights, 5> starts = {MsdmWeights{0.4, 0.4, 0.2}, MsdmWeights{1 / 3., 1 / 3., 1 / 3.},
                                             MsdmWeights{0.8, 0.1, 0.1}, MsdmWeights{0.1, 0.8, 0.1},
                                             MsdmWeights{0.1, 0.1, 0.8}};
  WeightsFit best;
  best.cost = std::numeric_limits<double>::infinity();
  for (const MsdmWeights& w0 : starts) {
    std::vector<double> x0(moments.size());
    for (std::size_t i = 0; i < moments.size(); ++i)
      x0[i] = msdm_from_moments(moments[i][0], moments[i][1], moments[i][2], w0);
    const auto [pa, pb] = probit_start(x0, y);
    for (const auto& start : {std::pair<double, double>{1.5521, -4.2613}, std::pair<double, double>{pa, pb}}) {
      double ab[2] = {start.first, start.second};
      double q[3] = {std::sqrt(w0.alpha), std::sqrt(w0.beta), std::sqrt(w0.gamma)};
      const double qn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
      for (double& v : q) v /= qn;
      ceres::Problem problem;
      for (std::size_t i = 0; i < moments.size(); ++i)
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<WeightsResidual, 1, 2, 3>(new WeightsResidual{
                                     {moments[i][0], moments[i][1], moments[i][2]}, y[i]}),
                                 make_loss(o), ab, q);
      problem.SetManifold(q, new ceres::SphereManifold<3>());  // |q| = 1: weights q_i^2 sum to 1
      ceres::Solver::Summary summary;
      ceres::Solve(solver_options(o), &problem, &summary);
      if (!usable(summary) || !std::isfinite(summary.final_cost) || !(summary.final_cost < best.cost)) continue;
      const double s = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
      best.a = ab[0];
      best.b = ab[1];
      best.weights = {q[0] * q[0] / s, q[1] * q[1] / s, q[2] * q[2] / s};
      best.cost = summary.final_cost;
      best.converged = summary.termination_type == ceres::CONVERGENCE;
    }
  }
  if (!std::isfinite(best.cost)) throw Error("weights fit failed (Ceres found no usable solution)");
  return best;
}

}  // namespace msdm
