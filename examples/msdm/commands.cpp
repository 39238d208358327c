// What the subcommands of the msdm tool share (commands.h): input notes,
// threads, and the perceptual budget options of the loops.
#include "commands.h"

#include "metric/mesh_io.h"
#include "metric/msdm.h"

#include <nlohmann/json.hpp>
#include <omp.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iostream>

namespace msdm::tool {

bool parse_finite(const std::string& text, double* value) {
  if (text.empty() || std::isspace(static_cast<unsigned char>(text.front()))) return false;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v)) return false;
  *value = v;
  return true;
}

namespace {
enum class Sign { any, positive, non_negative };

CLI::Validator number_check(Sign sign) {
  return CLI::Validator(
      [sign](std::string& text) -> std::string {
        double v = 0.0;
        if (!parse_finite(text, &v)) return "'" + text + "' is not a finite number";
        if (sign == Sign::positive && !(v > 0.0)) return "'" + text + "' is not a positive number";
        if (sign == Sign::non_negative && !(v >= 0.0)) return "'" + text + "' is negative";
        return {};
      },
      sign == Sign::positive ? "POSITIVE" : sign == Sign::non_negative ? "NONNEGATIVE" : "NUMBER");
}
}  // namespace

const CLI::Validator& finite_number() {
  static const CLI::Validator check = number_check(Sign::any);
  return check;
}

const CLI::Validator& positive_number() {
  static const CLI::Validator check = number_check(Sign::positive);
  return check;
}

const CLI::Validator& non_negative_number() {
  static const CLI::Validator check = number_check(Sign::non_negative);
  return check;
}

std::string one_line(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\n') out += "\\n";
    else if (c == '\r') out += "\\r";
    else if (c == '\t') out += "\\t";
    else if (u < 0x20 || u == 0x7f) {
      static const char digits[] = "0123456789abcdef";
      out += "\\x";
      out += digits[u >> 4];
      out += digits[u & 15];
    } else {
      out += c;
    }
  }
  return out;
}

void note(const std::string& text) { std::cerr << "msdm: note: " << one_line(text) << "\n"; }

void check_stl_output(const std::string& output, const Mesh& input) {
  if (!is_stl_path(output)) return;
  const StlReadBack back = stl_read_back(input);
  if (const std::string why = back.losses(); !why.empty())
    throw Error(output + ": STL keeps no vertex list, and the output keeps the input's vertices: " + why +
                "; write .off, .ply or .obj");
  if (back.renumbered)
    note(output + ": STL numbers the vertices in the order they first appear in the faces, not the input's, so "
                  "`msdm compare --metric msdm` will not pair them with the input's (write .off, .ply or .obj to "
                  "keep the order)");
}

namespace {
LoadOptions input_options;  // one command per process: set by its flags (add_weld)
}  // namespace

void add_weld(CLI::App& command, bool drop_copies) {
  // Every command adds the flag when the tool is built; the one that runs
  // says whether the copies stay (set once it is chosen).
  command.preparse_callback([drop_copies](std::size_t) { input_options.drop_welded = drop_copies; });
  command.add_flag("--weld", input_options.weld,
                   std::string("join faces at seams of duplicated vertices (an edge two faces write on other vertices "
                               "at the same positions); the joined copies ") +
                       (drop_copies ? "are left out of the output" : "stay, without faces"));
}

const LoadOptions& load_options() { return input_options; }

std::string json_text(const nlohmann::ordered_json& j) {
  return j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

Mesh load_input(const std::string& path, LoadReport* report) {
  LoadReport local;
  LoadReport& r = report ? *report : local;
  Mesh mesh = load_mesh(path, &r, input_options);
  for (const std::string& line : r.notes()) note(path + ": " + line);
  return mesh;
}

void set_threads(int threads) {
  if (threads > 0) omp_set_num_threads(threads);
}

void add_threads_json(CLI::App& command, int& threads, bool& json) {
  command.add_option("--threads", threads, "threads (default: all cores)")->check(CLI::Range(0, 1024));
  command.add_flag("--json", json, "print one JSON object");
}

void add_budget_limits(CLI::App& command, BudgetCli& budget) {
  command.add_option("--max-msdm", budget.max_msdm, "budget: largest MSDM")->check(finite_number());
  command.add_option("--max-msdm2", budget.max_msdm2, "budget: largest MSDM2")->check(finite_number());
  command.add_option("--max-mos", budget.max_mos,
                     "budget: largest predicted opinion score (seed curve for MSDM, or --calibration)")
      ->check(finite_number());
}

void add_budget_metric(CLI::App& command, BudgetCli& budget, const std::string& fixed, ScoreMetric fallback) {
  command.add_option("--calibration", budget.calibration, "calibration file of `msdm calibrate` for --max-mos");
  command.add_option("--metric", budget.metric,
                     "metric of " + fixed + " and --max-mos: msdm or msdm2 (default " +
                         score_metric_name(fallback) + ")")
      ->check(CLI::IsMember({"msdm", "msdm2"}));
}

void check_budget(const BudgetCli& b, bool fixed_given, const std::string& command, const std::string& fixed) {
  const int modes = int(!std::isnan(b.max_msdm)) + int(!std::isnan(b.max_msdm2)) + int(!std::isnan(b.max_mos)) +
                    int(fixed_given);
  if (modes != 1)
    throw UsageError(command + " needs exactly one of --max-msdm, --max-msdm2, --max-mos, " + fixed);
  if (!b.calibration.empty() && std::isnan(b.max_mos)) throw UsageError("--calibration applies to --max-mos only");
  if (!b.metric.empty() && (!std::isnan(b.max_msdm) || !std::isnan(b.max_msdm2)))
    throw UsageError("--metric is implied by --max-msdm / --max-msdm2");
  for (double v : {b.max_msdm, b.max_msdm2})
    if (!std::isnan(v) && !(v > 0.0)) throw UsageError("a metric budget must be positive");
}

ScoreBudget resolve_budget(const BudgetCli& b, ScoreMetric fallback) {
  ScoreBudget budget;
  if (!std::isnan(b.max_msdm)) {
    budget = {ScoreMetric::msdm, b.max_msdm};
  } else if (!std::isnan(b.max_msdm2)) {
    budget = {ScoreMetric::msdm2, b.max_msdm2};
  } else if (!std::isnan(b.max_mos)) {
    if (b.calibration.empty() && b.metric == "msdm2")
      throw UsageError("--max-mos with MSDM2 needs --calibration FILE (the seed's curve is fitted for MSDM only)");
    budget = budget_from_mos(b.max_mos, b.calibration);
    if (!b.metric.empty() && b.metric != score_metric_name(budget.metric))
      throw UsageError("--metric " + b.metric + " but the calibration file is for " + score_metric_name(budget.metric));
  } else {
    budget.metric = b.metric.empty() ? fallback : b.metric == "msdm2" ? ScoreMetric::msdm2 : ScoreMetric::msdm;
  }
  return budget;
}

void add_mos_json(nlohmann::ordered_json& j, const BudgetCli& b, ScoreMetric metric, double value) {
  if (!std::isnan(b.max_mos)) j["max_mos"] = b.max_mos;
  if (metric == ScoreMetric::msdm && b.calibration.empty()) j["mos"] = psychometric(value);  // seed eq. 17
}

}  // namespace msdm::tool
