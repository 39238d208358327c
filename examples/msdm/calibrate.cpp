// msdm calibrate SCORES.csv: fit the psychometric curve (and MSDM's weights)
// to opinion scores with Ceres; statistics, cross-validation, calibration
// file and SVG plot (issue 4).
#include "commands.h"

#include "calibration/calibrate.h"
#include "calibration/plot.h"
#include "metric/mesh_io.h"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

namespace msdm::tool {

namespace {

struct CalibrateCli {
  std::string scores;
  std::string metric = "msdm";
  std::string fit = "curve";
  double scale = 1.0;
  int folds = 0;
  std::string columns;
  std::string out, plot;
  std::string loss = "none";
  double loss_scale = 0.1;
  int bootstrap = 1000;
  bool no_cache = false;
  int threads = 0;
  bool json = false;
};

nlohmann::ordered_json stats_json(const FitStatistics& s) {
  return {{"spearman", s.spearman}, {"pearson", s.pearson}, {"rmse", s.rmse}, {"pairs", s.pairs}};
}

int run_calibrate(const CalibrateCli& o) {
  set_threads(o.threads);
  ColumnMap columns;
  try {
    columns = parse_column_map(o.columns);
  } catch (const Error& e) {
    throw UsageError(e.what());
  }
  if (o.fit == "weights" && o.metric != "msdm") throw UsageError("--fit weights needs --metric msdm");
  if (!(o.scale > 0)) throw UsageError("--scale must be > 0");
  for (const std::string* p : {&o.out, &o.plot})
    if (!p->empty()) {
      ensure_not_input(*p, {o.scores});
      check_output(*p, false);
    }
  if (!o.out.empty() && !o.plot.empty() && same_file(o.out, o.plot))
    throw UsageError("--out and --plot name the same file");

  const ScoreFile scores = read_scores(o.scores, columns);
  for (const ScoreRow& r : scores.rows)
    for (const std::string* p : {&o.out, &o.plot})
      if (!p->empty()) ensure_not_input(*p, {r.reference_path, r.test_path});
  CalibrateOptions co;
  co.metric = o.metric;
  co.fit_weights = o.fit == "weights";
  co.scale = o.scale;
  co.folds = o.folds;
  co.fit.loss = o.loss;
  co.fit.loss_scale = o.loss_scale;
  co.bootstrap = o.bootstrap;
  check_scores(scores, co);  // before the features are computed: fail fast
  if (o.folds > 0) {
    std::vector<std::string> groups;
    for (const ScoreRow& r : scores.rows) groups.push_back(r.group);
    group_folds(groups, o.folds);
  }
  // One feature cache per folder (that of --out, else that of the score
  // file): entries are keyed by content hashes, so any calibration there shares it.
  const std::string cache =
      o.no_cache ? ""
                 : (std::filesystem::path(o.out.empty() ? o.scores : o.out).parent_path() / "msdm_features.json").string();
  if (!cache.empty()) ensure_not_input(cache, {o.scores});
  for (const std::string* p : {&o.out, &o.plot})
    if (!cache.empty() && !p->empty() && same_file(*p, cache))
      throw UsageError(*p + " is the feature cache of this folder; name another file (or give --no-cache)");

  const bool tty = ::isatty(2);
  auto progress = [&](std::size_t done, std::size_t total) {
    if (!tty) return;
    std::fprintf(stderr, "\rmsdm: features %zu/%zu", done, total);
    if (done == total) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  };
  std::size_t computed = 0;
  std::vector<std::string> frames;
  const std::vector<PairFeatures> features = compute_features(scores, cache, o.threads, progress, &computed, &frames,
                                                              load_options());
  for (const std::string& f : frames) note(f);

  const CalibrationResult res = calibrate(scores, features, co);
  const Calibration& c = res.calibration;
  const std::string x_label = c.has_weights ? "MSDM with the fitted weights" : o.metric;
  if (c.b > 0)
    note(fmt::format("the fitted curve falls as {} grows (b = {:g}): the scores read as quality, not as visible "
                     "distortion (the seed's, which grow with the metric); --max-mos budgets refuse such a file, "
                     "so give the scores as scale - mos to use it for budgets",
                     x_label, c.b));
  if (!o.out.empty()) {
    // A curve flat over the data (a + b x moves by less than 1e-9 across the
    // pairs' metric values: scores that do not vary) cannot map a score back
    // to a budget; read_calibration refuses b = 0, and a b of rounding noise
    // would give absurd budgets. Do not write one.
    double lo = INFINITY, hi = -INFINITY;
    for (const auto& p : c.pairs) lo = std::min(lo, p.metric), hi = std::max(hi, p.metric);
    if (!(std::fabs(c.b) * (hi - lo) >= 1e-9))
      throw Error(fmt::format("the fitted curve is flat over the data (b = {:.3g}: the scores do not vary with {}); "
                              "{} not written",
                              c.b, x_label, o.out));
    write_calibration(o.out, c);
  }
  if (!o.plot.empty()) write_plot(o.plot, c, x_label);

  if (o.json) {
    nlohmann::ordered_json j;
    j["metric"] = c.metric;
    j["parameters"] = {{"a", c.a}, {"b", c.b}};
    if (c.has_weights) j["weights"] = {{"alpha", c.weights.alpha}, {"beta", c.weights.beta}, {"gamma", c.weights.gamma}};
    j["spearman"] = c.statistics.spearman;
    j["pearson"] = c.statistics.pearson;
    j["rmse"] = c.statistics.rmse;
    nlohmann::ordered_json groups = nlohmann::ordered_json::object();
    for (const auto& [g, s] : c.groups) groups[g] = stats_json(s);
    j["groups"] = groups;
    if (c.folds > 0)
      j["cv"] = {{"folds", c.folds}, {"spearman", c.cv.spearman}, {"pearson", c.cv.pearson}, {"rmse", c.cv.rmse}};
    j["pairs"] = c.pairs.size();
    j["scale"] = c.scale;
    j["loss"] = o.loss;
    if (o.bootstrap > 0)
      j["confidence"] = {{"level", co.level},
                         {"resamples", o.bootstrap},
                         {"spearman", {res.spearman_interval.lo, res.spearman_interval.hi}},
                         {"pearson", {res.pearson_interval.lo, res.pearson_interval.hi}}};
    j["features"] = {{"computed", computed}, {"cached", scores.rows.size() - computed}, {"cache", cache}};
    if (!o.out.empty()) j["out"] = o.out;
    if (!o.plot.empty()) j["plot"] = o.plot;
    std::cout << json_text(j) << "\n";
    return 0;
  }
  std::cout << fmt::format("scores           {}  ({} pairs, {} group{})\n", o.scores, c.pairs.size(), c.groups.size(),
                           c.groups.size() == 1 ? "" : "s");
  std::cout << fmt::format("features         {} computed, {} from the cache{}\n", computed,
                           scores.rows.size() - computed, cache.empty() ? "" : " " + cache);
  std::cout << fmt::format("model            mos / {} = 1 - Phi(a + b x),  x = {}\n", c.scale, x_label);
  std::cout << fmt::format("parameters       a = {:.6g}  b = {:.6g}\n", c.a, c.b);
  if (c.has_weights)
    std::cout << fmt::format("weights          alpha = {:.4f}  beta = {:.4f}  gamma = {:.4f}\n", c.weights.alpha,
                             c.weights.beta, c.weights.gamma);
  std::cout << fmt::format("fit              Spearman {}  Pearson {}  RMSE {:.4g}\n", format_correlation(c.statistics.spearman),
                           format_correlation(c.statistics.pearson), c.statistics.rmse);
  if (o.bootstrap > 0)
    std::cout << fmt::format("  {:.0f} % bootstrap  Spearman [{}, {}]  Pearson [{}, {}]\n", co.level * 100,
                             format_correlation(res.spearman_interval.lo), format_correlation(res.spearman_interval.hi),
                             format_correlation(res.pearson_interval.lo), format_correlation(res.pearson_interval.hi));
  for (const auto& [g, s] : c.groups)
    std::cout << fmt::format("  group {:<24} Spearman {}  Pearson {}  RMSE {:.4g}  ({} pairs)\n", g,
                             format_correlation(s.spearman), format_correlation(s.pearson), s.rmse, s.pairs);
  if (c.folds > 0)
    std::cout << fmt::format("cross-validation {} folds by group: Spearman {}  Pearson {}  RMSE {:.4g}\n", c.folds,
                             format_correlation(c.cv.spearman), format_correlation(c.cv.pearson), c.cv.rmse);
  if (!o.out.empty()) std::cout << "calibration      " << o.out << "\n";
  if (!o.plot.empty()) std::cout << "plot             " << o.plot << "\n";
  return 0;
}

}  // namespace

std::function<int()> add_calibrate(CLI::App& app) {
  auto o = std::make_shared<CalibrateCli>();
  CLI::App* c = app.add_subcommand("calibrate", "Fit a metric (and MSDM's weights) to opinion scores");
  c->add_option("SCORES", o->scores, "score file (CSV: reference, test, mos [, group, subject_*])")->required();
  c->add_option("--metric", o->metric, "msdm (default), msdm2, hausdorff, hausdorff_mean, hausdorff_rms or rms")
      ->check(CLI::IsMember(feature_names()));
  c->add_option("--fit", o->fit, "curve (a, b; default) or weights (a, b and alpha, beta, gamma; msdm)")
      ->check(CLI::IsMember({"curve", "weights"}));
  c->add_option("--scale", o->scale, "score scale S: mos / S = 1 - Phi(a + b x) (default 1)")
      ->check(finite_number());
  c->add_option("--folds", o->folds, "k-fold cross-validation, folds grouped by group (default: none)")
      ->check(CLI::Range(2, 1000));
  c->add_option("--columns", o->columns, "column names: reference=NAME,test=NAME,mos=NAME,group=NAME,subject=PREFIX");
  c->add_option("--out", o->out, "write the calibration file (JSON)");
  c->add_option("--plot", o->plot, "write an SVG plot of the scores and the fitted curve");
  add_weld(*c);
  c->add_option("--loss", o->loss, "robust loss: none (default), huber, cauchy, soft_l1")
      ->check(CLI::IsMember({"none", "huber", "cauchy", "soft_l1"}));
  c->add_option("--loss-scale", o->loss_scale, "scale of the robust loss, in score / S units (default 0.1)")
      ->check(positive_number());
  c->add_option("--bootstrap", o->bootstrap, "bootstrap resamples of the correlation intervals (default 1000, 0: none)")
      ->check(CLI::Range(0, 1000000));
  c->add_flag("--no-cache", o->no_cache, "do not read or write the feature cache");
  c->add_option("--threads", o->threads, "threads (default: all cores)")->check(CLI::Range(0, 1024));
  c->add_flag("--json", o->json, "print one JSON object");
  return [o] { return run_calibrate(*o); };
}

}  // namespace msdm::tool
