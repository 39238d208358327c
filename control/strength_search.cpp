#include "control/strength_search.h"

#include "algorithms/attacks.h"
#include "control/simplify.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace msdm {

StrengthSearchResult search_strength(const Mesh& mesh, const std::string& key, const std::vector<int>& payload,
                                     const std::function<double(const Mesh&)>& score, double budget,
                                     const StrengthSearchOptions& o) {
  if (!(budget > 0.0)) throw Error("strength search: the budget must be positive, got " + std::to_string(budget));
  if (!(o.min_strength > 0.0 && o.min_strength <= o.max_strength && o.max_strength < 0.5) || !(o.tolerance > 0.0))
    throw Error("strength search: strengths must satisfy 0 < min <= max < 0.5");
  StrengthSearchResult r;
  auto eval = [&](double alpha, Mesh& marked, EmbedReport& report) {
    marked = mesh;
    try {
      report = embed_watermark(marked, key, payload, alpha);
    } catch (const StrengthUnreachable&) {
      ++r.unreachable;  // some bin cannot be pushed that far: refused, not scored
      return false;
    }
    StrengthSample s;
    s.strength = alpha;
    s.exact = detect_watermark(marked, key, payload.size()).payload == payload;
    s.value = score(marked);
    r.curve.push_back(s);
    return s.exact && s.value <= budget;
  };
  Mesh marked;
  EmbedReport report;
  auto accept = [&](double alpha) {
    if (!eval(alpha, marked, report)) return false;
    r.found = true;
    r.strength = alpha;
    r.value = r.curve.back().value;
    r.marked = marked;
    r.embed = report;
    return true;
  };
  if (!accept(o.max_strength)) {
    if (o.min_strength < o.max_strength && accept(o.min_strength)) {
      // Bisection on alpha: lo accepted, hi refused.
      double lo = o.min_strength, hi = o.max_strength;
      while (hi - lo > o.tolerance) {
        const double mid = 0.5 * (lo + hi);
        (accept(mid) ? lo : hi) = mid;
      }
    }
  }
  std::sort(r.curve.begin(), r.curve.end(),
            [](const StrengthSample& a, const StrengthSample& b) { return a.strength < b.strength; });
  for (std::size_t i = 1; i < r.curve.size(); ++i)
    if (r.curve[i].value < r.curve[i - 1].value) r.monotone = false;
  return r;
}

Mesh simplify_attack_step(const Mesh& mesh, std::size_t target_vertices) {
  SimplifyOptions o;
  o.order = CollapseOrder::quadric;
  o.max_msdm2 = 0.0;  // no budget: the engine does not run
  o.target_vertices = target_vertices;
  Mesh c = mesh;
  simplify(mesh, c, o);
  return c;
}

std::vector<AttackOutcome> run_attacks(const Mesh& marked, const std::string& key, const std::vector<int>& payload,
                                       const MeshScorer& scorer, std::uint64_t seed) {
  std::vector<AttackOutcome> out;
  for (const Attack& a : standard_attacks(seed, simplify_attack_step)) {
    const Mesh attacked = a.apply(marked);
    AttackOutcome o;
    o.name = a.name;
    o.parameter = a.parameter;
    o.has_parameter = a.has_parameter;
    o.vertices = attacked.n_vertices();
    try {
      o.ber = bit_error_rate(detect_watermark(attacked, key, payload.size()).payload, payload);
    } catch (const Error& e) {
      o.ber = std::numeric_limits<double>::quiet_NaN();
      o.note = e.what();
    }
    // An attack whose result cannot be scored (a quantization that leaves
    // no triangle with an area, say) keeps its row: no value, and why.
    try {
      if (a.name == "reordering") {
        // Positions are unchanged: score the attacked mesh with its vertices put
        // back in the marked mesh's order (the permutation is known), because
        // the projection mode cannot tell coincident vertices (split
        // non-manifold vertices) apart.
        std::vector<int> order;
        const Mesh again = reorder_vertices(marked, seed, &order);
        Mesh back = marked;
        for (std::size_t i = 0; i < order.size(); ++i)
          back.set_point(back.vertex_handle(unsigned(order[i])), attacked.point(attacked.vertex_handle(unsigned(i))));
        (void)again;
        o.metric = score_metric_name(scorer.metric());
        o.value = scorer.score(back);
      } else if (a.keeps_connectivity) {
        o.metric = score_metric_name(scorer.metric());
        o.value = scorer.score(attacked);
      } else {
        o.metric = scorer.any_name();
        o.value = scorer.score_any(attacked);
      }
    } catch (const Error& e) {
      o.value = std::numeric_limits<double>::quiet_NaN();
      o.note += std::string(o.note.empty() ? "" : "; ") + "not scored: " + e.what();
    }
    out.push_back(std::move(o));
  }
  return out;
}

}  // namespace msdm
