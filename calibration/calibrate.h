// The whole calibration of issue 4 on computed features: fit (curve or curve
// + MSDM weights), statistics overall and per group, grouped k-fold
// cross-validation and bootstrap intervals of the correlations.
#pragma once

#include "calibration/calibration_file.h"
#include "calibration/features.h"
#include "calibration/fit.h"
#include "calibration/scores.h"
#include "calibration/statistics.h"

#include <cstdint>
#include <string>
#include <vector>

namespace msdm {

struct CalibrateOptions {
  std::string metric = "msdm";  ///< a name of feature_names()
  bool fit_weights = false;     ///< fit alpha, beta, gamma too (metric msdm only)
  double scale = 1.0;           ///< score scale S of the model mos / S = 1 - Phi(a + b x)
  int folds = 0;                ///< k-fold cross-validation grouped by group (0: none)
  FitOptions fit;
  int bootstrap = 1000;         ///< resamples of the confidence intervals (0: none)
  double level = 0.95;
  std::uint64_t seed = 1;       ///< of the bootstrap
};

struct CalibrationResult {
  Calibration calibration;      ///< parameters, statistics, groups, cv and pairs
  Interval spearman_interval, pearson_interval;  ///< bootstrap, of the fit on all pairs
  std::vector<double> predicted;       ///< per row, fit on all pairs
  std::vector<double> cv_predicted;    ///< per row, out of fold (when folds > 0)
};

/// Statistics of predictions against observed scores: Spearman and Pearson
/// correlations and RMSE.
FitStatistics evaluate(const std::vector<double>& predicted, const std::vector<double>& observed);

/// The checks of calibrate() that need no features: the options, every
/// score within [0, scale] (naming its line) and enough rows for the fit.
/// Callers run it before the mesh work (calibrate() runs it too).
void check_scores(const ScoreFile& scores, const CalibrateOptions& options);

/// Calibrates `options.metric` on `features` (one per row of `scores`).
/// Throws msdm::Error when the options do not fit the data (weights for a
/// metric other than msdm, a score above the scale, more folds than groups,
/// a pair without the metric), naming the score file's line where one row
/// is at fault.
CalibrationResult calibrate(const ScoreFile& scores, const std::vector<PairFeatures>& features,
                            const CalibrateOptions& options);

}  // namespace msdm
