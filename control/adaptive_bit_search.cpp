#include "control/adaptive_bit_search.h"

#include "metric/engine.h"
#include "metric/msdm2.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <numeric>
#include <string>

namespace msdm {

AdaptiveSearchResult search_adaptive_bits(const Mesh& mesh, const MeshScorer& scorer, double budget,
                                          const AdaptiveSearchOptions& o) {
  if (!(budget > 0.0)) throw Error("adaptive bit search: the budget must be positive, got " + std::to_string(budget));
  if (o.min_bits < 1 || o.min_bits > max_quantization_bits)
    throw Error("adaptive bit search: min_bits must be in [1, " + std::to_string(max_quantization_bits) + "], got " +
                std::to_string(o.min_bits));
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  AdaptiveSearchResult r;
  // 1. The uniform answer.
  r.uniform = search_bits(mesh, [&](const Mesh& m) { return scorer.score(m); }, budget, o.uniform);
  r.uniform_seconds = r.seconds = since(start);
  if (!r.uniform.found) return r;
  r.found = true;
  const int q_star = r.uniform.bits;
  r.uniform_bits = uniform_quantization_bits(mesh.n_vertices(), q_star);

  // 2. Every cell at q*: exactly uniform quantization to q*.
  r.tree = build_octree(mesh, o.octree);
  const Octree& tree = r.tree;
  r.leaf_bits.assign(tree.leaves.size(), 0);
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < tree.leaves.size(); ++i)
    if (!tree.leaves[i].vertices.empty()) {
      r.leaf_bits[i] = q_star;
      order.push_back(i);
    }
  r.cells = order.size();
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return tree.leaves[a].vertices.size() > tree.leaves[b].vertices.size();
  });
  Mesh working = mesh;
  quantize_adaptive(working, tree, r.leaf_bits);

  std::unique_ptr<Msdm2Engine> engine;
  double current = r.uniform.value;
  if (scorer.metric() == ScoreMetric::msdm2) {
    Msdm2Options mo;
    mo.threads = o.threads;
    engine = std::make_unique<Msdm2Engine>(mesh, working, mo);
    current = engine->value();
    r.incremental = true;
  }
  // Sets cell i to `bits` in the working mesh and returns the new score.
  auto set_cell = [&](std::size_t i, int bits) {
    quantize_cell(mesh, tree, i, bits, working);
    if (engine) {
      engine->moved(tree.leaves[i].vertices);
      return engine->value();
    }
    return scorer.score(working);
  };

  std::vector<char> active(tree.leaves.size(), 0);
  for (std::size_t i : order) active[i] = r.leaf_bits[i] > o.min_bits;
  std::vector<std::size_t> history;  // kept trials, in order
  auto report = [&] {
    if (o.progress) o.progress(r.trials, history.size(), current);
  };
  // One trial: cell i one bit lower; kept within budget, else undone (with the
  // engine the undo is another update, back to the kept state whose score is
  // `current`) and the cell frozen.
  auto trial = [&](std::size_t i) {
    const int bits = r.leaf_bits[i] - 1;
    const double s = set_cell(i, bits);
    ++r.trials;
    bool kept = s <= budget;
    if (kept) {
      r.leaf_bits[i] = bits;
      current = s;
      history.push_back(i);
      if (bits <= o.min_bits) active[i] = 0;
    } else {
      if (engine) set_cell(i, bits + 1);
      else quantize_cell(mesh, tree, i, bits + 1, working);
      active[i] = 0;
    }
    report();
    return kept;
  };

  if (o.order == CellOrder::most_vertices) {
    // 3. Passes, most vertices first.
    while (o.max_passes <= 0 || int(r.passes) < o.max_passes) {
      std::size_t kept_this_pass = 0;
      for (std::size_t i : order)
        if (active[i]) kept_this_pass += trial(i);
      ++r.passes;
      if (kept_this_pass == 0) break;
    }
  } else {
    // 3. Greedy by bits saved per increase of value^3 (the pooled mean, eq. 15).
    std::vector<double> increase(tree.leaves.size(), 0.0);
    auto probe = [&](std::size_t i) {
      const int bits = r.leaf_bits[i];
      const double s = set_cell(i, bits - 1);
      ++r.trials;
      ++r.probes;
      if (engine) set_cell(i, bits);
      else quantize_cell(mesh, tree, i, bits, working);
      increase[i] = s * s * s - current * current * current;
      if (s > budget) active[i] = 0;  // it cannot fit now, nor after more cells are lowered
      report();
    };
    for (std::size_t i : order)
      if (active[i]) probe(i);
    for (;;) {
      // Best ratio 3 V / increase; an increase <= 0 ranks first (by bits saved).
      std::size_t best = tree.leaves.size();
      double best_key = 0.0;
      bool best_free = false;
      for (std::size_t i : order) {
        if (!active[i]) continue;
        const double saved = 3.0 * double(tree.leaves[i].vertices.size());
        const bool free = !(increase[i] > 0.0);
        const double key = free ? saved : saved / increase[i];
        if (best == tree.leaves.size() || (free && !best_free) || (free == best_free && key > best_key)) {
          best = i;
          best_key = key;
          best_free = free;
        }
      }
      if (best == tree.leaves.size()) break;
      if (trial(best) && active[best]) probe(best);
    }
  }
  r.kept = history.size();
  r.tracked_value = current;
  engine.reset();

  // 4. Re-measured from scratch; kept trials undone while over budget.
  r.value = scorer.score(working);
  while (r.value > budget && !history.empty()) {
    const std::size_t i = history.back();
    history.pop_back();
    ++r.leaf_bits[i];
    quantize_cell(mesh, tree, i, r.leaf_bits[i], working);
    ++r.undone;
    r.value = scorer.score(working);
  }
  if (r.value > budget)  // all undone: the uniform state, measured within budget in step 1
    throw Error("adaptive bit search: the uniform state re-measured over the budget (" + std::to_string(r.value) + ")");

  r.quantized = mesh;
  r.report = quantize_adaptive(r.quantized, tree, r.leaf_bits);
  r.bits = r.report.bits;
  r.seconds = since(start);
  return r;
}

}  // namespace msdm
