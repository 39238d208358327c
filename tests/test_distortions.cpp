// The seed's corpus generator: noise addition, Taubin smoothing, roughness
// regions (Lavoue et al. 2006, section 3.1.1) and `msdm distort`.
#include "algorithms/distortions.h"
#include "metric/mesh_io.h"
#include "support.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

using namespace msdm;
namespace fs = std::filesystem;

namespace {

double maxdim_of(const Mesh& m) {
  Mesh::Point lo(1e300, 1e300, 1e300), hi(-1e300, -1e300, -1e300);
  for (auto v : m.vertices()) {
    lo.minimize(m.point(v));
    hi.maximize(m.point(v));
  }
  const auto s = hi - lo;
  return std::max({s[0], s[1], s[2]});
}

/// Unit sphere whose upper half (z > 0) carries fine bumps: the rough region
/// is known in advance.
Mesh bumpy_half_sphere(int levels) {
  Mesh m = test::make_sphere(1.0, levels);
  for (auto v : m.vertices()) {
    Mesh::Point p = m.point(v);
    if (p[2] > 0.0) p *= 1.0 + 0.04 * std::sin(25 * p[0]) * std::sin(25 * p[1]) * p[2];
    m.set_point(v, p);
  }
  return m;
}

}  // namespace

TEST_CASE("uniform noise: each coordinate moves by at most A * maxdim, uniformly, deterministically") {
  const Mesh ref = test::make_sphere(2.0, 4);  // 2562 vertices, maxdim 4
  const double A = 0.003, bound = A * maxdim_of(ref);
  Mesh a = ref, b = ref, c = ref;
  add_uniform_noise(a, A, 7);
  add_uniform_noise(b, A, 7);
  add_uniform_noise(c, A, 8);
  double sum = 0, sum2 = 0, maxabs = 0;
  std::size_t n = 0, differ = 0;
  for (auto v : ref.vertices()) {
    const auto d = a.point(v) - ref.point(v);
    CHECK(a.point(v) == b.point(v));  // same seed, same mesh
    if (!(c.point(v) == a.point(v))) ++differ;
    for (int k = 0; k < 3; ++k) {
      sum += d[k];
      sum2 += d[k] * d[k];
      maxabs = std::max(maxabs, std::fabs(d[k]));
      ++n;
    }
  }
  CHECK(maxabs <= bound);
  CHECK(maxabs > 0.99 * bound);  // 7686 uniform draws: the largest is within 1 % of the bound
  CHECK(differ == ref.n_vertices());
  // Uniform on [-B, B]: mean 0 (sd B / sqrt(3n)), variance B^2 / 3 (relative sd sqrt(0.8 / n) ~ 1 %).
  CHECK(std::fabs(sum / n) < 4 * bound / std::sqrt(3.0 * n));
  CHECK(sum2 / n == doctest::Approx(bound * bound / 3).epsilon(0.05));
}

TEST_CASE("noise on a region moves exactly the region's vertices, by the same offsets as on the whole mesh") {
  const Mesh ref = bumpy_half_sphere(3);
  const std::vector<char> mask = region_mask(ref, Region::rough);
  Mesh all = ref, part = ref;
  add_uniform_noise(all, 0.002, 3);
  add_uniform_noise(part, 0.002, 3, &mask);
  for (auto v : ref.vertices()) {
    if (mask[v.idx()]) CHECK(part.point(v) == all.point(v));
    else CHECK(part.point(v) == ref.point(v));
  }
  std::vector<char> wrong(3, 1);
  CHECK_THROWS_AS(add_uniform_noise(part, 0.002, 3, &wrong), Error);
  CHECK_THROWS_AS(add_uniform_noise(part, -1.0, 3), Error);
}

TEST_CASE("region masks: terciles of the roughness, disjoint, and the rough third where the bumps are") {
  const Mesh m = bumpy_half_sphere(4);  // 2562 vertices
  const std::size_t n = m.n_vertices();
  const auto s = region_mask(m, Region::smooth), i = region_mask(m, Region::intermediate),
             r = region_mask(m, Region::rough), a = region_mask(m, Region::all);
  std::size_t ns = 0, ni = 0, nr = 0, rough_up = 0, smooth_down = 0;
  for (std::size_t v = 0; v < n; ++v) {
    CHECK(s[v] + i[v] + r[v] == 1);
    CHECK(a[v] == 1);
    ns += s[v], ni += i[v], nr += r[v];
    const double z = m.point(Mesh::VertexHandle(int(v)))[2];
    if (r[v] && z > 0) ++rough_up;
    if (s[v] && z < 0) ++smooth_down;
  }
  CHECK(ns == n / 3);
  CHECK(ni == 2 * n / 3 - n / 3);
  CHECK(nr == n - 2 * n / 3);
  // The lower half is a plain sphere (constant curvature: variance ~ 0), the
  // upper half is bumpy: nearly all of the rough third lies above z = 0
  // (the bumps fade to 0 at the equator, hence not all), all of the smooth
  // third below.
  CHECK(double(rough_up) / nr > 0.9);
  CHECK(double(smooth_down) / ns > 0.9);
  const std::vector<double> rough = roughness(m);
  double lower = 0, upper = 0;
  for (std::size_t v = 0; v < n; ++v) {
    const double z = m.point(Mesh::VertexHandle(int(v)))[2];
    if (z > 0.3) upper = std::max(upper, rough[v]);
    if (z < -0.1) lower = std::max(lower, rough[v]);
  }
  CHECK(upper > 10 * lower);  // largest roughness of the bumps against that of the plain sphere
}

TEST_CASE("Taubin smoothing removes noise with little shrinkage, and only moves masked vertices") {
  const Mesh sphere = test::make_sphere(1.0, 4);
  Mesh noisy = sphere;
  add_uniform_noise(noisy, 0.005, 11);
  auto radial = [](const Mesh& m, double* mean) {
    double s = 0, s2 = 0;
    for (auto v : m.vertices()) {
      const double r = m.point(v).norm();
      s += r;
      s2 += r * r;
    }
    const double n = double(m.n_vertices());
    *mean = s / n;
    return std::sqrt(std::max(0.0, s2 / n - (s / n) * (s / n)));
  };
  double mean_noisy = 0, mean_smooth = 0;
  const double dev_noisy = radial(noisy, &mean_noisy);
  Mesh smooth = noisy;
  taubin_smooth(smooth, 10);
  const double dev_smooth = radial(smooth, &mean_smooth);
  // The noise is high-frequency (it halves at least); what remains is mostly
  // the umbrella operator's own tangential drift on the irregular icosphere.
  CHECK(dev_smooth < dev_noisy / 2);
  // lambda 0.5 / mu -0.53 passes low frequencies: the sphere keeps its size
  // (plain Laplacian smoothing with the same 20 steps shrinks it by percents).
  CHECK(mean_smooth == doctest::Approx(1.0).epsilon(0.005));
  Mesh lap = noisy;
  taubin_smooth(lap, 10, nullptr, 0.5, 0.5);  // 20 shrinking steps
  double mean_lap = 0;
  radial(lap, &mean_lap);
  CHECK(mean_lap < mean_smooth - 0.005);

  // A flat grid stays flat and masked-out vertices do not move.
  Mesh plane = test::make_plane(1.0, 20);
  std::vector<char> mask(plane.n_vertices(), 0);
  for (std::size_t v = 0; v < mask.size(); v += 2) mask[v] = 1;
  Mesh p2 = plane;
  add_uniform_noise(p2, 0.01, 5);
  Mesh p3 = p2;
  taubin_smooth(p3, 5, &mask);
  for (auto v : plane.vertices())
    if (!mask[v.idx()]) CHECK(p3.point(v) == p2.point(v));
  Mesh flat = plane;
  taubin_smooth(flat, 5);
  for (auto v : flat.vertices()) CHECK(flat.point(v)[2] == 0.0);
  CHECK_THROWS_AS(taubin_smooth(flat, -1), Error);
}

TEST_CASE("the seed corpus: 21 versions, 12 noise and 9 smoothing, distinct names") {
  const auto corpus = seed_corpus();
  REQUIRE(corpus.size() == 21);
  std::set<std::string> names;
  int noise = 0, taubin = 0;
  for (const auto& d : corpus) {
    names.insert(d.name());
    (d.kind == Distortion::Kind::noise ? noise : taubin) += 1;
  }
  CHECK(names.size() == 21);
  CHECK(noise == 12);
  CHECK(taubin == 9);
  CHECK(parse_region("rough") == Region::rough);
  CHECK_THROWS_AS(parse_region("bumpy"), Error);
}

TEST_CASE("a noise version's name gives its amplitude exactly: four decimals where they do, else its shortest form") {
  auto name = [](double a) { return Distortion{Distortion::Kind::noise, Region::all, a, 0}.name(); };
  CHECK(name(0.003) == "noise_all_0.0030");
  CHECK(name(0.0) == "noise_all_0.0000");
  CHECK(name(0.25) == "noise_all_0.2500");
  // Below four decimals the names were all "0.0000", and 0.00125 was "0.0013".
  CHECK(name(1e-5) == "noise_all_1e-05");
  CHECK(name(2e-5) == "noise_all_2e-05");
  CHECK(name(0.00125) == "noise_all_0.00125");
  CHECK(name(0.1 + 0.2) == "noise_all_0.30000000000000004");
  CHECK(Distortion{Distortion::Kind::taubin, Region::rough, 0.0, 7}.name() == "taubin_rough_7");
}

TEST_CASE("msdm distort writes the versions and a manifest, identically on a second run") {
  const std::string dir = test::temp_path("distort_cli");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string in = dir + "/ball.off";
  save_mesh(in, bumpy_half_sphere(3));
  std::string out, err;
  REQUIRE(test::run_tool("distort \"" + in + "\" \"" + dir + "/a\" --corpus seed --seed 5 --json", &out, &err) == 0);
  const auto j = nlohmann::json::parse(out);
  CHECK(j["count"] == 21);
  const std::string manifest = test::slurp(dir + "/a/manifest.csv");
  std::istringstream ms(manifest);
  std::string line;
  std::getline(ms, line);
  CHECK(line == "reference,test,group,mos,kind,region,strength");
  int rows = 0;
  while (std::getline(ms, line)) {
    ++rows;
    CHECK(line.rfind("../ball.off,ball_", 0) == 0);
    CHECK(line.find(",ball,,") != std::string::npos);  // group, then the empty mos column
  }
  CHECK(rows == 21);
  REQUIRE(test::run_tool("distort \"" + in + "\" \"" + dir + "/b\" --corpus seed --seed 5", &out, &err) == 0);
  for (const auto& e : j["versions"]) {
    const std::string f = e["test"];
    CHECK(test::slurp(dir + "/a/" + f) == test::slurp(dir + "/b/" + f));
    CHECK(!test::slurp(dir + "/a/" + f).empty());
  }
  // One version on a region.
  REQUIRE(test::run_tool("distort \"" + in + "\" \"" + dir + "/c\" --noise 0.002 --region rough --json", &out, &err) == 0);
  CHECK(nlohmann::json::parse(out)["versions"][0]["region"] == "rough");
  const int all = int(load_mesh(in).n_vertices());
  const int rough = int(nlohmann::json::parse(out)["versions"][0]["moved_vertices"]);
  CHECK(rough > 0);
  CHECK(rough < all);
  // The vertices counted as moved are those whose position changed: none for
  // an amplitude or an iteration count of 0 (they were counted as all).
  for (const char* args : {"--noise 0", "--taubin 0", "--noise 0.001"}) {
    CAPTURE(args);
    REQUIRE(test::run_tool("distort \"" + in + "\" \"" + dir + "/z\" " + args + " --json", &out, &err) == 0);
    const auto v = nlohmann::json::parse(out)["versions"][0];
    const Mesh written = load_mesh(dir + "/z/" + std::string(v["test"]));
    const Mesh original = load_mesh(in);
    int changed = 0;
    for (auto x : original.vertices()) changed += written.point(x) != original.point(x);
    CHECK(int(v["moved_vertices"]) == changed);
    CHECK(changed == (std::string(args) == "--noise 0.001" ? all : 0));
  }
  // Usage errors (2), bad input (1).
  CHECK(test::run_tool("distort \"" + in + "\" \"" + dir + "/d\" --noise 0.01 --taubin 3", &out, &err) == 2);
  CHECK(test::run_tool("distort \"" + in + "\" \"" + dir + "/d\"", &out, &err) == 2);
  CHECK(test::run_tool("distort \"" + dir + "/missing.off\" \"" + dir + "/d\" --taubin 3", &out, &err) == 1);
  CHECK(err.find("missing.off") != std::string::npos);

  // Running again into a folder whose manifest has no scores yet regenerates
  // it; once a study has filled in a score, nothing there is written over.
  REQUIRE(test::run_tool("distort \"" + in + "\" \"" + dir + "/c\" --noise 0.003", &out, &err) == 0);
  std::string filled = test::slurp(dir + "/c/manifest.csv");
  const auto cell = filled.find(",ball,,");
  REQUIRE(cell != std::string::npos);
  filled.insert(cell + 6, "7.5");  // the mos cell of the first row
  {
    std::ofstream(dir + "/c/manifest.csv", std::ios::binary) << filled;
  }
  const std::string version = test::slurp(dir + "/c/ball_noise_all_0.0030.off");
  CHECK(test::run_tool("distort \"" + in + "\" \"" + dir + "/c\" --noise 0.003 --seed 9", &out, &err) == 1);
  CHECK(err.find("already holds opinion scores (line 2)") != std::string::npos);
  CHECK(test::slurp(dir + "/c/manifest.csv") == filled);
  CHECK(test::slurp(dir + "/c/ball_noise_all_0.0030.off") == version);
}
