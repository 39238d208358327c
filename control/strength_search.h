// Perceptual watermarking: the strongest mark (algorithms/watermark.h,
// Cho-Prost-Jung method I) whose score stays within a budget, and the
// robustness of a mark under the standard attacks (algorithms/attacks.h).
#pragma once

#include "algorithms/watermark.h"
#include "control/mesh_score.h"
#include "metric/mesh.h"

#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace msdm {

struct StrengthSearchOptions {
  double min_strength = 0.005;  ///< weakest alpha tried
  double max_strength = 0.45;   ///< strongest alpha tried
  double tolerance = 0.001;     ///< bisection stops when the bracket is this narrow
};

/// One evaluated strength.
struct StrengthSample {
  double strength = 0.0;
  double value = 0.0;     ///< score of the marked mesh
  bool exact = false;     ///< the marked mesh decodes to the payload exactly
};

struct StrengthSearchResult {
  bool found = false;     ///< min_strength is within the budget and decodes exactly
  double strength = 0.0;  ///< the largest accepted alpha found
  double value = 0.0;     ///< its score
  Mesh marked;            ///< the mesh marked with that alpha
  EmbedReport embed;      ///< what embedding it did
  std::vector<StrengthSample> curve;  ///< every scored alpha, increasing
  int unreachable = 0;    ///< alphas refused because some bin cannot reach them (not in the curve)
  bool monotone = true;   ///< scores of the curve do not decrease with alpha
};

/// Marks copies of `mesh` with `payload` under `key` and bisects alpha on
/// [min_strength, max_strength] for the largest alpha whose mark decodes
/// exactly and whose score (by `score`) is at most `budget`; an alpha that
/// some bin cannot reach (StrengthUnreachable) is refused. The bisection
/// assumes that acceptance is monotone in alpha; `monotone` reports whether
/// the evaluated scores were. Throws msdm::Error when the budget is not
/// positive or the strengths are not 0 < min <= max < 0.5, and whatever
/// embed_watermark or `score` throws.
StrengthSearchResult search_strength(const Mesh& mesh, const std::string& key, const std::vector<int>& payload,
                                     const std::function<double(const Mesh&)>& score, double budget,
                                     const StrengthSearchOptions& options = {});

/// One row of the robustness table.
struct AttackOutcome {
  std::string name;
  double parameter = 0.0;
  bool has_parameter = true;
  double ber = 0.0;        ///< bit error rate of the detection after the attack
  double value = 0.0;      ///< score of the attacked mesh against the marked one (NaN: not scored, see note)
  std::string metric;      ///< the metric of `value` (projection mode when the connectivity changed)
  std::size_t vertices = 0;  ///< vertex count of the attacked mesh
  std::string note;        ///< why detection or scoring could not run (empty when both ran)
};

/// The simplification step of the attacks run_attacks makes: a copy of
/// `mesh` simplified by msdm::simplify (control/simplify.h) in quadric order
/// (CollapseOrder::quadric) to `target_vertices`, with no budget (the
/// metric engine does not run). It stops above the target only when no legal
/// collapse is left (boundary vertices and vertices on the bounding box are
/// kept). Throws msdm::Error as simplify().
Mesh simplify_attack_step(const Mesh& mesh, std::size_t target_vertices);

/// Applies every attack of standard_attacks(seed, simplify_attack_step) to `marked`, detects the
/// N = payload.size() bit mark with `key` and scores the attacked mesh with
/// `scorer` (built on `marked`: score() when the attack keeps the
/// connectivity, score_any() otherwise; the reordered mesh is scored with its
/// vertex order restored, as score()). A detection that cannot run (the
/// attacked mesh has too few vertices for N bins) gives BER NaN and its
/// reason in `note`.
std::vector<AttackOutcome> run_attacks(const Mesh& marked, const std::string& key, const std::vector<int>& payload,
                                       const MeshScorer& scorer, std::uint64_t seed = 1);

}  // namespace msdm
