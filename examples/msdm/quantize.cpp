// msdm quantize IN OUT: uniform position quantization with the fewest bits
// that keep the mesh within a perceptual budget (or a given bit depth); with
// --adaptive, octree cells with their own bit depths (control/adaptive_bit_search.h).
#include "commands.h"

#include "algorithms/adaptive_quantize.h"
#include "algorithms/quantize.h"
#include "control/adaptive_bit_search.h"
#include "control/bit_search.h"
#include "control/mesh_score.h"
#include "metric/mesh_io.h"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <iostream>
#include <map>
#include <memory>

namespace msdm::tool {

namespace {

struct QuantizeOptions {
  std::string input, output;
  BudgetCli budget;
  int bits = 0;
  int min_bits = 4, max_bits = 24;
  int threads = 0;
  bool json = false;
  bool adaptive = false;
  int octree_depth = 2;
  std::size_t leaf_vertices = 64;
  std::string cell_order = "ratio";
};

int run_quantize(const QuantizeOptions& o) {
  set_threads(o.threads);
  check_budget(o.budget, o.bits != 0, "quantize", "--bits");
  if (o.min_bits > o.max_bits) throw UsageError("--min-bits must not exceed --max-bits");
  if (o.adaptive && o.bits != 0) throw UsageError("--adaptive searches the bits: give a budget, not --bits");
  ensure_not_input(o.output, {o.input});
  check_output(o.output, true);

  const bool search = o.bits == 0;
  const ScoreBudget budget = resolve_budget(o.budget);

  Mesh mesh = load_input(o.input);
  check_stl_output(o.output, mesh);
  const MeshScorer scorer(mesh, budget.metric, o.threads);
  auto score = [&](const Mesh& m) { return scorer.score(m); };

  int bits = o.bits;
  double value = 0.0;
  std::vector<std::pair<int, double>> curve;
  bool monotone = true;
  BitSearchOptions so;
  so.min_bits = o.min_bits;
  so.max_bits = o.max_bits;
  AdaptiveSearchResult ad;
  if (o.adaptive) {
    AdaptiveSearchOptions ao;
    ao.uniform = so;
    ao.octree.max_depth = o.octree_depth;
    ao.octree.leaf_vertices = o.leaf_vertices;
    ao.threads = o.threads;
    ao.order = o.cell_order == "vertices" ? CellOrder::most_vertices : CellOrder::best_ratio;
    ad = search_adaptive_bits(mesh, scorer, budget.value, ao);
  }
  if (search) {
    const BitSearchResult r = o.adaptive ? ad.uniform : search_bits(mesh, score, budget.value, so);
    if (!r.found)
      throw Error(fmt::format("{}: no bit depth up to {} keeps {} within {:.6g} ({} bits: {:.6g})", o.input,
                              o.max_bits, score_metric_name(budget.metric), budget.value, r.curve.back().first,
                              r.curve.back().second));
    bits = r.bits;
    value = r.value;
    curve = r.curve;
    monotone = r.monotone;
  }
  {
    std::string none;  // the depths whose copy kept no surface (curve: +infinity; JSON: null)
    for (const auto& [b, s] : curve)
      if (std::isinf(s)) none += (none.empty() ? "" : ", ") + std::to_string(b);
    if (!none.empty())
      note(fmt::format("{}: at {} bits every face collapses to zero area: no surface is left to score, so those "
                       "depths count as over the budget",
                       o.input, none));
  }
  Mesh out = mesh;
  const QuantizationReport q = quantize_positions(out, bits);
  if (!search) {
    value = score(out);
    curve.emplace_back(bits, value);
  }
  const Mesh& written = o.adaptive ? ad.quantized : out;
  save_mesh(o.output, written);
  if (o.adaptive && ad.bits.total() >= ad.uniform_bits)
    note(fmt::format("{}: the adaptive layout takes {} bits, not fewer than the uniform {} bits' {} (its header of {} "
                     "bits outweighs what the cells save); quantize without --adaptive for the smaller encoding",
                     o.output, ad.bits.total(), bits, ad.uniform_bits, ad.bits.header()));
  const FaceChanges faces = face_changes(mesh, written);
  if (faces.collapsed || faces.flipped)
    note(fmt::format("{}: {} of {} faces {} to zero area and {} {} over (normal turned by more than 90 "
                     "degrees){}",
                     o.output, faces.collapsed, mesh.n_faces(), faces.collapsed == 1 ? "collapses" : "collapse",
                     faces.flipped, faces.flipped == 1 ? "folds" : "fold",
                     (o.adaptive ? ad.value : value) == 0.0
                         ? "; the score is 0 all the same: the metrics compare curvature, which nothing changes "
                           "within a flat region"
                         : ""));

  const double maxdim = scorer.reference().maxdim();
  if (o.json) {
    nlohmann::ordered_json j;
    j["bits"] = bits;
    j["metric"] = score_metric_name(budget.metric);
    j["value"] = value;
    j["step"] = q.step;
    j["max_error"] = q.max_error;
    j["rms_error"] = q.rms_error;
    j["curve"] = nlohmann::ordered_json::array();
    for (const auto& [b, s] : curve) j["curve"].push_back({b, s});
    if (search) {
      j["budget"] = budget.value;
      j["monotone"] = monotone;
    }
    add_mos_json(j, o.budget, budget.metric, value);
    j["max_coordinate_error"] = q.max_coordinate_error;
    j["maxdim"] = maxdim;
    j["vertices"] = out.n_vertices();
    j["faces"] = {{"collapsed", faces.collapsed}, {"flipped", faces.flipped}};  // of the mesh written
    j["input"] = o.input;
    j["output"] = o.output;
    if (o.adaptive) {
      // The mesh written to OUT; the fields above describe uniform
      // quantization at the same budget.
      nlohmann::ordered_json a;
      a["value"] = ad.value;
      a["total_bits"] = ad.bits.total();
      a["payload_bits"] = ad.bits.payload;
      a["header_bits"] = ad.bits.header();
      a["uniform_bits"] = ad.uniform_bits;
      a["bits_per_vertex"] = double(ad.bits.total()) / double(mesh.n_vertices());
      a["uniform_bits_per_vertex"] = double(ad.uniform_bits) / double(mesh.n_vertices());
      a["saved_fraction"] = 1.0 - double(ad.bits.total()) / double(ad.uniform_bits);
      a["max_error"] = ad.report.max_error;
      a["rms_error"] = ad.report.rms_error;
      a["max_coordinate_error"] = ad.report.max_coordinate_error;
      a["octree_depth"] = o.octree_depth;
      a["leaf_vertices"] = o.leaf_vertices;
      a["nodes"] = ad.tree.nodes;
      a["leaves"] = ad.tree.leaves.size();
      a["cell_order"] = o.cell_order;
      a["incremental"] = ad.incremental;
      a["trials"] = ad.trials;
      a["probes"] = ad.probes;
      a["kept"] = ad.kept;
      a["undone"] = ad.undone;
      a["passes"] = ad.passes;
      a["uniform_seconds"] = ad.uniform_seconds;
      a["seconds"] = ad.seconds;
      a["cells"] = nlohmann::ordered_json::array();
      for (std::size_t i = 0; i < ad.tree.leaves.size(); ++i) {
        const OctreeCell& c = ad.tree.leaves[i];
        if (c.vertices.empty()) continue;
        a["cells"].push_back({{"depth", c.depth},
                              {"index", {c.index[0], c.index[1], c.index[2]}},
                              {"vertices", c.vertices.size()},
                              {"bits", ad.leaf_bits[i]}});
      }
      j["adaptive"] = a;
    }
    std::cout << json_text(j) << "\n";
  } else {
    std::cout << fmt::format("input            {}  ({} vertices, maxdim {:.6g})\n", o.input, out.n_vertices(), maxdim);
    if (search)
      std::cout << fmt::format("budget           {} <= {:.6g}{}\n", score_metric_name(budget.metric), budget.value,
                               std::isnan(o.budget.max_mos) ? "" : fmt::format("  (predicted opinion score <= {:.6g})", o.budget.max_mos));
    std::cout << fmt::format("bits             {}\n", bits);
    std::cout << fmt::format("{:<16} {:.6g}\n", score_metric_name(budget.metric), value);
    std::cout << fmt::format("step             {:.6g}  ({:.3g} of maxdim)\n", q.step, q.step / maxdim);
    std::cout << fmt::format("max error        {:.6g}  (rms {:.6g})\n", q.max_error, q.rms_error);
    std::cout << "curve           ";
    for (const auto& [b, s] : curve)
      std::cout << (std::isinf(s) ? fmt::format(" {}:no-surface", b) : fmt::format(" {}:{:.4g}", b, s));
    std::cout << (monotone ? "" : "  (not monotone)") << "\n";
    if (o.adaptive) {
      std::map<int, std::size_t> histogram;  // bits -> vertices
      for (std::size_t i = 0; i < ad.tree.leaves.size(); ++i)
        if (!ad.tree.leaves[i].vertices.empty()) histogram[ad.leaf_bits[i]] += ad.tree.leaves[i].vertices.size();
      std::cout << fmt::format("adaptive         {} cells (octree depth <= {}, <= {} vertices per leaf), {} trials, {} kept{}\n",
                               ad.cells, o.octree_depth, o.leaf_vertices, ad.trials, ad.kept,
                               ad.incremental ? " (incremental engine)" : "");
      std::cout << "  bits:vertices ";
      for (const auto& [b, n] : histogram) std::cout << fmt::format(" {}:{}", b, n);
      std::cout << "\n";
      std::cout << fmt::format("  {:<14} {:.6g}\n", score_metric_name(budget.metric), ad.value);
      std::cout << fmt::format("  total bits     {}  ({:.4g} per vertex; header {})\n", ad.bits.total(),
                               double(ad.bits.total()) / double(mesh.n_vertices()), ad.bits.header());
      std::cout << fmt::format("  uniform bits   {}  ({:.4g} per vertex at {} bits): {:+.2f} %\n", ad.uniform_bits,
                               double(ad.uniform_bits) / double(mesh.n_vertices()), bits,
                               100.0 * (double(ad.bits.total()) / double(ad.uniform_bits) - 1.0));
      std::cout << fmt::format("  max error      {:.6g}  (rms {:.6g})\n", ad.report.max_error, ad.report.rms_error);
    }
    std::cout << "output           " << o.output << "\n";
  }
  return 0;
}

}  // namespace

std::function<int()> add_quantize(CLI::App& app) {
  auto o = std::make_shared<QuantizeOptions>();
  CLI::App* c = app.add_subcommand("quantize", "Quantize positions with the fewest bits within a perceptual budget");
  c->add_option("IN", o->input, "input mesh")->required();
  c->add_option("OUT", o->output, "output mesh (dequantized positions)")->required();
  add_budget_limits(*c, o->budget);
  c->add_option("--bits", o->bits, "quantize with this many bits (no search)")->check(CLI::Range(1, max_quantization_bits));
  add_budget_metric(*c, o->budget, "--bits");
  c->add_option("--min-bits", o->min_bits, "first bit depth of the search (default 4)")->check(CLI::Range(1, max_quantization_bits));
  c->add_option("--max-bits", o->max_bits, "last bit depth of the search (default 24)")->check(CLI::Range(1, max_quantization_bits));
  CLI::Option* adaptive = c->add_flag("--adaptive", o->adaptive,
              "octree cells with their own bit depth, lowered from the uniform answer while within the budget; "
              "OUT gets that mesh, JSON field \"adaptive\"");
  c->add_option("--octree-depth", o->octree_depth, "with --adaptive: deepest octree level (default 2)")
      ->check(CLI::Range(0, max_octree_depth))
      ->needs(adaptive);
  c->add_option("--leaf-vertices", o->leaf_vertices,
                "with --adaptive: a cell with at most this many vertices is not split (default 64)")
      ->check(non_negative_number())
      ->needs(adaptive);
  c->add_option("--cell-order", o->cell_order,
                "with --adaptive: next cell lowered: ratio (most bits saved per score increase, default) or "
                "vertices (passes, most vertices first)")
      ->check(CLI::IsMember({"ratio", "vertices"}))
      ->needs(adaptive);
  add_threads_json(*c, o->threads, o->json);
  add_weld(*c);
  return [o] { return run_quantize(*o); };
}

}  // namespace msdm::tool
