#include "calibration/calibration_file.h"

#include "calibration/atomic_write.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>

namespace msdm {

double Calibration::predict(double x) const {
  return scale * psychometric(x, a, b);  // seed eq. 17, times the score scale
}

double Calibration::inverse(double score) const {
  const double s = score / scale;
  if (!(s > 0.0 && s < 1.0))
    throw Error("opinion score " + message_number(score) + " is outside the calibrated range (0, " +
                message_number(scale) + ") of metric " + metric);
  return psychometric_inverse(s, a, b);
}

namespace {

double number(const nlohmann::json& j, const char* key, const std::string& path, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) throw Error(path + ": calibration file lacks " + where + key);
  const auto& v = j.at(key);
  if (!v.is_number()) throw Error(path + ": " + where + key + " is not a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw Error(path + ": " + where + key + " is not finite");
  return d;
}

/// A correlation of the file: a number, or null where it was undefined (NaN).
double correlation(const nlohmann::json& j, const char* key, const std::string& path, const std::string& where) {
  if (j.is_object() && j.contains(key) && j.at(key).is_null()) return std::numeric_limits<double>::quiet_NaN();
  return number(j, key, path, where);
}

}  // namespace

Calibration read_calibration(const std::string& path) {
  const std::string text = read_text(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": not a JSON calibration file (" + std::string(e.what()) + ")");
  }
  if (!j.is_object()) throw Error(path + ": not a calibration file (top level is not an object)");
  Calibration c;
  if (!j.contains("metric") || !j["metric"].is_string()) throw Error(path + ": calibration file lacks \"metric\"");
  c.metric = j["metric"].get<std::string>();
  if (!j.contains("parameters")) throw Error(path + ": calibration file lacks \"parameters\"");
  const auto& p = j["parameters"];
  c.a = number(p, "a", path, "parameters.");
  c.b = number(p, "b", path, "parameters.");
  c.scale = p.is_object() && p.contains("scale") ? number(p, "scale", path, "parameters.") : 1.0;
  if (c.b == 0.0) throw Error(path + ": parameters.b is 0 (the curve is flat and cannot be inverted)");
  if (!(c.scale > 0.0)) throw Error(path + ": parameters.scale must be > 0");
  if (j.contains("weights") && !j["weights"].is_null()) {
    const auto& w = j["weights"];
    c.weights = {number(w, "alpha", path, "weights."), number(w, "beta", path, "weights."),
                 number(w, "gamma", path, "weights.")};
    if (c.weights.alpha < 0 || c.weights.beta < 0 || c.weights.gamma < 0 ||
        c.weights.alpha + c.weights.beta + c.weights.gamma <= 0)
      throw Error(path + ": weights must be non-negative and not all 0");
    c.has_weights = true;
  }
  if (j.contains("spearman")) c.statistics.spearman = correlation(j, "spearman", path, "");
  if (j.contains("pearson")) c.statistics.pearson = correlation(j, "pearson", path, "");
  if (j.contains("rmse")) c.statistics.rmse = number(j, "rmse", path, "");
  if (j.contains("pairs") && j["pairs"].is_array()) {
    for (const auto& e : j["pairs"]) {
      CalibrationPair q;
      if (!e.is_object()) throw Error(path + ": an entry of \"pairs\" is not an object");
      q.reference = e.value("reference", "");
      q.test = e.value("test", "");
      q.group = e.value("group", "");
      q.metric = number(e, "metric", path, "pairs[].");
      q.mos = number(e, "mos", path, "pairs[].");
      c.pairs.push_back(q);
    }
  }
  c.statistics.pairs = c.pairs.size();
  auto stats = [&](const nlohmann::json& g, const std::string& where) {
    FitStatistics f;
    f.spearman = correlation(g, "spearman", path, where);
    f.pearson = correlation(g, "pearson", path, where);
    f.rmse = number(g, "rmse", path, where);
    f.pairs = g.contains("pairs") && g["pairs"].is_number_unsigned() ? g["pairs"].get<std::size_t>() : 0;
    return f;
  };
  if (j.contains("groups") && j["groups"].is_object())
    for (const auto& [name, g] : j["groups"].items()) c.groups[name] = stats(g, "groups." + name + ".");
  if (j.contains("cv") && j["cv"].is_object()) {
    c.cv = stats(j["cv"], "cv.");
    c.folds = static_cast<int>(number(j["cv"], "folds", path, "cv."));
  }
  return c;
}

void write_calibration(const std::string& path, const Calibration& c) {
  nlohmann::ordered_json j;
  j["format"] = "msdm-calibration";
  j["version"] = 1;
  j["metric"] = c.metric;
  j["parameters"] = {{"a", c.a}, {"b", c.b}, {"scale", c.scale}};
  j["model"] = "score = scale * (1 - Phi(a + b x))";
  if (c.has_weights)
    j["weights"] = {{"alpha", c.weights.alpha}, {"beta", c.weights.beta}, {"gamma", c.weights.gamma}};
  j["spearman"] = c.statistics.spearman;
  j["pearson"] = c.statistics.pearson;
  j["rmse"] = c.statistics.rmse;
  auto stats = [](const FitStatistics& f) {
    return nlohmann::ordered_json{{"spearman", f.spearman}, {"pearson", f.pearson}, {"rmse", f.rmse}, {"pairs", f.pairs}};
  };
  nlohmann::ordered_json groups = nlohmann::ordered_json::object();
  for (const auto& [name, f] : c.groups) groups[name] = stats(f);
  j["groups"] = groups;
  if (c.folds > 0) {
    j["cv"] = stats(c.cv);
    j["cv"]["folds"] = c.folds;
  }
  nlohmann::ordered_json pairs = nlohmann::ordered_json::array();
  for (const auto& q : c.pairs)
    pairs.push_back({{"reference", q.reference}, {"test", q.test}, {"group", q.group}, {"metric", q.metric},
                     {"mos", q.mos}});
  j["pairs"] = pairs;
  // Paths that are not UTF-8 are written with U+FFFD for their other bytes
  // (JSON holds Unicode only); they are there for the reader, not read back.
  write_text_atomic(path, j.dump(1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");
}

}  // namespace msdm
