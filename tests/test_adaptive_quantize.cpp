// Spatially adaptive quantization (algorithms/adaptive_quantize), its search
// (control/adaptive_bit_search) and `msdm quantize --adaptive`.
#include "algorithms/adaptive_quantize.h"
#include "algorithms/quantize.h"
#include "control/adaptive_bit_search.h"
#include "control/bit_search.h"
#include "control/mesh_score.h"
#include "metric/mesh_io.h"
#include "metric/msdm.h"
#include "metric/msdm2.h"
#include "support.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <map>

using namespace msdm;
using nlohmann::json;

namespace {

// A sphere whose x > 0 half is rough (radial noise) and x < 0 half smooth:
// the rough half masks quantization noise (MSDM's structure terms), so it
// can take fewer bits than the smooth one at the same budget.
Mesh half_rough(int levels = 4) {
  Mesh m = test::make_sphere(1.0, levels);
  std::uint64_t state = 12345;
  for (auto v : m.vertices()) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    const double u = double(state >> 11) / double(1ull << 53);  // [0, 1)
    const Mesh::Point p = m.point(v);
    if (p[0] > 0.0) m.set_point(v, p * (1.0 + 0.03 * (2.0 * u - 1.0)));
  }
  return m;
}

// Bits of distinct depths over the leaves, a fixed pattern.
std::vector<int> pattern_bits(const Octree& t) {
  std::vector<int> b(t.leaves.size(), 0);
  for (std::size_t i = 0; i < b.size(); ++i)
    if (!t.leaves[i].vertices.empty()) b[i] = 3 + int((i * 7) % 9);  // 3..11
  return b;
}

std::string q(const std::string& s) { return "\"" + s + "\""; }

/// The search's result re-measured from scratch against the input (MSDM or
/// MSDM2, one direction): equal to its reported value and within the budget.
void check_remeasured(const Mesh& input, const AdaptiveSearchResult& r, ScoreMetric metric, double budget) {
  const Surface a = Surface::from_mesh(input), b = Surface::from_mesh(r.quantized);
  const double again = metric == ScoreMetric::msdm ? msdm::msdm(a, b).value : msdm2(a, b, false).value;
  CHECK(again == doctest::Approx(r.value).epsilon(1e-12));
  CHECK(again <= budget);
}

/// Bits taken off the non-empty cells, from q bits each.
std::size_t bits_lowered(const AdaptiveSearchResult& r, int q) {
  std::size_t lowered = 0;
  for (std::size_t i = 0; i < r.tree.leaves.size(); ++i)
    if (!r.tree.leaves[i].vertices.empty()) {
      CHECK(r.leaf_bits[i] <= q);
      lowered += std::size_t(q - r.leaf_bits[i]);
    }
  return lowered;
}

}  // namespace

TEST_CASE("octree: every vertex in exactly one leaf, which contains it; the split rule holds") {
  const Mesh m = half_rough();
  OctreeOptions oo;
  oo.max_depth = 3;
  oo.leaf_vertices = 20;
  const Octree t = build_octree(m, oo);
  const QuantizationFrame f = quantization_frame(m);
  CHECK(t.frame.range == f.range);
  REQUIRE(t.leaf_of_vertex.size() == m.n_vertices());
  std::size_t total = 0, at_max = 0;
  for (std::size_t i = 0; i < t.leaves.size(); ++i) {
    const OctreeCell& c = t.leaves[i];
    total += c.vertices.size();
    CHECK(c.size == doctest::Approx(f.range / std::pow(2.0, c.depth)).epsilon(1e-15));
    // Only the depth limit keeps a cell of more than leaf_vertices vertices.
    if (c.depth < oo.max_depth) CHECK(c.vertices.size() <= oo.leaf_vertices);
    at_max += c.depth == oo.max_depth;
    for (int v : c.vertices) {
      CHECK(t.leaf_of_vertex[std::size_t(v)] == int(i));
      const Mesh::Point p = m.point(Mesh::VertexHandle(v));
      for (int k = 0; k < 3; ++k) {
        CHECK(p[k] >= c.lo[k] - 1e-12);
        // Half-open cells, except the cube's far faces.
        const bool far_face = c.index[std::size_t(k)] == (1 << c.depth) - 1;
        if (far_face) CHECK(p[k] <= c.lo[k] + c.size + 1e-12);
        else CHECK(p[k] < c.lo[k] + c.size + 1e-12);
      }
    }
  }
  CHECK(total == m.n_vertices());
  CHECK(at_max > 0);  // 2562 vertices over the ~56 cells of depth 2 the sphere meets: ~46 each, > 20
  // A full octree: every internal node has 8 children, so nodes = (8 leaves - 1) / 7.
  CHECK(t.nodes * 7 == 8 * t.leaves.size() - 1);
  // Depth 0: one cell, the whole cube.
  OctreeOptions one;
  one.max_depth = 0;
  const Octree t0 = build_octree(m, one);
  CHECK(t0.leaves.size() == 1);
  CHECK(t0.nodes == 1);
  CHECK(t0.leaves[0].vertices.size() == m.n_vertices());
  oo.max_depth = max_octree_depth + 1;
  CHECK_THROWS_AS(build_octree(m, oo), Error);
}

TEST_CASE("adaptive quantization: every vertex on its cell's global grid, within step/2; all at q is uniform q") {
  const Mesh original = half_rough();
  OctreeOptions oo;
  oo.max_depth = 2;
  oo.leaf_vertices = 50;
  const Octree t = build_octree(original, oo);
  const std::vector<int> bits = pattern_bits(t);
  Mesh m = original;
  const AdaptiveQuantizationReport r = quantize_adaptive(m, t, bits);
  const QuantizationFrame f = quantization_frame(original);
  double max_coord = 0.0, max_euclid = 0.0, sum_sq = 0.0;
  std::map<int, std::size_t> seen;  // bits -> vertices
  for (auto v : m.vertices()) {
    const int qb = bits[std::size_t(t.leaf_of_vertex[std::size_t(v.idx())])];
    ++seen[qb];
    const double step = f.range / (std::pow(2.0, qb) - 1.0);  // Draco: 2^q - 1 steps over the largest side
    const Mesh::Point a = original.point(v), b = m.point(v);
    for (int c = 0; c < 3; ++c) {
      const double idx = (b[c] - f.origin[c]) / step;
      CHECK(std::abs(idx - std::round(idx)) < 1e-6);
      CHECK(idx > -1e-6);
      CHECK(idx < std::pow(2.0, qb) - 1.0 + 1e-6);
      CHECK(std::abs(a[c] - b[c]) <= step / 2 * (1 + 1e-9));
      max_coord = std::max(max_coord, std::abs(a[c] - b[c]));
    }
    max_euclid = std::max(max_euclid, (a - b).norm());
    sum_sq += (a - b).sqrnorm();
  }
  CHECK(seen.size() >= 5);  // the pattern really mixes depths
  CHECK(r.max_coordinate_error == doctest::Approx(max_coord));
  CHECK(r.max_error == doctest::Approx(max_euclid));
  CHECK(r.rms_error == doctest::Approx(std::sqrt(sum_sq / double(m.n_vertices()))));

  // Every cell at 9 bits: bit for bit quantize_positions(9).
  std::vector<int> nine(t.leaves.size(), 9);
  Mesh a = original, b = original;
  quantize_adaptive(a, t, nine);
  quantize_positions(b, 9);
  bool same = true;
  for (auto v : a.vertices()) same &= a.point(v) == b.point(v);
  CHECK(same);

  std::vector<int> bad = bits;
  for (std::size_t i = 0; i < bad.size(); ++i)
    if (!t.leaves[i].vertices.empty()) {
      bad[i] = 0;
      break;
    }
  Mesh c = original;
  CHECK_THROWS_AS(quantize_adaptive(c, t, bad), Error);
  CHECK_THROWS_AS(quantize_adaptive(c, t, std::vector<int>(t.leaves.size() + 1, 8)), Error);
}

TEST_CASE("adaptive quantization: the bit accounting matches a recount") {
  const Mesh m = half_rough();
  OctreeOptions oo;
  oo.max_depth = 3;
  oo.leaf_vertices = 80;
  const Octree t = build_octree(m, oo);
  const std::vector<int> bits = pattern_bits(t);
  const AdaptiveBitCount b = count_adaptive_bits(t, bits);
  // Recount vertex by vertex, and the header from its definition.
  std::uint64_t payload = 0;
  for (auto v : m.vertices()) payload += 3u * std::uint64_t(bits[std::size_t(t.leaf_of_vertex[std::size_t(v.idx())])]);
  std::size_t nonempty = 0;
  for (const OctreeCell& c : t.leaves) nonempty += !c.vertices.empty();
  const std::uint64_t count_width = std::uint64_t(std::ceil(std::log2(double(m.n_vertices()) + 1.0)));  // 2562 -> 12
  CHECK(count_width == 12);
  CHECK(b.payload == payload);
  CHECK(nonempty < t.leaves.size());  // the sphere leaves cells of the cube empty
  CHECK(b.structure == (8 * t.leaves.size() - 1) / 7);
  CHECK(b.occupancy == t.leaves.size());
  CHECK(b.counts == count_width * nonempty);
  CHECK(b.depths == 5u * nonempty);
  CHECK(b.total() == payload + (8 * t.leaves.size() - 1) / 7 + t.leaves.size() + (count_width + 5u) * nonempty);
  CHECK(uniform_quantization_bits(m.n_vertices(), 11) == 3u * 11u * m.n_vertices() + 5u);
  // All cells at q: the payload of uniform q, plus the tree's header.
  const AdaptiveBitCount all11 = count_adaptive_bits(t, std::vector<int>(t.leaves.size(), 11));
  CHECK(all11.payload + 5u == uniform_quantization_bits(m.n_vertices(), 11));
}

TEST_CASE("adaptive bit search (MSDM, full evaluations): within budget re-measured, fewer bits than uniform") {
  const Mesh m = half_rough();
  const MeshScorer scorer(m, ScoreMetric::msdm);
  AdaptiveSearchOptions o;
  // 8 cells; the cube's mid plane x = -1 + 2.06 / 2 nearly separates the halves.
  o.octree.max_depth = 1;
  o.octree.leaf_vertices = 64;
  const double budget = 0.25;
  const AdaptiveSearchResult r = search_adaptive_bits(m, scorer, budget, o);
  REQUIRE(r.found);
  CHECK_FALSE(r.incremental);
  // The uniform start is the bit search's answer.
  const BitSearchResult u = search_bits(m, [&](const Mesh& x) { return scorer.score(x); }, budget);
  CHECK(r.uniform.bits == u.bits);
  CHECK(r.uniform_bits == uniform_quantization_bits(m.n_vertices(), u.bits));
  check_remeasured(m, r, ScoreMetric::msdm, budget);  // MSDM of the result against the input
  CHECK(r.value == r.tracked_value);  // trials are full evaluations: no drift, nothing undone
  CHECK(r.undone == 0);
  // The accounting of the result, and fewer bits than uniform at the same budget.
  CHECK(r.bits.total() == count_adaptive_bits(r.tree, r.leaf_bits).total());
  CHECK(r.kept > 0);
  CHECK(r.bits.total() < r.uniform_bits);
  // No cell above q*, and the kept trials are the bits lowered.
  CHECK(bits_lowered(r, u.bits) == r.kept);
  // The rough half (x > 0) ends with fewer bits per vertex than the smooth one.
  double bits_rough = 0, bits_smooth = 0;
  std::size_t n_rough = 0, n_smooth = 0;
  for (auto v : m.vertices()) {
    const int b = r.leaf_bits[std::size_t(r.tree.leaf_of_vertex[std::size_t(v.idx())])];
    if (m.point(v)[0] > 0.0) bits_rough += b, ++n_rough;
    else bits_smooth += b, ++n_smooth;
  }
  CHECK(bits_rough / double(n_rough) < bits_smooth / double(n_smooth));
  CHECK_THROWS_AS(search_adaptive_bits(m, scorer, 0.0, o), Error);
}

TEST_CASE("adaptive bit search, most-vertices order: passes, within budget re-measured") {
  const Mesh m = half_rough();
  const MeshScorer scorer(m, ScoreMetric::msdm);
  AdaptiveSearchOptions o;
  o.octree.max_depth = 1;
  o.order = CellOrder::most_vertices;
  const double budget = 0.25;
  const AdaptiveSearchResult r = search_adaptive_bits(m, scorer, budget, o);
  REQUIRE(r.found);
  CHECK(r.probes == 0);
  CHECK(r.passes >= 2);  // the last pass kept nothing
  check_remeasured(m, r, ScoreMetric::msdm, budget);
  CHECK(bits_lowered(r, r.uniform.bits) == r.kept);
  // Each pass tries every active cell once: cells + kept trials at most.
  CHECK(r.trials <= r.cells + r.kept);
  CHECK(r.bits.payload + 5u <= r.uniform_bits);
}

TEST_CASE("adaptive bit search (MSDM2, incremental engine): within budget re-measured from scratch") {
  const Mesh m = half_rough();
  const MeshScorer scorer(m, ScoreMetric::msdm2);
  AdaptiveSearchOptions o;
  o.octree.max_depth = 2;
  o.octree.leaf_vertices = 64;
  const double budget = 0.3;
  const AdaptiveSearchResult r = search_adaptive_bits(m, scorer, budget, o);
  REQUIRE(r.found);
  CHECK(r.incremental);
  check_remeasured(m, r, ScoreMetric::msdm2, budget);
  // The engine followed the trials: its score of the kept state is the full one.
  if (r.undone == 0) CHECK(r.tracked_value == doctest::Approx(r.value).epsilon(1e-9));
  CHECK(r.kept > 0);
  CHECK(r.bits.total() < r.uniform_bits);
}

TEST_CASE("msdm quantize --adaptive: JSON, the output meets the budget, usage errors") {
  const std::string in = test::temp_path("aq_in.off"), out = test::temp_path("aq_out.ply");
  const Mesh m = half_rough();
  save_mesh(in, m);
  std::string o, e;
  REQUIRE(test::run_tool("quantize " + q(in) + " " + q(out) +
                             " --max-msdm 0.25 --adaptive --octree-depth 1 --json",
                         &o, &e) == 0);
  const json j = json::parse(o);
  // The uniform contract is kept.
  for (const char* k : {"bits", "metric", "value", "step", "max_error", "rms_error", "curve"}) CHECK(j.contains(k));
  CHECK(j["value"].get<double>() <= 0.25);
  REQUIRE(j.contains("adaptive"));
  const json& a = j["adaptive"];
  CHECK(a["value"].get<double>() <= 0.25);
  CHECK(a["total_bits"].get<std::uint64_t>() < a["uniform_bits"].get<std::uint64_t>());
  CHECK(a["uniform_bits"].get<std::uint64_t>() == uniform_quantization_bits(m.n_vertices(), j["bits"].get<int>()));
  CHECK(a["total_bits"].get<std::uint64_t>() ==
        a["payload_bits"].get<std::uint64_t>() + a["header_bits"].get<std::uint64_t>());
  CHECK(a["bits_per_vertex"].get<double>() ==
        doctest::Approx(a["total_bits"].get<double>() / double(m.n_vertices())));
  std::uint64_t payload = 0, vertices = 0;
  for (const auto& c : a["cells"]) {
    payload += 3u * c["bits"].get<std::uint64_t>() * c["vertices"].get<std::uint64_t>();
    vertices += c["vertices"].get<std::uint64_t>();
    CHECK(c["bits"].get<int>() <= j["bits"].get<int>());
  }
  CHECK(payload == a["payload_bits"].get<std::uint64_t>());
  CHECK(vertices == m.n_vertices());
  // The written mesh is the one scored.
  const Mesh written = load_mesh(out);
  REQUIRE(written.n_vertices() == m.n_vertices());
  const double score = msdm::msdm(Surface::from_mesh(m), Surface::from_mesh(written)).value;
  CHECK(score == doctest::Approx(a["value"].get<double>()).epsilon(1e-9));
  CHECK(score <= 0.25);

  CHECK(e.find("adaptive layout takes") == std::string::npos);  // it saves here: no note

  // A uniformly noisy sphere: every cell keeps the uniform bits, so the
  // octree's header only adds; the note says so and names the counts.
  {
    const std::string even = test::temp_path("aq_even.off");
    save_mesh(even, test::add_noise(test::make_sphere(1.0, 3), 0.01, 9));
    REQUIRE(test::run_tool("quantize " + q(even) + " " + q(out) + " --max-msdm 0.25 --adaptive --json", &o, &e) == 0);
    const json u = json::parse(o)["adaptive"];
    REQUIRE(u["total_bits"].get<std::uint64_t>() >= u["uniform_bits"].get<std::uint64_t>());
    CHECK(e.find("the adaptive layout takes " + std::to_string(u["total_bits"].get<std::uint64_t>()) +
                 " bits, not fewer than the uniform") != std::string::npos);
    CHECK(e.find("header of " + std::to_string(u["header_bits"].get<std::uint64_t>()) + " bits") != std::string::npos);
  }

  CHECK(test::run_tool("quantize " + q(in) + " " + q(out) + " --bits 8 --adaptive", &o, &e) == 2);
  CHECK(test::run_tool("quantize " + q(in) + " " + q(out) + " --max-msdm 0.2 --octree-depth 3", &o, &e) == 2);
  CHECK(test::run_tool("quantize " + q(in) + " " + q(out) + " --max-msdm 0.2 --adaptive --octree-depth 11", &o, &e) == 2);
}
