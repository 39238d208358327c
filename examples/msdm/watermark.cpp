// msdm watermark embed|detect|attack: the blind vertex-norm watermark of Cho,
// Prost and Jung (2007, method I) with its strength chosen by the metric.
#include "commands.h"

#include "algorithms/watermark.h"
#include "control/mesh_score.h"
#include "control/strength_search.h"
#include "metric/mesh_io.h"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <iostream>
#include <memory>

namespace msdm::tool {

namespace {

struct WatermarkOptions {
  std::string input, output;
  std::string key, payload;
  std::size_t bits = 0;
  BudgetCli budget;
  double strength = NAN;
  std::uint64_t seed = 1;
  int threads = 0;
  bool json = false;
};

std::vector<int> payload_of(const std::string& text) {
  try {
    return parse_payload(text);
  } catch (const Error& e) {
    throw UsageError(std::string("--payload: ") + e.what());
  }
}

void require_key(const WatermarkOptions& o) {
  if (o.key.empty()) throw UsageError("--key must not be empty");
}

nlohmann::ordered_json margins_json(const std::vector<double>& margins) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (double m : margins) a.push_back(m);
  return a;
}

double min_abs(const std::vector<double>& v) {
  double m = INFINITY;
  for (double x : v) m = std::min(m, std::abs(x));
  return m;
}

int run_embed(const WatermarkOptions& o) {
  set_threads(o.threads);
  require_key(o);
  const std::vector<int> payload = payload_of(o.payload);
  check_budget(o.budget, !std::isnan(o.strength), "watermark embed", "--strength");
  if (!std::isnan(o.strength) && !(o.strength > 0.0 && o.strength < 0.5))
    throw UsageError("--strength must be in (0, 0.5)");
  ensure_not_input(o.output, {o.input});
  check_output(o.output, true);

  const bool search = std::isnan(o.strength);
  const ScoreBudget budget = resolve_budget(o.budget);

  const Mesh mesh = load_input(o.input);
  check_stl_output(o.output, mesh);
  const MeshScorer scorer(mesh, budget.metric, o.threads);
  auto score = [&](const Mesh& m) { return scorer.score(m); };

  double strength = o.strength, value = 0.0;
  Mesh marked;
  EmbedReport report;
  std::vector<StrengthSample> curve;
  bool monotone = true;
  if (search) {
    StrengthSearchResult r = search_strength(mesh, o.key, payload, score, budget.value);
    if (!r.found)
      throw Error(fmt::format("{}: even the weakest strength {} exceeds {} {:.6g} (score {:.6g}) or does not decode",
                              o.input, StrengthSearchOptions{}.min_strength, score_metric_name(budget.metric),
                              budget.value, r.curve.empty() ? NAN : r.curve.front().value));
    strength = r.strength;
    value = r.value;
    marked = std::move(r.marked);
    report = r.embed;
    curve = r.curve;
    monotone = r.monotone;
  } else {
    marked = mesh;
    report = embed_watermark(marked, o.key, payload, strength);
    value = score(marked);
  }
  const Detection d = detect_watermark(marked, o.key, payload.size());
  if (d.payload != payload)
    throw Error(fmt::format("{}: the mark with strength {:.6g} does not decode exactly ({} passes): use a higher "
                            "strength or fewer bits",
                            o.input, strength, report.passes));
  save_mesh(o.output, marked);

  if (o.json) {
    nlohmann::ordered_json j;
    j["strength"] = strength;
    j["metric"] = score_metric_name(budget.metric);
    j["value"] = value;
    j["bits"] = payload.size();
    if (search) {
      j["budget"] = budget.value;
      j["curve"] = nlohmann::ordered_json::array();
      for (const auto& s : curve) j["curve"].push_back({s.strength, s.value});
      j["monotone"] = monotone;
    }
    add_mos_json(j, o.budget, budget.metric, value);
    j["passes"] = report.passes;
    j["converged"] = report.converged;
    j["min_margin"] = min_abs(d.margins);
    j["vertices"] = marked.n_vertices();
    j["input"] = o.input;
    j["output"] = o.output;
    std::cout << json_text(j) << "\n";
  } else {
    std::cout << fmt::format("input            {}  ({} vertices)\n", o.input, marked.n_vertices());
    std::cout << fmt::format("payload          {} bits\n", payload.size());
    if (search) std::cout << fmt::format("budget           {} <= {:.6g}\n", score_metric_name(budget.metric), budget.value);
    std::cout << fmt::format("strength         {:.6g}  ({} pass{}{})\n", strength, report.passes,
                             report.passes == 1 ? "" : "es", report.converged ? "" : ", not all bins reached the target");
    std::cout << fmt::format("{:<16} {:.6g}\n", score_metric_name(budget.metric), value);
    std::cout << fmt::format("decodes          exactly, smallest margin {:.4g}\n", min_abs(d.margins));
    if (search) {
      std::cout << "curve           ";
      for (const auto& s : curve) std::cout << fmt::format(" {:.4g}:{:.4g}", s.strength, s.value);
      std::cout << (monotone ? "" : "  (not monotone)") << "\n";
    }
    std::cout << "output           " << o.output << "\n";
  }
  return 0;
}

int run_detect(const WatermarkOptions& o) {
  set_threads(o.threads);
  require_key(o);
  if (o.bits == 0) throw UsageError("--bits must be at least 1");
  const Mesh mesh = load_input(o.input);
  const Detection d = detect_watermark(mesh, o.key, o.bits);
  if (o.json) {
    nlohmann::ordered_json j;
    j["payload"] = payload_string(d.payload);
    j["margins"] = margins_json(d.margins);
    std::cout << json_text(j) << "\n";
  } else {
    std::cout << "payload          " << payload_string(d.payload) << "\n";
    std::cout << fmt::format("smallest margin  {:.4g}\n", min_abs(d.margins));
  }
  return 0;
}

int run_attack(const WatermarkOptions& o) {
  set_threads(o.threads);
  require_key(o);
  const std::vector<int> payload = payload_of(o.payload);
  const Mesh mesh = load_input(o.input);
  const ScoreMetric metric = o.budget.metric == "msdm2" ? ScoreMetric::msdm2 : ScoreMetric::msdm;
  const double clean = bit_error_rate(detect_watermark(mesh, o.key, payload.size()).payload, payload);
  const MeshScorer scorer(mesh, metric, o.threads);
  const std::vector<AttackOutcome> rows = run_attacks(mesh, o.key, payload, scorer, o.seed);
  auto number_or_null = [](double v) { return std::isnan(v) ? nlohmann::ordered_json() : nlohmann::ordered_json(v); };
  if (o.json) {
    nlohmann::ordered_json j;
    j["attacks"] = nlohmann::ordered_json::array();
    for (const AttackOutcome& r : rows) {
      nlohmann::ordered_json a;
      a["name"] = r.name;
      a["parameter"] = r.has_parameter ? nlohmann::ordered_json(r.parameter) : nlohmann::ordered_json();
      a["ber"] = number_or_null(r.ber);
      a["value"] = number_or_null(r.value);
      a["metric"] = r.metric;
      a["vertices"] = r.vertices;
      if (!r.note.empty()) a["note"] = r.note;
      j["attacks"].push_back(a);
    }
    j["clean_ber"] = clean;
    j["bits"] = payload.size();
    j["seed"] = o.seed;
    std::cout << json_text(j) << "\n";
  } else {
    std::cout << fmt::format("input            {}  ({} vertices), {} bits, BER without attack {:.4g}\n", o.input,
                             mesh.n_vertices(), payload.size(), clean);
    std::cout << fmt::format("{:<16} {:>10} {:>8} {:>12}  {}\n", "attack", "parameter", "BER", "score", "metric");
    for (const AttackOutcome& r : rows)
      std::cout << fmt::format("{:<16} {:>10} {:>8} {:>12}  {}{}\n", r.name,
                               r.has_parameter ? fmt::format("{:g}", r.parameter) : std::string("-"),
                               std::isnan(r.ber) ? std::string("-") : fmt::format("{:.4f}", r.ber),
                               std::isnan(r.value) ? std::string("-") : fmt::format("{:.6g}", r.value), r.metric,
                               r.note.empty() ? "" : "  (" + r.note + ")");
  }
  return 0;
}

}  // namespace

std::function<int()> add_watermark(CLI::App& app) {
  auto o = std::make_shared<WatermarkOptions>();
  CLI::App* w = app.add_subcommand("watermark", "Blind vertex-norm watermark (Cho, Prost, Jung 2007, method I)");
  w->require_subcommand(1);
  auto threads = [&](CLI::App* c) {
    add_threads_json(*c, o->threads, o->json);
    add_weld(*c);
  };
  CLI::App* e = w->add_subcommand("embed", "Embed a payload with the strongest mark within a perceptual budget");
  e->add_option("IN", o->input, "input mesh")->required();
  e->add_option("OUT", o->output, "output (marked) mesh")->required();
  e->add_option("--key", o->key, "secret key (any string): chooses which bin carries which bit")->required();
  e->add_option("--payload", o->payload, "the bits, a string of 0 and 1")->required();
  add_budget_limits(*e, o->budget);
  e->add_option("--strength", o->strength, "embed with this alpha (no search), in (0, 0.5)")
      ->check(finite_number());
  add_budget_metric(*e, o->budget, "--strength");
  threads(e);
  CLI::App* d = w->add_subcommand("detect", "Read an N-bit mark with the key alone (blind)");
  d->add_option("IN", o->input, "mesh to read")->required();
  d->add_option("--key", o->key, "secret key of the embedding")->required();
  d->add_option("--bits", o->bits, "payload length N")->required()->check(positive_number());
  threads(d);
  CLI::App* a = w->add_subcommand("attack", "Bit error rates of a marked mesh under the standard attacks");
  a->add_option("IN", o->input, "marked mesh")->required();
  a->add_option("--key", o->key, "secret key of the embedding")->required();
  a->add_option("--payload", o->payload, "the embedded bits")->required();
  a->add_option("--metric", o->budget.metric, "score of the attacked meshes: msdm (default) or msdm2")
      ->check(CLI::IsMember({"msdm", "msdm2"}));
  a->add_option("--seed", o->seed, "seed of the random attacks (default 1)")->check(non_negative_number());
  threads(a);
  return [o, e, d, a] {
    if (e->parsed()) return run_embed(*o);
    if (d->parsed()) return run_detect(*o);
    if (a->parsed()) return run_attack(*o);
    return 2;
  };
}

}  // namespace msdm::tool
