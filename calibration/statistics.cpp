#include "calibration/statistics.h"

#include "metric/mesh.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>

namespace msdm {

double pearson(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size()) throw Error("pearson: sizes differ");
  const std::size_t n = x.size();
  constexpr double undefined = std::numeric_limits<double>::quiet_NaN();
  if (n < 2) return undefined;
  const double mx = std::accumulate(x.begin(), x.end(), 0.0) / n;
  const double my = std::accumulate(y.begin(), y.end(), 0.0) / n;
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
  }
  if (!(sxx > 0) || !(syy > 0)) return undefined;
  return sxy / std::sqrt(sxx * syy);
}

std::string format_correlation(double r, int digits) {
  if (std::isnan(r)) return "undefined";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, r);
  return buf;
}

std::vector<double> ranks(const std::vector<double>& v) {
  const std::size_t n = v.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
  std::vector<double> r(n);
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    while (j + 1 < n && v[order[j + 1]] == v[order[i]]) ++j;
    const double mean_rank = 0.5 * double(i + j) + 1.0;  // ranks i+1 .. j+1 share their mean
    for (std::size_t k = i; k <= j; ++k) r[order[k]] = mean_rank;
    i = j + 1;
  }
  return r;
}

double spearman(const std::vector<double>& x, const std::vector<double>& y) {
  return pearson(ranks(x), ranks(y));
}

double rmse(const std::vector<double>& p, const std::vector<double>& o) {
  if (p.size() != o.size()) throw Error("rmse: sizes differ");
  if (p.empty()) return 0.0;
  double s = 0;
  for (std::size_t i = 0; i < p.size(); ++i) s += (p[i] - o[i]) * (p[i] - o[i]);
  return std::sqrt(s / p.size());
}

namespace {
std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
}  // namespace

Interval bootstrap_interval(const std::vector<double>& x, const std::vector<double>& y,
                            const std::function<double(const std::vector<double>&, const std::vector<double>&)>& statistic,
                            int resamples, std::uint64_t seed, double level) {
  if (x.size() != y.size()) throw Error("bootstrap: sizes differ");
  const std::size_t n = x.size();
  if (n < 2 || resamples < 1) {
    const double v = statistic(x, y);
    return {v, v};
  }
  std::uint64_t state = seed;
  std::vector<double> bx(n), by(n), values;
  values.reserve(resamples);
  for (int r = 0; r < resamples; ++r) {
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t k = static_cast<std::size_t>(splitmix64(state) % n);  // bias < n / 2^64
      bx[i] = x[k];
      by[i] = y[k];
    }
    const double v = statistic(bx, by);
    if (!std::isnan(v)) values.push_back(v);
  }
  if (values.empty()) return {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  std::sort(values.begin(), values.end());
  auto quantile = [&](double q) {
    const double pos = q * (values.size() - 1);
    const std::size_t i = static_cast<std::size_t>(std::floor(pos));
    const double f = pos - i;
    return i + 1 < values.size() ? values[i] * (1 - f) + values[i + 1] * f : values[i];
  };
  const double tail = (1.0 - level) / 2.0;
  return {quantile(tail), quantile(1.0 - tail)};
}

std::vector<int> group_folds(const std::vector<std::string>& groups, int k) {
  std::map<std::string, std::size_t> size;
  for (const auto& g : groups) ++size[g];
  if (k < 2) throw Error("cross-validation needs at least 2 folds");
  if (static_cast<std::size_t>(k) > size.size())
    throw Error(std::to_string(k) + " folds need at least " + std::to_string(k) + " groups (source models); the file has " +
                std::to_string(size.size()));
  std::vector<std::pair<std::string, std::size_t>> order(size.begin(), size.end());
  std::stable_sort(order.begin(), order.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  std::map<std::string, int> fold_of;
  std::vector<std::size_t> load(k, 0);
  for (const auto& [name, n] : order) {
    // The least-loaded fold (lowest index on ties): balanced and deterministic.
    const int f = static_cast<int>(std::min_element(load.begin(), load.end()) - load.begin());
    fold_of[name] = f;
    load[f] += n;
  }
  std::vector<int> out(groups.size());
  for (std::size_t i = 0; i < groups.size(); ++i) out[i] = fold_of[groups[i]];
  return out;
}

}  // namespace msdm
