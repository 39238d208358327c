// Agreement statistics between a metric's predictions and opinion scores:
// Pearson and Spearman correlations, RMSE, percentile-bootstrap confidence
// intervals and grouped cross-validation folds (issue 4, "Evaluation").
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace msdm {

/// Pearson's linear correlation of x and y. NaN (undefined) when there are
/// fewer than 2 pairs or either side is constant: no correlation is 0 there.
/// Throws msdm::Error on a size mismatch.
double pearson(const std::vector<double>& x, const std::vector<double>& y);

/// A correlation as text: `digits` decimals, or "undefined" for NaN.
std::string format_correlation(double r, int digits = 4);

/// Ranks 1..n, ties getting the mean of their ranks.
std::vector<double> ranks(const std::vector<double>& v);

/// Spearman's rank correlation: Pearson of the (tie-averaged) ranks (NaN
/// when either side is constant).
double spearman(const std::vector<double>& x, const std::vector<double>& y);

/// Root mean square of prediction - observation.
double rmse(const std::vector<double>& prediction, const std::vector<double>& observation);

struct Interval {
  double lo = 0.0, hi = 0.0;
};

/// Percentile bootstrap interval of statistic(x, y) at `level` (0.95: the
/// 2.5 % and 97.5 % quantiles over `resamples` resamples of the pairs, with
/// replacement). Resamples where the statistic is undefined (NaN: a resample
/// that repeats one pair) are left out; NaN bounds when all are.
/// Deterministic for a seed (splitmix64 stream).
Interval bootstrap_interval(const std::vector<double>& x, const std::vector<double>& y,
                            const std::function<double(const std::vector<double>&, const std::vector<double>&)>& statistic,
                            int resamples = 1000, std::uint64_t seed = 1, double level = 0.95);

/// Fold (0..k-1) of each pair for k-fold cross-validation grouped by
/// `groups`: every pair of a group is in the same fold, so no group is in
/// training and test at once. Groups, largest first (ties by name), each go
/// to the fold with the fewest pairs so far (lowest index on ties): balanced
/// and deterministic. Throws msdm::Error when k < 2 or k exceeds the number of groups.
std::vector<int> group_folds(const std::vector<std::string>& groups, int k);

}  // namespace msdm
