// Uniform position quantization (algorithms/quantize) and the bit search
// (control/bit_search), and the `msdm quantize` command-line contract.
#include "algorithms/quantize.h"
#include "calibration/calibration_file.h"
#include "control/bit_search.h"
#include "control/mesh_score.h"
#include "metric/mesh_io.h"
#include "metric/msdm.h"
#include "metric/msdm2.h"
#include "support.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>

using namespace msdm;
using nlohmann::json;

namespace {
Mesh::Point bbox_min(const Mesh& m) {
  Mesh::Point lo = m.point(*m.vertices_begin());
  for (auto v : m.vertices()) lo.minimize(m.point(v));
  return lo;
}
double largest_side(const Mesh& m) {
  Mesh::Point lo = bbox_min(m), hi = m.point(*m.vertices_begin());
  for (auto v : m.vertices()) hi.maximize(m.point(v));
  return (hi - lo).max();
}
// A sphere with noise: coordinates with no relation to any grid.
Mesh subject() { return test::add_noise(test::make_sphere(1.3, 5), 0.004, 11); }
std::string q(const std::string& s) { return "\"" + s + "\""; }
}  // namespace

TEST_CASE("quantization: Draco grid, every coordinate within step/2, on the grid") {
  const Mesh original = subject();
  const double range = largest_side(original);
  const Mesh::Point lo = bbox_min(original);
  for (int bits : {4, 8, 11, 14, 20}) {
    Mesh m = original;
    const QuantizationReport r = quantize_positions(m, bits);
    const double step = range / (std::pow(2.0, bits) - 1.0);
    CHECK(r.bits == bits);
    CHECK(r.step == doctest::Approx(step).epsilon(1e-14));
    double max_coord = 0.0, max_off_grid = 0.0, max_euclid = 0.0, sum_sq = 0.0;
    for (auto v : m.vertices()) {
      const Mesh::Point a = original.point(v), b = m.point(v);
      for (int c = 0; c < 3; ++c) {
        max_coord = std::max(max_coord, std::abs(a[c] - b[c]));
        const double idx = (b[c] - lo[c]) / step;
        max_off_grid = std::max(max_off_grid, std::abs(idx - std::round(idx)));
        CHECK(idx > -1e-6);
        CHECK(idx < std::pow(2.0, bits) - 1.0 + 1e-6);
      }
      max_euclid = std::max(max_euclid, (a - b).norm());
      sum_sq += (a - b).sqrnorm();
    }
    CHECK(max_coord <= step / 2 * (1 + 1e-9));
    CHECK(max_off_grid < 1e-6);
    CHECK(r.max_coordinate_error == doctest::Approx(max_coord));
    CHECK(r.max_error == doctest::Approx(max_euclid));
    CHECK(r.max_error <= std::sqrt(3.0) / 2 * step * (1 + 1e-9));
    CHECK(r.rms_error == doctest::Approx(std::sqrt(sum_sq / double(m.n_vertices()))));
    // Rounding errors uniform on [-s/2, s/2] per coordinate: E|d|^2 = 3 s^2 / 12,
    // so the RMS displacement tends to s / 2 (10242 vertices: within 3%).
    if (bits >= 8) CHECK(r.rms_error == doctest::Approx(step / 2).epsilon(0.03));
  }
}

TEST_CASE("quantization: the bounding box's largest side is kept and quantizing twice changes nothing") {
  Mesh m = subject();
  const double range = largest_side(m);
  const Mesh::Point lo = bbox_min(m);
  quantize_positions(m, 9);
  CHECK(largest_side(m) == doctest::Approx(range).epsilon(1e-12));
  for (int c = 0; c < 3; ++c) CHECK(bbox_min(m)[c] == lo[c]);  // index 0 is the minimum itself
  Mesh again = m;
  const QuantizationReport r = quantize_positions(again, 9);
  CHECK(r.max_error < 1e-12 * range);
}

TEST_CASE("quantization: bad bit depths and degenerate meshes throw") {
  Mesh m = subject();
  CHECK_THROWS_AS(quantize_positions(m, 0), Error);
  CHECK_THROWS_AS(quantize_positions(m, max_quantization_bits + 1), Error);
  Mesh point;
  for (int i = 0; i < 3; ++i) point.add_vertex(Mesh::Point(1, 2, 3));
  CHECK_THROWS_AS(quantize_positions(point, 8), Error);
  Mesh empty;
  CHECK_THROWS_AS(quantize_positions(empty, 8), Error);
}

TEST_CASE("quantization of a real mesh: MSDM decreases with the bits; the search's q meets the budget, q - 1 not") {
  if (!test::require_shared("quantization of cow.off")) return;
  const Mesh cow = load_mesh(test::shared_data("mepp2/cow.off"));
  const MeshScorer scorer(cow, ScoreMetric::msdm);
  // Monotone where quantization dominates. Beyond ~13 bits MSDM reaches its
  // floor on this mesh (~0.025 at 14-16 bits, from windows whose membership
  // flips under sub-micro displacements) and is no longer monotone.
  double previous = INFINITY;
  std::vector<double> score(14, 0.0);
  for (int bits = 4; bits <= 13; ++bits) {
    Mesh m = cow;
    quantize_positions(m, bits);
    score[bits] = scorer.score(m);
    CHECK(score[bits] < previous);
    previous = score[bits];
  }
  // Halving the step roughly halves the error: the score falls by a factor
  // between 1.3 and 3 per bit from 9 to 12 bits.
  for (int bits = 9; bits <= 12; ++bits) {
    CHECK(score[bits - 1] / score[bits] > 1.3);
    CHECK(score[bits - 1] / score[bits] < 3.0);
  }

  auto fn = [&](const Mesh& m) { return scorer.score(m); };
  for (double budget : {0.1, 0.2, 0.3}) {
    const BitSearchResult r = search_bits(cow, fn, budget);
    REQUIRE(r.found);
    CHECK(r.value <= budget);
    CHECK(r.value == score[r.bits]);   // same computation, independently repeated
    CHECK(score[r.bits - 1] > budget);  // q - 1 is over budget
    CHECK(r.monotone);
    bool has_q_minus_1 = false;
    for (const auto& [b, s] : r.curve) has_q_minus_1 |= b == r.bits - 1;
    CHECK(has_q_minus_1);
  }
  // Starting above the answer, the search walks down to it.
  BitSearchOptions high;
  high.min_bits = 14;
  const BitSearchResult r = search_bits(cow, fn, 0.2, high);
  REQUIRE(r.found);
  CHECK(r.value <= 0.2);
  CHECK(score[r.bits - 1] > 0.2);
  // An unreachable budget below the 4..6 bit range is reported, not faked.
  BitSearchOptions low;
  low.max_bits = 6;
  CHECK_FALSE(search_bits(cow, fn, 0.2, low).found);
  CHECK_THROWS_AS(search_bits(cow, fn, 0.0), Error);
}

TEST_CASE("bit search: a depth that leaves no surface is over any budget, never scored") {
  // Two small spheres in opposite corners of their box: at 1 bit every vertex
  // rounds to its sphere's corner, so every face collapses to a point. A
  // score that calls everything invisible would have taken that depth (the
  // 112k dragon at --max-msdm2 0.45 took 1 bit, all 202,520 faces collapsed,
  // a file `compare` refuses as having no surface).
  Mesh m = test::make_sphere(0.05, 2);
  test::append_moved(m, test::make_sphere(0.05, 2), Mesh::Point(1.0, 1.0, 1.0));
  REQUIRE(has_area(m));
  Mesh one_bit = m;
  quantize_positions(one_bit, 1);
  REQUIRE_FALSE(has_area(one_bit));
  int calls = 0;
  auto invisible = [&](const Mesh& q) {
    ++calls;
    CHECK(has_area(q));  // never asked to score a mesh without surface
    return 0.0;
  };
  const BitSearchResult r = search_bits(m, invisible, 0.1);
  REQUIRE(r.found);
  CHECK(r.bits > 1);
  REQUIRE(!r.curve.empty());
  CHECK(r.curve.front().first == r.bits - 1);  // the walk down stopped at the first depth without surface
  CHECK(std::isinf(r.curve.front().second));
  CHECK(calls == int(r.curve.size()) - 1);
  // The metrics refuse such a mesh rather than measure curvature where there is none.
  const Surface a = Surface::from_mesh(m);
  Surface b = a;
  for (Vec3& p : b.points) p = Vec3(std::round(p.x()), std::round(p.y()), std::round(p.z()));
  REQUIRE_FALSE(has_area(b));
  CHECK_THROWS_WITH_AS(msdm2(a, b, false), doctest::Contains("test mesh has no surface"), Error);
  CHECK_THROWS_WITH_AS(msdm2(b, a, false), doctest::Contains("reference mesh has no surface"), Error);
  CHECK_THROWS_WITH_AS(msdm::msdm(a, b), doctest::Contains("test mesh has no surface"), Error);
  Surface faceless = a;
  faceless.triangles.clear();
  CHECK_THROWS_WITH_AS(msdm2(a, faceless, false), doctest::Contains("MSDM2: the test mesh has no face"), Error);
}

TEST_CASE("msdm quantize: JSON contract, budgets, output within step/2") {
  const std::string in = test::temp_path("quant_in.off"), out = test::temp_path("quant_out.ply");
  save_mesh(in, subject());
  std::string o, e;
  REQUIRE(test::run_tool("quantize " + q(in) + " " + q(out) + " --max-msdm 0.15 --json", &o, &e) == 0);
  json j = json::parse(o);
  for (const char* k : {"bits", "metric", "value", "step", "max_error", "rms_error", "curve"}) CHECK(j.contains(k));
  CHECK(j["metric"] == "msdm");
  CHECK(j["value"].get<double>() <= 0.15);
  const int bits = j["bits"];
  bool over = false;
  for (const auto& p : j["curve"]) over |= p[0].get<int>() == bits - 1 && p[1].get<double>() > 0.15;
  CHECK(over);
  // The file written is the quantized mesh: its score, recomputed, is the reported one.
  const Mesh a = load_mesh(in), b = load_mesh(out);
  CHECK(msdm::msdm(Surface::from_mesh(a), Surface::from_mesh(b)).value == doctest::Approx(j["value"].get<double>()).epsilon(1e-12));
  double max_coord = 0.0;
  for (auto v : a.vertices())
    for (int c = 0; c < 3; ++c) max_coord = std::max(max_coord, std::abs(a.point(v)[c] - b.point(v)[c]));
  CHECK(max_coord <= j["step"].get<double>() / 2 * (1 + 1e-9));

  // --bits: no search, one point on the curve.
  REQUIRE(test::run_tool("quantize " + q(in) + " " + q(out) + " --bits 11 --json", &o) == 0);
  j = json::parse(o);
  CHECK(j["bits"] == 11);
  CHECK(j["curve"].size() == 1);
  CHECK(j["step"].get<double>() == doctest::Approx(largest_side(a) / 2047.0));

  // --max-mos Y: the seed's curve (eq. 17) turned into an MSDM budget.
  REQUIRE(test::run_tool("quantize " + q(in) + " " + q(out) + " --max-mos 0.3 --json", &o) == 0);
  j = json::parse(o);
  CHECK(j["metric"] == "msdm");
  CHECK(j["budget"].get<double>() == doctest::Approx(psychometric_inverse(0.3)));
  CHECK(psychometric(j["value"].get<double>()) <= 0.3);

  // --max-msdm2 scores with MSDM2.
  REQUIRE(test::run_tool("quantize " + q(in) + " " + q(out) + " --max-msdm2 0.3 --json", &o) == 0);
  j = json::parse(o);
  CHECK(j["metric"] == "msdm2");
  CHECK(j["value"].get<double>() <= 0.3);
}

TEST_CASE("face_changes counts faces flattened to zero area and faces folded over") {
  // Two triangles of a unit square: (0, 1, 2) and (0, 2, 3).
  Mesh before;
  const Mesh::VertexHandle v[4] = {before.add_vertex({0, 0, 0}), before.add_vertex({1, 0, 0}),
                                   before.add_vertex({1, 1, 0}), before.add_vertex({0, 1, 0})};
  before.add_face(v[0], v[1], v[2]);
  before.add_face(v[0], v[2], v[3]);
  Mesh after = before;
  CHECK(face_changes(before, after).collapsed == 0);
  CHECK(face_changes(before, after).flipped == 0);
  after.point(v[1]) = {0.5, 0.5, 0};  // on the diagonal: face 0 has no area left
  CHECK(face_changes(before, after).collapsed == 1);
  CHECK(face_changes(before, after).flipped == 0);
  after.point(v[1]) = {0.2, 0.8, 0};  // across the diagonal: face 0 folds over
  CHECK(face_changes(before, after).collapsed == 0);
  CHECK(face_changes(before, after).flipped == 1);
  after.point(v[1]) = {1, 0, 0.3};  // out of the plane, normal turned by less than 90 degrees
  CHECK(face_changes(before, after).flipped == 0);
  Mesh fewer = before;
  fewer.add_vertex({2, 2, 2});
  CHECK_THROWS_AS(face_changes(before, fewer), Error);
}

TEST_CASE("msdm quantize: faces flattened or folded by the bits are reported, with the score 0 of a flat mesh") {
  // A flat grid: MSDM2 is 0 at every bit depth (no curvature), even at one
  // bit where nearly every face has no area left.
  const std::string in = test::temp_path("quant_flat.off"), out = test::temp_path("quant_flat_out.off");
  save_mesh(in, test::make_plane(1.0, 10));
  std::string o, e;
  REQUIRE(test::run_tool("quantize " + q(in) + " " + q(out) + " --bits 1 --metric msdm2 --json", &o, &e) == 0);
  const json j = json::parse(o);
  CHECK(j["value"].get<double>() == 0.0);
  const Mesh a = load_mesh(in), b = load_mesh(out);
  const FaceChanges expected = face_changes(a, b);
  CHECK(expected.collapsed > a.n_faces() / 2);
  CHECK(j["faces"]["collapsed"] == expected.collapsed);
  CHECK(j["faces"]["flipped"] == expected.flipped);
  CHECK(e.find("faces collapse to zero area") != std::string::npos);
  CHECK(e.find("the score is 0 all the same") != std::string::npos);
  // Enough bits: nothing to report.
  REQUIRE(test::run_tool("quantize " + q(in) + " " + q(out) + " --bits 16 --metric msdm2 --json", &o, &e) == 0);
  CHECK(json::parse(o)["faces"]["collapsed"] == 0);
  CHECK(json::parse(o)["faces"]["flipped"] == 0);
  CHECK(e.find("faces collapse") == std::string::npos);
}

TEST_CASE("msdm quantize to STL: vertices that the bits merge are refused, nothing written; a renumbering is noted") {
  const std::string dir = test::temp_path("quant_stl");
  std::filesystem::create_directories(dir);
  const std::string in = dir + "/sphere.off", out = dir + "/q.stl";
  save_mesh(in, test::add_noise(test::make_sphere(1.0, 3), 0.01, 3));
  std::string o, e;
  // 2 bits put many vertices at one position, which STL would merge.
  std::filesystem::remove(out);
  CHECK(test::run_tool("quantize " + q(in) + " " + q(out) + " --bits 2 --json", &o, &e) == 1);
  CHECK(e.find("STL keeps no vertex list, so this mesh would not read back as it is") != std::string::npos);
  CHECK(e.find("would merge with it") != std::string::npos);
  CHECK(!std::filesystem::exists(out));
  // At 20 bits nothing merges: written, and the note says whether the STL
  // renumbers the vertices (it does exactly when the input is not in face order).
  REQUIRE(test::run_tool("quantize " + q(in) + " " + q(out) + " --bits 20 --json", &o, &e) == 0);
  const bool renumbered = stl_read_back(load_mesh(in)).renumbered;
  CHECK((e.find("STL numbers the vertices in the order they first appear") != std::string::npos) == renumbered);
  CHECK(load_mesh(out).n_vertices() == load_mesh(in).n_vertices());
  // An input with a vertex at another's position is refused before any work.
  Mesh twin = load_mesh(in);
  twin.set_point(Mesh::VertexHandle(5), twin.point(Mesh::VertexHandle(4)));
  save_mesh(dir + "/twin.off", twin);
  CHECK(test::run_tool("quantize " + q(dir + "/twin.off") + " " + q(dir + "/t.stl") + " --bits 12", &o, &e) == 1);
  CHECK(e.find("the output keeps the input's vertices: 1 vertex at the position of another would merge") !=
        std::string::npos);
  CHECK(!std::filesystem::exists(dir + "/t.stl"));
}

TEST_CASE("budget_from_mos: a calibration's budget maps back through its curve; quality scales and the top are refused") {
  const std::string dir = test::temp_path("mos_budget");
  std::filesystem::create_directories(dir);
  Calibration c;
  c.metric = "msdm2";
  c.a = 1.2;
  c.b = -4.0;
  c.scale = 10;
  write_calibration(dir + "/distortion.json", c);
  const ScoreBudget b = budget_from_mos(6.0, dir + "/distortion.json");
  CHECK(b.metric == ScoreMetric::msdm2);
  // 10 (1 - Phi(1.2 - 4 x)) = 6  <=>  1.2 - 4 x = Phi^-1(0.4) = -0.2533471031357997
  CHECK(b.value == doctest::Approx((1.2 + 0.2533471031357997) / 4.0).epsilon(1e-12));
  auto refusal = [&](double mos, const std::string& file) {
    try {
      budget_from_mos(mos, file);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(refusal(10.0, dir + "/distortion.json").find("at or above the top of") != std::string::npos);
  CHECK(refusal(0.5, dir + "/distortion.json").find("predicts for an unchanged mesh") != std::string::npos);
  // Scores that fall as the metric grows (quality, b > 0): "at most Y" would
  // ask for the worst meshes, so the file is refused for budgets.
  c.a = -1.2;
  c.b = 4.0;
  write_calibration(dir + "/quality.json", c);
  CHECK(refusal(6.0, dir + "/quality.json").find("its curve falls as msdm2 grows (b = 4)") != std::string::npos);
}

TEST_CASE("msdm quantize: bad input and usage exit codes") {
  const std::string in = test::temp_path("quant_bad_in.off"), out = test::temp_path("quant_bad_out.off");
  save_mesh(in, test::make_sphere(1.0, 2));
  std::string o, e;
  CHECK(test::run_tool("quantize " + q(in) + " " + q(out), &o, &e) == 2);  // no budget
  CHECK(e.find("exactly one") != std::string::npos);
  CHECK(test::run_tool("quantize " + q(in) + " " + q(out) + " --bits 8 --max-msdm 0.2", &o, &e) == 2);
  CHECK(test::run_tool("quantize " + q(in) + " " + q(out) + " --max-msdm -1", &o, &e) == 2);
  CHECK(test::run_tool("quantize " + q(in) + " " + q(out) + " --bits 0", &o, &e) == 2);
  CHECK(test::run_tool("quantize " + q(in) + " " + q(out) + " --max-mos 0.3 --metric msdm2", &o, &e) == 2);
  CHECK(e.find("--calibration") != std::string::npos);
  CHECK(test::run_tool("quantize " + q(in) + " " + q(out) + " --max-msdm 0.2 --calibration x.json", &o, &e) == 2);
  // Bad input: exit 1, nothing written.
  std::filesystem::remove(out);
  CHECK(test::run_tool("quantize " + q(test::temp_path("no_such_mesh.off")) + " " + q(out) + " --bits 8", &o, &e) == 1);
  CHECK(!std::filesystem::exists(out));
  CHECK(test::run_tool("quantize " + q(in) + " " + q(in) + " --bits 8", &o, &e) == 1);  // never over the input
  CHECK(test::run_tool("quantize " + q(in) + " " + q(out) + " --max-mos 0.01", &o, &e) == 1);  // below an unchanged mesh
  CHECK(test::run_tool("quantize " + q(in) + " " + q(out) + " --max-mos 0.3 --calibration " +
                           q(test::temp_path("no_such_calibration.json")),
                       &o, &e) == 1);
  CHECK(!std::filesystem::exists(out));
}
