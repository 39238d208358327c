#include "control/bit_search.h"

#include "metric/surface.h"

#include <algorithm>
#include <limits>
#include <map>
#include <string>

namespace msdm {

BitSearchResult search_bits(const Mesh& mesh, const std::function<double(const Mesh&)>& score, double budget,
                            const BitSearchOptions& o) {
  if (!(budget > 0.0)) throw Error("bit search: the budget must be positive, got " + std::to_string(budget));
  if (o.max_bits > max_quantization_bits || o.min_bits < 1 || o.min_bits > o.max_bits || o.confirm_bits < 0)
    throw Error("bit search: inconsistent bit range " + std::to_string(o.min_bits) + ".." + std::to_string(o.max_bits));
  std::map<int, double> curve;
  auto eval = [&](int q) {
    auto it = curve.find(q);
    if (it != curve.end()) return it->second;
    Mesh copy = mesh;
    quantize_positions(copy, q);
    // Every face collapsed to a segment or a point: nothing of the surface is
    // left to see, and the metrics refuse such a mesh (they would measure
    // curvature where there is none): over any budget.
    const double s = has_area(copy) ? score(copy) : std::numeric_limits<double>::infinity();
    curve[q] = s;
    return s;
  };
  BitSearchResult r;
  int q = o.min_bits;
  if (eval(q) <= budget) {
    // Already within budget: go down until q - 1 is over it.
    while (q > 1 && eval(q - 1) <= budget) --q;
    r.found = true;
  } else {
    while (q < o.max_bits) {
      ++q;
      if (eval(q) <= budget) {
        r.found = true;
        break;
      }
    }
  }
  if (r.found) {
    r.bits = q;
    r.value = curve[q];
    for (int extra = 1; extra <= o.confirm_bits && q + extra <= max_quantization_bits; ++extra) eval(q + extra);
  }
  double previous = 0.0;
  bool first = true;
  for (const auto& [bits, value] : curve) {
    if (!first && value > previous) r.monotone = false;
    previous = value;
    first = false;
    r.curve.emplace_back(bits, value);
  }
  return r;
}

}  // namespace msdm
