// Perceptual quantization: the fewest bits of uniform position quantization
// (algorithms/quantize.h) whose score stays within a budget.
#pragma once

#include "algorithms/quantize.h"
#include "metric/mesh.h"

#include <functional>
#include <utility>
#include <vector>

namespace msdm {

struct BitSearchOptions {
  int min_bits = 4;      ///< first bit depth evaluated
  int max_bits = 24;     ///< last bit depth tried before giving up
  /// Bit depths evaluated above the chosen one, for the curve and the
  /// monotonicity check (they cannot change the choice).
  int confirm_bits = 2;
};

struct BitSearchResult {
  bool found = false;   ///< some q in [1, max_bits] is within the budget
  int bits = 0;         ///< the fewest bits within the budget (when found)
  double value = 0.0;   ///< its score
  /// Every bit depth evaluated and its score, in increasing bits; +infinity
  /// where the quantized copy has no surface left (every face collapsed to
  /// zero area: not scored, over any budget).
  std::vector<std::pair<int, double>> curve;
  /// The scores of the curve do not increase with the bits.
  bool monotone = true;
};

/// Quantizes copies of `mesh` to q bits for q = min_bits, min_bits + 1, ...
/// and scores them with `score` until one is within `budget` (score <=
/// budget); that q is the answer and q - 1 has been evaluated over the
/// budget. When min_bits itself is within budget, lower depths are evaluated
/// down to the first one over the budget (or 1 bit). Then `confirm_bits`
/// more depths are evaluated above q. Throws msdm::Error when the options
/// are inconsistent (min_bits outside [1, max_bits], max_bits above
/// max_quantization_bits) or the budget is not positive, and whatever
/// quantize_positions or `score` throws.
BitSearchResult search_bits(const Mesh& mesh, const std::function<double(const Mesh&)>& score, double budget,
                            const BitSearchOptions& options = {});

}  // namespace msdm
