// msdm simplify IN OUT: decimation under a perceptual budget (issue 3).
#include "commands.h"

#include "control/mesh_score.h"
#include "control/simplify.h"
#include "metric/mesh_io.h"
#include "metric/msdm2.h"
#include "metric/surface.h"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <memory>

namespace msdm::tool {

namespace {

struct SimplifyCli {
  std::string input, output;
  BudgetCli budget;
  double target_ratio = -1;
  long long target_vertices = -1;
  std::string order = "perceptual";
  bool symmetric = false;
  double geometry_cap = -1;  // not given: the library's default (kDefaultGeometryCap with a count)
  int relax = 2;
  int threads = 0;
  bool json = false;
};

int run(const SimplifyCli& o) {
  const int targets = (o.target_vertices >= 0) + (o.target_ratio >= 0);
  if (targets > 1) throw UsageError("simplify takes one of --target-vertices, --target-ratio");
  check_budget(o.budget, targets == 1, "simplify", "--target-vertices, --target-ratio");
  if (o.target_ratio >= 0 && !(o.target_ratio > 0 && o.target_ratio <= 1))
    throw UsageError("--target-ratio takes a number in (0, 1]");
  // A count with no --metric orders by MSDM2; --max-mos without a calibration
  // file is an MSDM budget through the seed's curve (eq. 17).
  const ScoreBudget b = resolve_budget(o.budget, ScoreMetric::msdm2);
  if (o.geometry_cap > 0 && (targets == 0 || o.order == "quadric"))
    throw UsageError("--geometry-cap needs --target-vertices or --target-ratio, and the perceptual order");
  if (o.symmetric && b.metric != ScoreMetric::msdm2)
    throw UsageError("--symmetric is a mode of MSDM2 (MSDM's projection mode has one direction)");
  ensure_not_input(o.output, {o.input});
  check_output(o.output, true);

  SimplifyOptions opt;
  opt.order = o.order == "quadric" ? CollapseOrder::quadric : CollapseOrder::perceptual;
  opt.symmetric = o.symmetric;
  if (o.geometry_cap >= 0) opt.geometry_cap = o.geometry_cap;
  opt.relax_sweeps = o.relax;
  opt.msdm2.threads = o.threads;
  opt.msdm.threads = o.threads;
  opt.metric = b.metric == ScoreMetric::msdm ? EngineMetric::msdm : EngineMetric::msdm2;
  const double budget = b.value > 0 ? b.value : -1;
  if (b.metric == ScoreMetric::msdm) opt.max_msdm = b.value;
  else opt.max_msdm2 = b.value;
  std::string metric = score_metric_name(b.metric);
  if (o.symmetric) metric = "msdm2_symmetric";

  LoadReport loaded;
  Mesh reference = load_input(o.input, &loaded);  // --weld: joined copies left out (add_weld(*c, true))
  if (is_stl_path(o.output)) {
    // The result is numbered as the STL reads back (its value is the file's);
    // the isolated vertices it keeps could not be written.
    opt.number_by_faces = true;
    const std::size_t isolated = loaded.isolated_vertices;
    if (isolated)
      throw Error(fmt::format("{}: STL keeps no vertex list, so the input's {} isolated vert{}, which simplify "
                              "keeps, would be lost; write .off, .ply or .obj",
                              o.output, isolated, isolated == 1 ? "ex" : "ices"));
  }
  // Counts are of the vertices in the files (isolated ones included), as the
  // JSON reports them; with --weld, of the welded mesh (the joined copies are
  // left out of the input and the output).
  if (o.target_vertices >= 0) opt.target_vertices = std::size_t(std::max<long long>(o.target_vertices, 1));
  if (o.target_ratio >= 0)
    opt.target_vertices =
        std::max<std::size_t>(1, std::size_t(std::llround(o.target_ratio * double(reference.n_vertices()))));
  const bool terminal = isatty(STDERR_FILENO);
  const auto t0 = std::chrono::steady_clock::now();
  if (terminal) {
    // Padded to one width: each line overwrites the last one whole.
    auto show = [&](const std::string& line) {
      if (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(1)) return;
      std::cerr << fmt::format("\r{:<64}", line) << std::flush;
    };
    opt.progress = [&, show](std::size_t vertices, double value) {
      show(value >= 0.0 ? fmt::format("simplify: {} vertices, {} {:.4f}", vertices, metric, value)
                        : fmt::format("simplify: {} vertices (quadric order; scored at the end)", vertices));
    };
    opt.cap_progress = [show](std::size_t vertices) {
      show(fmt::format("simplify: geometry cap's quadric pass, {} vertices", vertices));
    };
    opt.ranking_progress = [show](std::size_t ranked, std::size_t total) {
      show(fmt::format("simplify: ranking the collapses, {} of {} vertices", ranked, total));
    };
    opt.relax_progress = [show](std::size_t visited, std::size_t total) {
      show(fmt::format("simplify: relaxing the vertices, {} of {}", visited, total));
    };
  }

  Mesh mesh = reference;
  const SimplifyResult res = simplify(reference, mesh, opt);
  const double cap_factor = geometry_cap_factor(opt);
  if (terminal && std::chrono::steady_clock::now() - t0 >= std::chrono::seconds(1)) std::cerr << "\n";
  const double value = res.value;
  if (budget > 0 && res.collapses == 0 && res.value > budget)
    throw Error(fmt::format("simplify: {} scores {} {:.6g} against itself, over the budget {:g}, so nothing "
                            "can be removed within it (projection ties between coincident vertices; see README); "
                            "no output written",
                            o.input, metric, res.value, budget));
  if (budget > 0 && res.value > budget)
    throw Error(fmt::format("simplify: the result re-measured scores {} {:.17g}, over the budget {:g}, after {} "
                            "runs; no output written",
                            metric, res.value, budget, res.runs));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  save_mesh(o.output, mesh);
  if (opt.target_vertices > 0) {
    if (opt.target_vertices >= res.vertices_in)
      note(fmt::format("the target of {} vertices is not below the input's {}: nothing removed", opt.target_vertices,
                       res.vertices_in));
    else if (res.vertices_out > opt.target_vertices)
      note(fmt::format("stopped at {} vertices, above the target of {}: no collapse is left that keeps the mesh "
                       "manifold and flips no face without moving a boundary vertex or one that spans the bounding "
                       "box",
                       res.vertices_out, opt.target_vertices));
  }

  if (o.json) {
    nlohmann::ordered_json j;
    j["input"] = o.input;
    j["output"] = o.output;
    j["metric"] = metric;
    j["value"] = value;
    j["budget"] = budget > 0 ? nlohmann::ordered_json(budget) : nlohmann::ordered_json(nullptr);
    add_mos_json(j, o.budget, b.metric, value);
    j["vertices"] = {{"input", res.vertices_in}, {"output", res.vertices_out}};
    j["faces"] = {{"input", res.faces_in}, {"output", res.faces_out}};
    j["collapses"] = res.collapses;
    j["seconds"] = seconds;
    j["order"] = o.order;
    j["refused_by_budget"] = res.refused_by_budget;
    j["runs"] = res.runs;
    j["engines"] = res.engines;
    if (cap_factor > 0)
      j["geometry_cap"] = {{"factor", cap_factor},
                           {"start", res.start_cap},
                           {"final", res.final_cap},
                           {"raises", res.cap_raises},
                           {"max_quadric_error", res.max_quadric_error}};
    if (res.relax_sweeps > 0)
      j["relax"] = {{"rounds", res.relax_rounds},
                    {"sweeps", res.relax_sweeps},
                    {"tried", res.relax_tried},
                    {"moved", res.relax_moved},
                    {"tracked_before", res.relax_from},
                    {"tracked_after", res.tracked_value}};
    std::cout << json_text(j) << "\n";
  } else {
    std::cout << fmt::format("{} -> {}\n", o.input, o.output);
    std::cout << fmt::format("vertices  {} -> {} ({:.1f}%)\n", res.vertices_in, res.vertices_out,
                             100.0 * double(res.vertices_out) / double(std::max<std::size_t>(res.vertices_in, 1)));
    std::cout << fmt::format("faces     {} -> {}\n", res.faces_in, res.faces_out);
    std::cout << fmt::format("{:<9} {:.17g}{}\n", metric, value,
                             budget > 0 ? fmt::format(" (budget {:g})", budget) : std::string());
    std::cout << fmt::format("collapses {} ({} order)\n", res.collapses, o.order);
    if (cap_factor > 0)
      std::cout << fmt::format("geometry  quadric error cap {:.6g} ({:g} x quadric order's largest) -> {:.6g} ({} "
                               "raises), largest made {:.6g}\n",
                               res.start_cap, cap_factor, res.final_cap, res.cap_raises, res.max_quadric_error);
    if (res.relax_sweeps > 0)
      std::cout << fmt::format("relaxed   {} of {} tries kept in {} sweep{}{} (tracked {} {:.6g} -> {:.6g})\n",
                               res.relax_moved, res.relax_tried, res.relax_sweeps, res.relax_sweeps == 1 ? "" : "s",
                               res.relax_rounds > 1 ? fmt::format(", {} rounds", res.relax_rounds) : std::string(),
                               metric, res.relax_from, res.tracked_value);
    std::cout << fmt::format("time      {:.3f} s\n", seconds);
  }
  return 0;
}

}  // namespace

std::function<int()> add_simplify(CLI::App& app) {
  auto o = std::make_shared<SimplifyCli>();
  CLI::App* c = app.add_subcommand("simplify", "Decimate as far as a perceptual budget allows (or to a count)");
  c->add_option("IN", o->input, "input mesh: OFF, PLY, OBJ or STL")->required();
  c->add_option("OUT", o->output, "output mesh (format by extension)")->required();
  add_budget_limits(*c, o->budget);
  add_weld(*c, true);
  c->add_option("--target-vertices", o->target_vertices, "stop at this many vertices")->check(positive_number());
  c->add_option("--target-ratio", o->target_ratio, "stop at this fraction of the input's vertices")
      ->check(finite_number());
  c->add_option("--order", o->order, "collapse order: perceptual (default) or quadric")
      ->check(CLI::IsMember({"perceptual", "quadric"}));
  c->add_flag("--symmetric", o->symmetric,
              "budget, order and report by the symmetric MSDM2 (mean of both directions)");
  c->add_option("--geometry-cap", o->geometry_cap,
                fmt::format("perceptual order among collapses of quadric error at most F times the largest that "
                            "quadric decimation to the same count makes (closer to the input's shape; with --target-*: "
                            "default {:g}; 0: none)",
                            kDefaultGeometryCap))
      ->check(non_negative_number());
  c->add_option("--relax", o->relax,
                "sweeps moving each kept vertex to its quadric's optimum where the score does not rise "
                "(default 2; 0: vertices stay where the collapses left them)")
      ->check(CLI::Range(0, 100));
  add_budget_metric(*c, o->budget, "--target-*", ScoreMetric::msdm2);
  c->add_option("--threads", o->threads, "threads (default: all cores)")->check(CLI::Range(0, 1024));
  c->add_flag("--json", o->json, "print one JSON object");
  return [o] {
    set_threads(o->threads);
    return run(*o);
  };
}

}  // namespace msdm::tool
