// Spatially adaptive bit search (issue 5, Deliver 2, "Going further"): octree
// cells with their own bit depth (algorithms/adaptive_quantize.h), lowered
// one at a time while the score stays within the budget, against uniform
// quantization at the same budget (control/bit_search.h).
//
// The search:
//  1. q* = search_bits(mesh, budget): the fewest uniform bits within budget.
//  2. Every non-empty cell of build_octree(mesh) starts at q* (the mesh is
//     then exactly uniform quantization to q*, score measured by step 1).
//  3. Cells are lowered one bit at a time. A trial sets one cell one bit
//     lower and scores the mesh; it is kept when the score stays <= budget,
//     otherwise undone and the cell is frozen (lowering other cells only adds
//     distortion, so it is not tried again). A cell that reaches min_bits is
//     frozen too. Which cell is tried next (CellOrder):
//     - best_ratio (default): the active cell of most bits saved (3 V_c) per
//       increase of the cubed score. MSDM (eq. 15) and MSDM2 pool local
//       scores by a Minkowski mean of exponent 3, so value^3 is a mean over
//       windows and the increases of cells far apart add up: this is the
//       greedy of a knapsack whose capacity is budget^3 - value^3. Each
//       cell's increase is estimated by one probe (lower it, score, undo)
//       at the start and again after each kept trial of that cell (the
//       estimates of the other cells are kept: the increases are additive
//       as long as windows do not straddle cells).
//     - most_vertices: passes over the cells, most vertices first (ties:
//       leaf order), each active cell tried once per pass; the passes stop
//       when one keeps nothing (or after max_passes).
//  4. The result is re-measured from scratch; should that exceed the budget
//     (the incremental engine's value drifting from a full evaluation), the
//     last kept trials are undone, one by one, until it does not.
// A trial is scored by the incremental engine (metric/engine.h: the cell's
// vertices move in the working mesh, Msdm2Engine::moved(), value()) when the
// metric is MSDM2, and by a full evaluation (MeshScorer::score, msdm()) when
// it is MSDM, which has no incremental engine.
#pragma once

#include "algorithms/adaptive_quantize.h"
#include "control/bit_search.h"
#include "control/mesh_score.h"
#include "metric/mesh.h"

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

namespace msdm {

/// Which cell the search of search_adaptive_bits tries next (see above).
enum class CellOrder { best_ratio, most_vertices };

struct AdaptiveSearchOptions {
  OctreeOptions octree;      ///< the cells
  CellOrder order = CellOrder::best_ratio;
  BitSearchOptions uniform;  ///< the uniform search that gives the start q*
  int min_bits = 1;          ///< no cell goes below this depth
  int max_passes = 0;        ///< most_vertices: 0: until a pass keeps no trial
  int threads = 0;           ///< threads of the MSDM2 engine (<= 0: all cores; scores do not depend on it)
  /// Called after every trial with (trials so far, kept so far, current score).
  std::function<void(std::size_t, std::size_t, double)> progress;
};

struct AdaptiveSearchResult {
  bool found = false;              ///< the uniform search found q* (otherwise nothing else is set)
  BitSearchResult uniform;         ///< step 1
  Octree tree;                     ///< the cells
  std::vector<int> leaf_bits;      ///< bit depth per leaf of `tree` (0 for empty leaves)
  AdaptiveBitCount bits;           ///< accounting of the result (algorithms/adaptive_quantize.h)
  std::uint64_t uniform_bits = 0;  ///< uniform_quantization_bits(V, q*): uniform at the same budget
  double value = 0.0;              ///< score of the result, re-measured from scratch (<= budget)
  double tracked_value = 0.0;      ///< score of the last kept state as the trials measured it
  bool incremental = false;        ///< trials were scored by the incremental MSDM2 engine
  std::size_t cells = 0;           ///< non-empty leaves
  std::size_t trials = 0;          ///< cell trials scored (probes of best_ratio included)
  std::size_t probes = 0;          ///< best_ratio: trials that only estimated an increase
  std::size_t kept = 0;            ///< trials kept (bits lowered), before any undo of step 4
  std::size_t undone = 0;          ///< kept trials undone by step 4
  std::size_t passes = 0;          ///< most_vertices: passes made
  double uniform_seconds = 0.0;    ///< wall time of step 1
  double seconds = 0.0;            ///< wall time of the whole search
  Mesh quantized;                  ///< the adaptively quantized mesh
  AdaptiveQuantizationReport report;  ///< its errors (and `bits` again)
};

/// Runs the search above on `mesh` with `scorer` (built on `mesh`; its metric
/// decides how trials are scored) and `budget` (score <= budget). Throws
/// msdm::Error when the budget is not positive, min_bits is not in [1,
/// max_quantization_bits], and whatever search_bits, build_octree or the
/// metric throws.
AdaptiveSearchResult search_adaptive_bits(const Mesh& mesh, const MeshScorer& scorer, double budget,
                                          const AdaptiveSearchOptions& options = {});

}  // namespace msdm
