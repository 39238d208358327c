#include "calibration/calibrate.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace msdm {

FitStatistics evaluate(const std::vector<double>& p, const std::vector<double>& o) {
  FitStatistics s;
  s.spearman = spearman(p, o);
  s.pearson = pearson(p, o);
  s.rmse = rmse(p, o);
  s.pairs = p.size();
  return s;
}

namespace {

struct Model {
  double a = 0, b = 0;
  MsdmWeights w;
  bool weights = false;
};

Model fit_model(const std::vector<std::size_t>& rows, const std::vector<double>& x,
                const std::vector<std::array<double, 3>>& moments, const std::vector<double>& y,
                const CalibrateOptions& o) {
  std::vector<double> ys;
  for (std::size_t i : rows) ys.push_back(y[i]);
  Model m;
  if (o.fit_weights) {
    std::vector<std::array<double, 3>> ms;
    for (std::size_t i : rows) ms.push_back(moments[i]);
    const WeightsFit f = fit_weights(ms, ys, o.fit);
    m = {f.a, f.b, f.weights, true};
  } else {
    std::vector<double> xs;
    for (std::size_t i : rows) xs.push_back(x[i]);
    const CurveFit f = fit_curve(xs, ys, o.fit);
    m.a = f.a;
    m.b = f.b;
  }
  return m;
}

double predict(const Model& m, std::size_t i, const std::vector<double>& x,
               const std::vector<std::array<double, 3>>& moments, double scale) {
  const double xi = m.weights ? msdm_from_moments(moments[i][0], moments[i][1], moments[i][2], m.w) : x[i];
  return scale * psychometric(xi, m.a, m.b);  // eq. 17 times the score scale
}

}  // namespace

void check_scores(const ScoreFile& scores, const CalibrateOptions& o) {
  if (o.fit_weights && o.metric != "msdm") throw Error("--fit weights fits MSDM's weights: it needs --metric msdm");
  if (!(o.scale > 0) || !std::isfinite(o.scale)) throw Error("the score scale must be a positive number");
  for (const ScoreRow& r : scores.rows)
    if (!(r.mos >= 0 && r.mos <= o.scale))
      throw Error(scores.path + ":" + std::to_string(r.line) + ": score " + message_number(r.mos) + " is outside [0, " +
                  message_number(o.scale) + "]; give the score scale with --scale");
  check_fit_size(scores.rows.size(), o.fit_weights);
}

CalibrationResult calibrate(const ScoreFile& scores, const std::vector<PairFeatures>& features,
                            const CalibrateOptions& o) {
  const std::size_t n = scores.rows.size();
  if (features.size() != n) throw Error("calibrate: one feature set per score row is needed");
  check_scores(scores, o);
  std::vector<double> x(n), y(n), mos(n);
  std::vector<std::array<double, 3>> moments(n);
  for (std::size_t i = 0; i < n; ++i) {
    const ScoreRow& r = scores.rows[i];
    try {
      x[i] = feature_value(features[i], o.metric);
    } catch (const Error& e) {
      throw Error(scores.path + ":" + std::to_string(r.line) + ": " + e.what());
    }
    moments[i] = {features[i].moment_L, features[i].moment_C, features[i].moment_S};
    mos[i] = r.mos;
    y[i] = r.mos / o.scale;
  }
  std::vector<std::size_t> all(n);
  for (std::size_t i = 0; i < n; ++i) all[i] = i;

  CalibrationResult res;
  Calibration& c = res.calibration;
  c.metric = o.metric;
  c.scale = o.scale;
  const Model m = fit_model(all, x, moments, y, o);
  c.a = m.a;
  c.b = m.b;
  c.weights = m.w;
  c.has_weights = m.weights;
  res.predicted.resize(n);
  for (std::size_t i = 0; i < n; ++i) res.predicted[i] = predict(m, i, x, moments, o.scale);
  c.statistics = evaluate(res.predicted, mos);
  for (std::size_t i = 0; i < n; ++i) {
    const ScoreRow& r = scores.rows[i];
    const double xi = m.weights ? msdm_from_moments(moments[i][0], moments[i][1], moments[i][2], m.w) : x[i];
    c.pairs.push_back({r.reference, r.test, r.group, xi, r.mos});
  }

  std::map<std::string, std::vector<std::size_t>> by_group;
  for (std::size_t i = 0; i < n; ++i) by_group[scores.rows[i].group].push_back(i);
  for (const auto& [g, rows] : by_group) {
    std::vector<double> p, obs;
    for (std::size_t i : rows) p.push_back(res.predicted[i]), obs.push_back(mos[i]);
    c.groups[g] = evaluate(p, obs);
  }

  if (o.folds > 0) {
    std::vector<std::string> groups(n);
    for (std::size_t i = 0; i < n; ++i) groups[i] = scores.rows[i].group;
    const std::vector<int> fold = group_folds(groups, o.folds);
    res.cv_predicted.assign(n, 0.0);
    for (int f = 0; f < o.folds; ++f) {
      std::vector<std::size_t> train;
      for (std::size_t i = 0; i < n; ++i)
        if (fold[i] != f) train.push_back(i);
      const Model mf = fit_model(train, x, moments, y, o);
      for (std::size_t i = 0; i < n; ++i)
        if (fold[i] == f) res.cv_predicted[i] = predict(mf, i, x, moments, o.scale);
    }
    c.folds = o.folds;
    c.cv = evaluate(res.cv_predicted, mos);
  }

  if (o.bootstrap > 0) {
    res.spearman_interval = bootstrap_interval(res.predicted, mos, spearman, o.bootstrap, o.seed, o.level);
    res.pearson_interval = bootstrap_interval(res.predicted, mos, pearson, o.bootstrap, o.seed + 1, o.level);
  }
  return res;
}

}  // namespace msdm
