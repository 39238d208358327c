// The vertex-norm watermark of Cho, Prost and Jung (2007, method I), its
// strength search and attacks, and the `msdm watermark` command line.
#include "algorithms/attacks.h"
#include "algorithms/decimate.h"
#include "algorithms/watermark.h"
#include "control/mesh_score.h"
#include "control/simplify.h"
#include "control/strength_search.h"
#include "metric/mesh_io.h"
#include "metric/msdm.h"
#include "support.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <map>
#include <set>

using namespace msdm;
using nlohmann::json;

namespace {
// A sphere with smooth radial bumps: vertex norms spread over [0.7, 1.3].
Mesh bumpy(int levels = 4) {
  Mesh m = test::make_sphere(1.0, levels);
  for (auto v : m.vertices()) {
    const Mesh::Point p = m.point(v);
    const double r = 1.0 + 0.2 * std::sin(3.0 * p[0] + 1.0) * std::cos(2.0 * p[1]) + 0.1 * p[2] * p[2] * p[2];
    m.set_point(v, p * r);
  }
  return m;
}
std::vector<int> random_payload(std::size_t n, std::uint64_t seed) {
  SplitMix64 rng(seed);
  std::vector<int> p(n);
  for (int& b : p) b = int(rng.next() >> 63);
  return p;
}
std::string q(const std::string& s) { return "\"" + s + "\""; }
}  // namespace

TEST_CASE("splitmix64 and FNV-1a give their published values (platform-independent streams)") {
  SplitMix64 rng(0);
  CHECK(rng.next() == 0xe220a8397b1dcdafull);
  CHECK(rng.next() == 0x6e789e6aa1b965f4ull);
  CHECK(rng.next() == 0x06c45d188009454full);
  CHECK(key_seed("") == 0xcbf29ce484222325ull);
  CHECK(key_seed("a") == 0xaf63dc4c8601ec8cull);
  // below(n) is uniform: 60000 draws in 6 cells, each within 5 sigma of 10000.
  std::vector<int> cells(6, 0);
  for (int i = 0; i < 60000; ++i) ++cells[rng.below(6)];
  for (int c : cells) CHECK(std::abs(c - 10000) < 5 * 91);
}

TEST_CASE("bit mapping: a permutation that depends on the key") {
  const BitMapping a = bit_mapping("key one", 64), b = bit_mapping("key one", 64), c = bit_mapping("key two", 64);
  CHECK(std::set<int>(a.bin_of_bit.begin(), a.bin_of_bit.end()).size() == 64);
  CHECK(*std::min_element(a.bin_of_bit.begin(), a.bin_of_bit.end()) == 0);
  CHECK(*std::max_element(a.bin_of_bit.begin(), a.bin_of_bit.end()) == 63);
  CHECK(a.bin_of_bit == b.bin_of_bit);
  CHECK(a.scramble == b.scramble);
  CHECK(a.bin_of_bit != c.bin_of_bit);
}

TEST_CASE("norm bins: norms from the vertex mean, equal-width bins, normalised by the bin bounds") {
  const Mesh m = bumpy();
  const std::size_t n = 16;
  const NormBins b = norm_bins(m, n);
  Mesh::Point c(0, 0, 0);
  for (auto v : m.vertices()) c += m.point(v);
  c /= double(m.n_vertices());
  CHECK((b.centre - c).norm() < 1e-15);
  std::size_t total = 0;
  for (auto v : m.vertices()) {
    const int i = v.idx();
    const double rho = (m.point(v) - c).norm();
    CHECK(b.rho[i] == doctest::Approx(rho).epsilon(1e-14));
    // rho = rho_min + (bin + x) * width
    CHECK(b.rho_min + (b.bin[i] + b.x[i]) * b.width() == doctest::Approx(rho).epsilon(1e-12));
    CHECK(b.x[i] >= 0.0);
    CHECK(b.x[i] <= 1.0);
  }
  for (std::size_t k = 0; k < n; ++k) total += b.count[k];
  CHECK(total == m.n_vertices());
  CHECK_THROWS_AS(norm_bins(m, m.n_vertices() / min_vertices_per_bin + 1), Error);
  CHECK_THROWS_AS(norm_bins(test::make_sphere(1.0, 3), 8), Error);  // every norm equal
  // The refusal counts in the singular and the plural.
  Mesh tetra;
  std::vector<Mesh::VertexHandle> v;
  for (const Mesh::Point& p : {Mesh::Point(0, 0, 0), Mesh::Point(1, 0, 0), Mesh::Point(0, 1, 0), Mesh::Point(0, 0, 1)})
    v.push_back(tetra.add_vertex(p));
  tetra.add_face(v[0], v[2], v[1]);
  tetra.add_face(v[0], v[1], v[3]);
  tetra.add_face(v[1], v[2], v[3]);
  tetra.add_face(v[0], v[3], v[2]);
  CHECK_THROWS_WITH_AS(norm_bins(tetra, 1), "watermark: 1 bit needs at least 5 vertices (5 per bin); the mesh has 4",
                       Error);
  CHECK_THROWS_WITH_AS(norm_bins(tetra, 2), "watermark: 2 bits need at least 10 vertices (5 per bin); the mesh has 4",
                       Error);
}

TEST_CASE("embedding: every bin mean reaches 1/2 +/- alpha and the payload decodes exactly") {
  const Mesh original = bumpy();
  for (double alpha : {0.02, 0.08, 0.2}) {
    const std::vector<int> payload = random_payload(32, 5);
    Mesh m = original;
    const EmbedReport r = embed_watermark(m, "k", payload, alpha);
    CHECK(r.converged);
    const Detection d = detect_watermark(m, "k", payload.size());
    CHECK(d.payload == payload);
    CHECK(bit_error_rate(d.payload, payload) == 0.0);
    // The margins are the bins' means minus 1/2, recomputed from scratch on the
    // marked mesh, and the embedding's targets are met.
    const NormBins b = norm_bins(m, payload.size());
    const BitMapping map = bit_mapping("k", payload.size());
    for (std::size_t i = 0; i < payload.size(); ++i) {
      const double mean = b.mean[map.bin_of_bit[i]];
      const int symbol = payload[i] ^ map.scramble[i];
      if (symbol) CHECK(mean >= 0.5 + alpha - 1e-8);
      else CHECK(mean <= 0.5 - alpha + 1e-8);
      CHECK(d.margins[i] == doctest::Approx(map.scramble[i] ? 0.5 - mean : mean - 0.5));
    }
    // Vertices move only along their direction from the centre.
    const Mesh::Point c = norm_bins(original, payload.size()).centre;
    double worst = 0.0;
    for (auto v : m.vertices()) {
      const Mesh::Point a = (original.point(v) - c).normalized(), e = (m.point(v) - c).normalized();
      worst = std::max(worst, (a % e).norm());
    }
    CHECK(worst < 0.02);  // the centre itself moves a little between passes
  }
}

TEST_CASE("detection is invariant to rotation, uniform scale, translation and vertex reordering") {
  Mesh m = bumpy();
  const std::vector<int> payload = random_payload(48, 9);
  embed_watermark(m, "invariance", payload, 0.1);
  const Detection ref = detect_watermark(m, "invariance", payload.size());
  REQUIRE(ref.payload == payload);
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    Mesh t = m;
    const Similarity s = random_similarity(seed, 10.0);
    apply_similarity(t, s);
    const Detection d = detect_watermark(t, "invariance", payload.size());
    CHECK(d.payload == payload);
    for (std::size_t i = 0; i < payload.size(); ++i) CHECK(d.margins[i] == doctest::Approx(ref.margins[i]).epsilon(1e-9));
    std::vector<int> perm;
    const Mesh r = reorder_vertices(m, seed, &perm);
    CHECK(r.n_faces() == m.n_faces());
    CHECK(r.point(r.vertex_handle(0)) == m.point(m.vertex_handle(unsigned(perm[0]))));
    const Detection dr = detect_watermark(r, "invariance", payload.size());
    CHECK(dr.payload == payload);
    for (std::size_t i = 0; i < payload.size(); ++i) CHECK(dr.margins[i] == doctest::Approx(ref.margins[i]).epsilon(1e-9));
  }
}

TEST_CASE("a wrong key reads about half of the bits wrong, whatever the payload") {
  Mesh m = bumpy(5);
  const std::vector<int> ones(64, 1);
  embed_watermark(m, "right", ones, 0.1);
  REQUIRE(detect_watermark(m, "right", 64).payload == ones);
  double sum = 0.0;
  const int keys = 20;
  for (int k = 0; k < keys; ++k) sum += bit_error_rate(detect_watermark(m, "wrong " + std::to_string(k), 64).payload, ones);
  // Independent fair bits: mean over 20 x 64 bits has sigma 0.014.
  CHECK(sum / keys > 0.43);
  CHECK(sum / keys < 0.57);
}

TEST_CASE("noise: BER 0 when weak, partial at a third of the bin width, chance level when strong") {
  Mesh m = bumpy(5);
  const std::vector<int> payload = random_payload(32, 3);
  embed_watermark(m, "noise", payload, 0.1);
  auto ber_at = [&](double amplitude) {
    Mesh a = m;
    Mesh noisy = test::add_noise(a, amplitude, 17);
    return bit_error_rate(detect_watermark(noisy, "noise", payload.size()).payload, payload);
  };
  const NormBins b = norm_bins(m, payload.size());
  REQUIRE(b.width() > 0.012);
  REQUIRE(b.width() < 0.02);
  // Noise (per coordinate, uniform in [-a, a]) far below the bin width ~0.015
  // changes no bit; a third of it flips some; beyond the width the bins mix
  // and the detector reads chance.
  for (double a : {0.0002, 0.001, 0.002}) CHECK(ber_at(a) == 0.0);
  const double partial = ber_at(0.005);
  CHECK(partial > 0.0);
  CHECK(partial < 0.3);
  CHECK(ber_at(0.05) > 0.3);
}

TEST_CASE("embedding refuses bad payloads, strengths and meshes too small for N") {
  Mesh m = bumpy(2);  // 162 vertices
  CHECK_THROWS_AS(embed_watermark(m, "k", {}, 0.1), Error);
  CHECK_THROWS_AS(embed_watermark(m, "k", {0, 1, 2}, 0.1), Error);
  CHECK_THROWS_AS(embed_watermark(m, "k", {0, 1}, 0.0), Error);
  CHECK_THROWS_AS(embed_watermark(m, "k", {0, 1}, 0.5), Error);
  CHECK_THROWS_AS(embed_watermark(m, "k", std::vector<int>(40, 1), 0.1), Error);  // 40 x 5 > 162
  CHECK_THROWS_AS(parse_payload("01x1"), Error);
  CHECK_THROWS_AS(parse_payload(""), Error);
  CHECK(payload_string(parse_payload("0110")) == "0110");
}

TEST_CASE("strength search: the largest alpha within the budget, the next evaluated one over it") {
  const Mesh m = bumpy();
  const std::vector<int> payload = random_payload(24, 21);
  const MeshScorer scorer(m, ScoreMetric::msdm);
  auto fn = [&](const Mesh& x) { return scorer.score(x); };
  const double budget = 0.2;
  const StrengthSearchResult r = search_strength(m, "search", payload, fn, budget);
  REQUIRE(r.found);
  CHECK(r.value <= budget);
  CHECK(detect_watermark(r.marked, "search", payload.size()).payload == payload);
  // Recomputed from scratch: the same alpha gives the same mesh and score.
  Mesh again = m;
  embed_watermark(again, "search", payload, r.strength);
  CHECK(scorer.score(again) == r.value);
  // The bracket's upper end (within the tolerance) was refused.
  bool refused_above = false;
  for (const StrengthSample& s : r.curve)
    if (s.strength > r.strength && s.strength <= r.strength + StrengthSearchOptions{}.tolerance + 1e-12)
      refused_above |= s.value > budget || !s.exact;
  CHECK(refused_above);
  CHECK(r.monotone);
  CHECK_THROWS_AS(search_strength(m, "search", payload, fn, 0.0), Error);
}

TEST_CASE("attacks: distortionless ones keep the mark, the list and its scores") {
  Mesh m = bumpy();
  const std::vector<int> payload = random_payload(16, 4);
  embed_watermark(m, "attacks", payload, 0.15);
  const MeshScorer scorer(m, ScoreMetric::msdm);
  const std::vector<AttackOutcome> rows = run_attacks(m, "attacks", payload, scorer);
  REQUIRE(rows.size() == 15);
  std::map<std::string, int> count;
  for (const AttackOutcome& r : rows) {
    ++count[r.name];
    CHECK(std::isfinite(r.value));
    CHECK(r.value >= 0.0);
    if (r.name == "similarity" || r.name == "reordering") CHECK(r.ber == 0.0);
    if (r.name == "quantization" && r.parameter >= 11) CHECK(r.ber == 0.0);
    if (r.name == "simplification") {
      CHECK(r.metric == "msdm_projected");
      // msdm::simplify removes one vertex per collapse and stops at the
      // target; this closed sphere never runs out of legal collapses, so the
      // count is exact (no +-1).
      CHECK(r.vertices == std::size_t(std::llround(r.parameter * double(m.n_vertices()))));
      // The detection ran and gave a rate: the one detecting the step's own
      // output gives (recomputed independently of run_attacks).
      CHECK(r.note.empty());
      const Mesh simplified = simplify_attack_step(m, r.vertices);
      CHECK(simplified.n_vertices() == r.vertices);
      CHECK(r.ber == bit_error_rate(detect_watermark(simplified, "attacks", payload.size()).payload, payload));
      CHECK(r.ber >= 0.0);
      CHECK(r.ber <= 1.0);
    }
    if (r.name == "reordering") CHECK(r.value < 1e-6);  // the same surface
  }
  CHECK(count["noise"] == 3);
  CHECK(count["smoothing"] == 3);
  CHECK(count["quantization"] == 5);
  CHECK(count["simplification"] == 2);
  // Noise of growing amplitude: growing scores.
  CHECK(rows[0].value < rows[1].value);
  CHECK(rows[1].value < rows[2].value);
}

TEST_CASE("attacks: a result the metric refuses keeps its row, without a value and with the reason") {
  // A small sphere and, far from it, an isolated vertex that sets the
  // bounding box: quantizing to 8 bits puts every vertex of the sphere on one
  // lattice position (steps of 1/255 against a diameter of 2e-4), a mesh
  // without surface that MSDM refuses. The other attacks are scored as usual.
  Mesh m = msdm::test::make_sphere(1e-4, 2);
  m.add_vertex(Mesh::Point(1.0, 1.0, 1.0));
  const std::vector<int> payload = random_payload(4, 2);
  const MeshScorer scorer(m, ScoreMetric::msdm);
  const std::vector<AttackOutcome> rows = run_attacks(m, "refused", payload, scorer);
  REQUIRE(rows.size() == 15);
  int refused = 0;
  for (const AttackOutcome& r : rows) {
    CHECK(r.metric == (r.name == "simplification" ? "msdm_projected" : "msdm"));
    if (std::isnan(r.value)) {
      ++refused;
      CHECK(r.name == "quantization");
      CHECK(r.note.find("not scored: MSDM: the test mesh has no surface") != std::string::npos);
    } else {
      CHECK(r.value >= 0.0);
    }
    if (r.name == "quantization" && r.parameter == 8) CHECK(std::isnan(r.value));
    if (r.name == "noise" || r.name == "smoothing") CHECK(std::isfinite(r.value));
  }
  CHECK(refused >= 1);
}

TEST_CASE("attacks: the simplification step is injectable; run_attacks' is msdm::simplify in quadric order") {
  const Mesh m = bumpy();
  const std::size_t n = m.n_vertices();
  std::vector<std::size_t> asked;
  const Mesh marker = test::make_sphere(0.5, 1);  // what the injected step returns
  auto step = [&](const Mesh& in, std::size_t target) {
    CHECK(in.n_vertices() == n);
    asked.push_back(target);
    return marker;
  };
  for (const Attack& a : standard_attacks(1, step))
    if (a.name == "simplification") CHECK(a.apply(m).n_vertices() == marker.n_vertices());
  REQUIRE(asked.size() == 2);
  CHECK(asked[0] == std::size_t(std::llround(0.5 * double(n))));
  CHECK(asked[1] == std::size_t(std::llround(0.25 * double(n))));
  // simplify_attack_step is simplify() in quadric order to the target: the
  // same vertices, to the last bit.
  SimplifyOptions o;
  o.order = CollapseOrder::quadric;
  o.target_vertices = n / 3;
  Mesh direct = m;
  simplify(m, direct, o);
  const Mesh stepped = simplify_attack_step(m, n / 3);
  REQUIRE(stepped.n_vertices() == n / 3);
  REQUIRE(direct.n_vertices() == n / 3);
  bool same = stepped.n_faces() == direct.n_faces();
  for (std::size_t i = 0; same && i < n / 3; ++i)
    same = stepped.point(stepped.vertex_handle(unsigned(i))) == direct.point(direct.vertex_handle(unsigned(i)));
  CHECK(same);
  // The default step (no injection) is OpenMesh's decimation.
  Mesh decimated = m;
  decimate_quadric(decimated, n / 2);
  for (const Attack& a : standard_attacks(1))
    if (a.name == "simplification" && a.parameter == 0.5) CHECK(a.apply(m).n_vertices() == decimated.n_vertices());
}

TEST_CASE("msdm watermark: embed, detect and attack JSON contracts") {
  const std::string in = test::temp_path("wm_in.off"), out = test::temp_path("wm_out.off");
  save_mesh(in, bumpy());
  const std::string payload = "1100101001110001";
  std::string o, e;
  REQUIRE(test::run_tool("watermark embed " + q(in) + " " + q(out) + " --key abc --payload " + payload +
                             " --max-msdm 0.3 --json",
                         &o, &e) == 0);
  json j = json::parse(o);
  for (const char* k : {"strength", "metric", "value", "bits"}) CHECK(j.contains(k));
  CHECK(j["metric"] == "msdm");
  CHECK(j["bits"] == 16);
  CHECK(j["value"].get<double>() <= 0.3);
  CHECK(j["strength"].get<double>() > 0.0);
  const Mesh a = load_mesh(in), b = load_mesh(out);
  CHECK(msdm::msdm(Surface::from_mesh(a), Surface::from_mesh(b)).value == doctest::Approx(j["value"].get<double>()).epsilon(1e-12));

  REQUIRE(test::run_tool("watermark detect " + q(out) + " --key abc --bits 16 --json", &o, &e) == 0);
  j = json::parse(o);
  CHECK(j["payload"] == payload);
  REQUIRE(j["margins"].size() == 16);
  for (std::size_t i = 0; i < 16; ++i) CHECK((j["margins"][i].get<double>() > 0) == (payload[i] == '1'));

  REQUIRE(test::run_tool("watermark embed " + q(in) + " " + q(out) + " --key abc --payload " + payload +
                             " --strength 0.05 --json",
                         &o, &e) == 0);
  j = json::parse(o);
  CHECK(j["strength"] == 0.05);
  REQUIRE(test::run_tool("watermark embed " + q(in) + " " + q(out) + " --key abc --payload " + payload +
                             " --max-mos 0.4 --json",
                         &o, &e) == 0);
  j = json::parse(o);
  CHECK(psychometric(j["value"].get<double>()) <= 0.4);

  REQUIRE(test::run_tool("watermark attack " + q(out) + " --key abc --payload " + payload + " --json", &o, &e) == 0);
  j = json::parse(o);
  REQUIRE(j["attacks"].size() == 15);
  for (const auto& a : j["attacks"])
    for (const char* k : {"name", "parameter", "ber", "value"}) CHECK(a.contains(k));
  CHECK(j["attacks"][13]["name"] == "similarity");
  CHECK(j["attacks"][13]["ber"] == 0.0);

  // An attack the metric cannot score: its value is null, with a note, and
  // the command still succeeds (the small sphere and far vertex of the test
  // above, through a file).
  Mesh tiny = test::make_sphere(1e-4, 2);
  tiny.add_vertex(Mesh::Point(1.0, 1.0, 1.0));
  const std::string tiny_path = test::temp_path("wm_tiny.off");
  save_mesh(tiny_path, tiny);
  REQUIRE(test::run_tool("watermark attack " + q(tiny_path) + " --key abc --payload 1011 --json", &o, &e) == 0);
  j = json::parse(o);
  REQUIRE(j["attacks"].size() == 15);
  CHECK(j["attacks"][6]["name"] == "quantization");
  CHECK(j["attacks"][6]["parameter"] == 8);
  CHECK(j["attacks"][6]["value"].is_null());
  CHECK(j["attacks"][6]["note"].get<std::string>().find("no surface") != std::string::npos);
  CHECK(j["attacks"][0]["value"].is_number());
}

TEST_CASE("msdm watermark: bad input and usage exit codes") {
  const std::string in = test::temp_path("wm_bad_in.off"), out = test::temp_path("wm_bad_out.off");
  save_mesh(in, bumpy(2));  // 162 vertices
  std::string o, e;
  auto embed = [&](const std::string& rest) {
    return test::run_tool("watermark embed " + q(in) + " " + q(out) + " " + rest, &o, &e);
  };
  std::filesystem::remove(out);
  CHECK(embed("--key k --payload 01a1 --strength 0.1") == 2);
  CHECK(e.find("character 3") != std::string::npos);
  CHECK(embed("--key k --payload 0101") == 2);                             // no strength nor budget
  CHECK(embed("--key k --payload 0101 --strength 0.1 --max-msdm 0.2") == 2);
  CHECK(embed("--key k --payload 0101 --strength 0.7") == 2);
  CHECK(embed("--key '' --payload 0101 --strength 0.1") == 2);
  CHECK(embed("--key k --payload 0101 --max-mos 0.3 --metric msdm2") == 2);  // MSDM2 needs a calibration
  CHECK(embed("--key k --payload " + std::string(40, '1') + " --strength 0.1") == 1);  // N too large
  CHECK(!std::filesystem::exists(out));
  CHECK(test::run_tool("watermark detect " + q(in) + " --key k --bits 1000", &o, &e) == 1);
  CHECK(e.find("vertices") != std::string::npos);
  CHECK(test::run_tool("watermark detect " + q(in) + " --key k --bits 0", &o, &e) == 2);
  CHECK(test::run_tool("watermark detect " + q(test::temp_path("no_such.off")) + " --key k --bits 4", &o, &e) == 1);
  CHECK(test::run_tool("watermark attack " + q(in) + " --key k --payload 2", &o, &e) == 2);
  CHECK(test::run_tool("watermark embed " + q(in) + " " + q(in) + " --key k --payload 01 --strength 0.1", &o, &e) == 1);
  CHECK(test::run_tool("watermark", &o, &e) == 2);
}
