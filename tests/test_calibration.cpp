// Calibration (issue 4): score files, eq. 16 subject normalisation,
// statistics, Ceres fits recovering known parameters, calibration files,
// the feature cache and `msdm calibrate`.
#include "algorithms/distortions.h"
#include "calibration/calibrate.h"
#include "calibration/plot.h"
#include "metric/mesh_io.h"
#include "support.h"

#include <Eigen/Dense>
#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

using namespace msdm;
namespace fs = std::filesystem;

namespace {

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string fresh_dir(const std::string& name) {
  const std::string d = test::temp_path(name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

/// Deterministic standard normal draws (splitmix64 + Box-Muller).
struct Normal {
  std::uint64_t s;
  double uniform() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (double(z >> 11) + 0.5) * 0x1.0p-53;
  }
  double operator()() { return std::sqrt(-2 * std::log(uniform())) * std::cos(2 * M_PI * uniform()); }
};

/// Error message of a call that must throw msdm::Error.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

/// Jittered grid over the strip [0, 1] x [0, 0.12] lifted by `height`: a long
/// thin shape, so that MSDM's windows (radius 0.015 of the largest bbox side)
/// hold about ten vertices on a mesh of under 2000 vertices (fast metrics).
Mesh make_strip(const std::function<double(double, double)>& height, unsigned seed) {
  const int nu = 125, nv = 15;
  const double du = 1.0 / (nu - 1), dv = 0.12 / (nv - 1);
  Normal rng{seed};
  Mesh m;
  std::vector<Mesh::VertexHandle> id;
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const bool inner = i > 0 && i < nu - 1 && j > 0 && j < nv - 1;
      const double u = i * du + (inner ? 0.2 * du * (rng.uniform() - 0.5) : 0.0);
      const double v = j * dv + (inner ? 0.2 * dv * (rng.uniform() - 0.5) : 0.0);
      id.push_back(m.add_vertex(Mesh::Point(u, v, height(u, v))));
    }
  for (int j = 0; j + 1 < nv; ++j)
    for (int i = 0; i + 1 < nu; ++i) {
      const auto a = id[j * nu + i], b = id[j * nu + i + 1], c = id[(j + 1) * nu + i], d = id[(j + 1) * nu + i + 1];
      m.add_face(a, b, d);
      m.add_face(a, d, c);
    }
  return m;
}

/// A small real corpus: three source models (height fields with their own
/// relief, fine detail on one half so that the regions differ), each
/// distorted into the seed's 21 versions. The manifest lists the 63 pairs;
/// features are computed once, into the folder's cache msdm_features.json.
struct Corpus {
  std::string dir, manifest;
  ScoreFile scores;
  std::vector<PairFeatures> features;
};

const Corpus& corpus() {
  static Corpus c = [] {
    Corpus k;
    k.dir = fresh_dir("calibration_corpus");
    std::string csv = "reference,test,group,mos\n";
    const double freq[3] = {9.0, 13.0, 17.0};
    for (int g = 0; g < 3; ++g) {
      const double f = freq[g];
      const Mesh ref = make_strip(
          [f](double u, double v) {
            double z = 0.03 * std::sin(f * u) * std::cos(30 * v);
            if (u > 0.5) z += 0.002 * std::sin(150 * u) * std::sin(150 * v);
            return z;
          },
          10 + g);
      const std::string name = "model" + std::to_string(g);
      save_mesh(k.dir + "/" + name + ".off", ref);
      std::map<Region, std::vector<char>> masks;
      for (const Distortion& d : seed_corpus()) {
        Mesh m = ref;
        if (!masks.count(d.region)) masks[d.region] = region_mask(ref, d.region);
        if (d.kind == Distortion::Kind::noise) add_uniform_noise(m, d.amplitude, 1 + g, &masks[d.region]);
        else taubin_smooth(m, d.iterations, &masks[d.region]);
        const std::string file = name + "_" + d.name() + ".off";
        save_mesh(k.dir + "/" + file, m);
        csv += name + ".off," + file + "," + name + ",0.5\n";  // placeholder scores: features only
      }
    }
    k.manifest = k.dir + "/manifest.csv";
    write_file(k.manifest, csv);
    k.scores = read_scores(k.manifest);
    k.features = compute_features(k.scores, k.dir + "/msdm_features.json", 0);
    return k;
  }();
  return c;
}

std::vector<std::array<double, 3>> moments_of(const std::vector<PairFeatures>& f) {
  std::vector<std::array<double, 3>> m;
  for (const auto& p : f) m.push_back({p.moment_L, p.moment_C, p.moment_S});
  return m;
}

/// a, b that map [x_lo, x_hi] onto a + b x in [1.5, -1.5]: scores from 0.07 to 0.93.
std::pair<double, double> spanning_curve(const std::vector<double>& x) {
  const double lo = *std::min_element(x.begin(), x.end()), hi = *std::max_element(x.begin(), x.end());
  const double b = -3.0 / (hi - lo);
  return {1.5 - b * lo, b};
}

/// Standard errors of least-squares parameters: sigma * sqrt(diag((J^T J)^-1)),
/// J the Jacobian of the model at the true parameters (central differences).
Eigen::MatrixXd covariance(const std::function<std::vector<double>(const Eigen::VectorXd&)>& model,
                           const Eigen::VectorXd& theta, double sigma) {
  const std::vector<double> f0 = model(theta);
  Eigen::MatrixXd J(f0.size(), theta.size());
  for (int k = 0; k < theta.size(); ++k) {
    Eigen::VectorXd tp = theta, tm = theta;
    const double h = 1e-6 * std::max(1.0, std::fabs(theta[k]));
    tp[k] += h;
    tm[k] -= h;
    const auto fp = model(tp), fm = model(tm);
    for (std::size_t i = 0; i < f0.size(); ++i) J(i, k) = (fp[i] - fm[i]) / (2 * h);
  }
  return sigma * sigma * (J.transpose() * J).inverse();
}

}  // namespace

// ------------------------------------------------------------ score files

TEST_CASE("eq. 16 on a hand-computed example") {
  // Subject 1 rates 1, 2, 3 (mean 2, sd sqrt(2/3)); subject 2 rates 2, 4, 6
  // (mean 4, sd 2 sqrt(2/3)): both z-score vectors are (-1.2247, 0, 1.2247).
  // All six scores: mean 3, sd sqrt(8/3) = 1.63299; MOS = 3 + 1.63299 z = 1, 3, 5.
  const auto mos = normalise_subjects({{1, 2}, {2, 4}, {3, 6}});
  REQUIRE(mos.size() == 3);
  CHECK(mos[0] == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(mos[1] == doctest::Approx(3.0).epsilon(1e-12));
  CHECK(mos[2] == doctest::Approx(5.0).epsilon(1e-12));
  // A missing score: subject 2 did not rate pair 3. Subject 1: z = (-1.2247,
  // 0, 1.2247); subject 2 rates 2, 4: mean 3, sd 1, z = (-1, 1). All five
  // scores 1, 2, 3, 2, 4: mean 2.4, sd sqrt(1.04). Pair 1: 2.4 + 1.0198 *
  // (-1.2247 - 1) / 2 = 1.26537; pair 3: 2.4 + 1.0198 * 1.2247 = 3.64896.
  const double nan = std::nan("");
  const auto m2 = normalise_subjects({{1, 2}, {2, 4}, {3, nan}});
  const double sd = std::sqrt(1.04), z = std::sqrt(1.5);
  CHECK(m2[0] == doctest::Approx(2.4 + sd * (-z - 1) / 2).epsilon(1e-12));
  CHECK(m2[1] == doctest::Approx(2.4 + sd * (0 + 1) / 2).epsilon(1e-12));
  CHECK(m2[2] == doctest::Approx(2.4 + sd * z).epsilon(1e-12));
  CHECK(error_of([] { normalise_subjects({{1, 5}, {1, 6}}, {"subject_a", "subject_b"}); }).find("subject_a") !=
        std::string::npos);
}

TEST_CASE("score files: the default layout, subject columns, and other databases' layouts through --columns") {
  const std::string d = fresh_dir("scores_layouts");
  write_file(d + "/a.csv",
             "\xEF\xBB\xBF# a comment\r\nreference,test,group,mos\r\n"
             "ref.off,\"t, 1.off\",g1,0.25\r\n\r\n/abs/ref.off,t2.off,,0.5\r\n");
  const ScoreFile a = read_scores(d + "/a.csv");
  REQUIRE(a.rows.size() == 2);
  CHECK(a.rows[0].test == "t, 1.off");
  CHECK(a.rows[0].reference_path == (fs::path(d) / "ref.off").string());  // relative to the CSV
  CHECK(a.rows[0].line == 3);
  CHECK(a.rows[1].reference_path == "/abs/ref.off");
  CHECK(a.rows[1].group == "/abs/ref.off");  // no group: the source model
  CHECK(a.rows[1].line == 5);
  CHECK(a.rows[1].mos == 0.5);
  // Classic Mac line ends (Excel's "CSV (Macintosh)"): the same rows. The file
  // read as one header line ("header has no column 'mos'").
  std::string mac = "\xEF\xBB\xBF# a comment\rreference,test,group,mos\rref.off,\"t, 1.off\",g1,0.25\r\r/abs/ref.off,t2.off,,0.5\r";
  write_file(d + "/mac.csv", mac);
  const ScoreFile am = read_scores(d + "/mac.csv");
  REQUIRE(am.rows.size() == 2);
  CHECK(am.rows[0].test == "t, 1.off");
  CHECK(am.rows[1].line == 5);
  CHECK(am.rows[1].mos == 0.5);

  // Per-subject raw scores (no mos column): eq. 16.
  write_file(d + "/b.csv", "reference,test,subject_1,subject_2\nr.off,a.off,1,2\nr.off,b.off,2,4\nr.off,c.off,3,6\n");
  const ScoreFile b = read_scores(d + "/b.csv");
  CHECK(b.subject_names.size() == 2);
  CHECK(b.rows[2].mos == doctest::Approx(5.0));
  CHECK(b.rows[0].mos_from_subjects);

  // LIRIS/EPFL general-purpose style: one line per distorted model, semicolons.
  write_file(d + "/liris.csv", "Original;Distorted;Model;MOS\nArmadillo.obj;Armadillo_noise1.obj;Armadillo;3.5\n"
                               "Venus.obj;Venus_smooth2.obj;Venus;6.25\n");
  const ColumnMap lm = parse_column_map("reference=Original,test=Distorted,mos=MOS,group=Model");
  const ScoreFile l = read_scores(d + "/liris.csv", lm);
  REQUIRE(l.rows.size() == 2);
  CHECK(l.rows[1].group == "Venus");
  CHECK(l.rows[1].mos == 6.25);
  // Masking-database style (tab-separated, observer columns "obs*").
  write_file(d + "/mask.tsv", "ref\tdist\tobs01\tobs02\nbimba.obj\tbimba_n1.obj\t1\t2\nbimba.obj\tbimba_n2.obj\t3\t6\n"
                              "bimba.obj\tbimba_n3.obj\t2\t4\n");
  const ScoreFile m = read_scores(d + "/mask.tsv", parse_column_map("reference=ref,test=dist,subject=obs"));
  CHECK(m.subject_names == std::vector<std::string>{"obs01", "obs02"});
  CHECK(m.rows[0].mos == doctest::Approx(1.0));
  CHECK(m.rows[1].mos == doctest::Approx(5.0));

  CHECK(error_of([] { parse_column_map("colour=x"); }).find("colour") != std::string::npos);
  CHECK(error_of([] { parse_column_map("mos"); }).find("KEY=NAME") != std::string::npos);
}

TEST_CASE("score files: a quoted field may hold line breaks (RFC 4180)") {
  // A study's export with a free-text column: the note of the first row runs
  // over three lines, one of them empty and one starting with '#', which
  // outside quotes would be a blank and a comment line. Before, the row was
  // refused as "unclosed quote".
  const std::string d = fresh_dir("scores_multiline");
  write_file(d + "/s.csv",
             "reference,test,mos,\"note\nof the rater\"\r\n"
             "a.off,b.off,0.25,\"blurry\r\n\r\n# at the ear, \"\"faint\"\"\"\r\n"
             "a.off,c.off,0.75,plain\r\n");
  const ScoreFile f = read_scores(d + "/s.csv");
  REQUIRE(f.rows.size() == 2);
  CHECK(f.rows[0].test == "b.off");
  CHECK(f.rows[0].mos == 0.25);
  CHECK(f.rows[0].line == 3);  // the header takes lines 1 and 2
  CHECK(f.rows[1].test == "c.off");
  CHECK(f.rows[1].mos == 0.75);
  CHECK(f.rows[1].line == 6);
}

TEST_CASE("bad score files are refused with the line number") {
  const std::string d = fresh_dir("scores_bad");
  auto err = [&](const std::string& text) {
    write_file(d + "/s.csv", text);
    return error_of([&] { read_scores(d + "/s.csv"); });
  };
  const std::string p = d + "/s.csv";
  CHECK(err("reference,test,mos\na,b,0.1\na,b\n") == p + ":3: 2 fields, the header has 3");
  CHECK(err("reference,test,mos\na,b,0.1\na,c,high\n") == p + ":3: mos 'high' is not a finite number");
  CHECK(err("reference,test,mos\na,b,\n").find(p + ":2: empty mos") == 0);
  CHECK(err("reference,test,mos\na,b,nan\n").find(p + ":2:") == 0);
  CHECK(err("reference,test,mos\n,b,0.3\n") == p + ":2: empty reference");
  CHECK(err("reference,test,mos\n\"a,b,0.3\n") == p + ":2: unclosed quote");
  // A row whose quoted field holds a line break: its errors name its first
  // line, and a quote left open the line it opened on.
  CHECK(err("reference,test,mos,note\na,b,high,\"x\ny\"\n") == p + ":2: mos 'high' is not a finite number");
  CHECK(err("reference,test,mos,note\na,b,0.5,x\na,c,0.5,\"open\nstill\n") == p + ":3: unclosed quote");
  CHECK(err("reference,test,subject_1\na,b,x\n").find(p + ":2: subject_1 'x'") == 0);
  CHECK(err("ref,test,mos\na,b,0.3\n").find("--columns reference=NAME") != std::string::npos);
  // A long header is named by its first 12 columns.
  std::string wide = "ref";
  for (int k = 1; k < 20; ++k) wide += ",c" + std::to_string(k);
  CHECK(err(wide + "\n" + std::string(19, ',') + "\n") ==
        p + ": header has no column 'reference' (columns: ref, c1, c2, c3, c4, c5, c6, c7, c8, c9, c10, c11, and 8 more); "
            "map yours with --columns reference=NAME");
  CHECK(err("reference,test,mos\n") == p + ": no score row after the header");
  CHECK(err("") == p + ": empty score file (no header line)");
  CHECK(error_of([&] { read_scores(d + "/missing.csv"); }).find("missing.csv") != std::string::npos);
}

// ------------------------------------------------------------ statistics

TEST_CASE("statistics: Spearman with ties, Pearson, RMSE, bootstrap, grouped folds") {
  // x ranks with a tie: (1, 2.5, 2.5, 4); y = x^3 keeps the order.
  const std::vector<double> x = {1, 2, 2, 5}, y = {1, 8, 8, 125};
  CHECK(ranks(x) == std::vector<double>{1, 2.5, 2.5, 4});
  CHECK(spearman(x, y) == doctest::Approx(1.0));
  CHECK(spearman(x, {4, 3, 2, 1}) == doctest::Approx(-0.9486832980505138));  // hand: -4.5 / sqrt(4.5 * 5)
  CHECK(pearson({1, 2, 3}, {2, 4, 6}) == doctest::Approx(1.0));
  CHECK(pearson({1, 2, 3}, {1, 3, 2}) == doctest::Approx(0.5));
  CHECK(rmse({1, 2}, {2, 4}) == doctest::Approx(std::sqrt(2.5)));
  const auto ci = bootstrap_interval({1, 2, 3, 4, 5, 6, 7, 8}, {1.1, 1.9, 3.2, 3.9, 5.3, 5.8, 7.1, 8.2}, pearson);
  const double r = pearson({1, 2, 3, 4, 5, 6, 7, 8}, {1.1, 1.9, 3.2, 3.9, 5.3, 5.8, 7.1, 8.2});
  CHECK(ci.lo <= r);
  CHECK(ci.hi >= r);
  CHECK(ci.lo > 0.98);
  const std::vector<std::string> g = {"a", "a", "a", "b", "b", "c", "d", "d"};
  const auto fold = group_folds(g, 3);
  for (std::size_t i = 0; i < g.size(); ++i)
    for (std::size_t j = 0; j < g.size(); ++j)
      if (g[i] == g[j]) CHECK(fold[i] == fold[j]);
  std::vector<int> size(3, 0);
  for (int f : fold) ++size[f];
  CHECK(*std::max_element(size.begin(), size.end()) == 3);  // a | b+c | d: 3, 3, 2 (or the like)
  CHECK(*std::min_element(size.begin(), size.end()) == 2);
  CHECK(error_of([&] { group_folds(g, 5); }).find("5 folds need at least 5 groups") == 0);
}

TEST_CASE("statistics: a correlation with a constant side is undefined (NaN), not 0") {
  CHECK(std::isnan(pearson({1, 2, 3}, {0.5, 0.5, 0.5})));
  CHECK(std::isnan(spearman({0.2, 0.2, 0.2}, {1, 2, 3})));
  CHECK(std::isnan(pearson({1}, {2})));
  CHECK(format_correlation(std::nan("")) == "undefined");
  CHECK(format_correlation(-0.12345) == "-0.1235");
  // Resamples that repeat one pair are undefined and left out; with
  // constant scores every resample is, and so are the bounds.
  const auto all_nan = bootstrap_interval({1, 2, 3, 4}, {5, 5, 5, 5}, pearson, 200);
  CHECK(std::isnan(all_nan.lo));
  CHECK(std::isnan(all_nan.hi));
  const auto two = bootstrap_interval({1, 2}, {1, 3}, pearson, 200);  // half the resamples repeat a pair
  CHECK(two.lo == doctest::Approx(1.0));
  CHECK(two.hi == doctest::Approx(1.0));
}

// ------------------------------------------------------------ fits

TEST_CASE("the curve fit recovers a and b: exactly from noise-free scores, within 4 standard errors with noise") {
  std::vector<double> x;
  for (int i = 0; i < 40; ++i) x.push_back(0.02 * i);
  const double a = 2.1, b = -5.3;
  std::vector<double> y;
  for (double v : x) y.push_back(psychometric(v, a, b));
  const CurveFit f = fit_curve(x, y);
  // Noise-free: the truth is a zero-residual minimum; the solver's 1e-14
  // tolerances leave errors far below 1e-6.
  CHECK(f.a == doctest::Approx(a).epsilon(1e-6));
  CHECK(f.b == doctest::Approx(b).epsilon(1e-6));

  const double sigma = 0.03;
  Normal rng{42};
  std::vector<double> yn;
  for (double v : y) yn.push_back(v + sigma * rng());
  const CurveFit g = fit_curve(x, yn);
  Eigen::VectorXd theta(2);
  theta << a, b;
  const Eigen::MatrixXd cov = covariance(
      [&](const Eigen::VectorXd& t) {
        std::vector<double> p;
        for (double v : x) p.push_back(psychometric(v, t[0], t[1]));
        return p;
      },
      theta, sigma);
  // Least squares with Gaussian noise: the estimate is ~normal around the
  // truth with this covariance (to first order), so 4 standard errors fail
  // with probability ~6e-5 (and the seed is fixed).
  CHECK(std::fabs(g.a - a) < 4 * std::sqrt(cov(0, 0)));
  CHECK(std::fabs(g.b - b) < 4 * std::sqrt(cov(1, 1)));
  // A robust loss ignores an outlier that pulls plain least squares.
  std::vector<double> yo = y;
  yo[5] = 0.99;
  const CurveFit plain = fit_curve(x, yo);
  FitOptions huber;
  huber.loss = "cauchy";
  huber.loss_scale = 0.02;
  const CurveFit robust = fit_curve(x, yo, huber);
  CHECK(std::fabs(robust.a - a) < std::fabs(plain.a - a));
  CHECK(std::fabs(robust.a - a) < 0.05);
  CHECK_THROWS_AS(fit_curve({1, 1, 1}, {0.1, 0.2, 0.3}), Error);
  huber.loss = "tukey";
  CHECK_THROWS_AS(fit_curve(x, y, huber), Error);
}

TEST_CASE("the weights fit recovers alpha, beta, gamma and a, b on a real distorted corpus") {
  const Corpus& c = corpus();
  REQUIRE(c.features.size() == 63);
  const auto moments = moments_of(c.features);
  const MsdmWeights truth{0.55, 0.15, 0.30};
  std::vector<double> x;
  for (const auto& m : moments) x.push_back(msdm_from_moments(m[0], m[1], m[2], truth));
  const auto [a, b] = spanning_curve(x);
  std::vector<double> y;
  for (double v : x) y.push_back(psychometric(v, a, b));
  MESSAGE("MSDM (true weights) from " << *std::min_element(x.begin(), x.end()) << " to "
                                      << *std::max_element(x.begin(), x.end()) << "; a = " << a << ", b = " << b);

  const WeightsFit f = fit_weights(moments, y);
  MESSAGE("noise-free: alpha " << f.weights.alpha << " beta " << f.weights.beta << " gamma " << f.weights.gamma
                               << " a " << f.a << " b " << f.b);
  CHECK(f.weights.alpha + f.weights.beta + f.weights.gamma == doctest::Approx(1.0).epsilon(1e-12));
  // Noise-free scores: the truth is a zero-residual minimum of a well-posed
  // problem (63 pairs, 4 parameters, moments not collinear across the
  // corpus); 1e-4 is far above the solver tolerances.
  CHECK(f.weights.alpha == doctest::Approx(truth.alpha).epsilon(1e-4));
  CHECK(f.weights.beta == doctest::Approx(truth.beta).epsilon(1e-4));
  CHECK(f.weights.gamma == doctest::Approx(truth.gamma).epsilon(1e-4));
  CHECK(f.a == doctest::Approx(a).epsilon(1e-4));
  CHECK(f.b == doctest::Approx(b).epsilon(1e-4));

  // Noisy scores (sd 0.02, like the spread of a MOS over ~20 subjects).
  const double sigma = 0.02;
  Normal rng{7};
  std::vector<double> yn;
  for (double v : y) yn.push_back(v + sigma * rng());
  const WeightsFit g = fit_weights(moments, yn);
  MESSAGE("noisy: alpha " << g.weights.alpha << " beta " << g.weights.beta << " gamma " << g.weights.gamma << " a "
                          << g.a << " b " << g.b);
  // Standard errors at the truth, weights parametrised by (alpha, beta),
  // gamma = 1 - alpha - beta.
  Eigen::VectorXd theta(4);
  theta << a, b, truth.alpha, truth.beta;
  const Eigen::MatrixXd cov = covariance(
      [&](const Eigen::VectorXd& t) {
        std::vector<double> p;
        for (const auto& m : moments)
          p.push_back(psychometric(msdm_from_moments(m[0], m[1], m[2], {t[2], t[3], 1 - t[2] - t[3]}), t[0], t[1]));
        return p;
      },
      theta, sigma);
  const double se_alpha = std::sqrt(cov(2, 2)), se_beta = std::sqrt(cov(3, 3));
  const double se_gamma = std::sqrt(cov(2, 2) + cov(3, 3) + 2 * cov(2, 3));
  MESSAGE("standard errors: alpha " << se_alpha << " beta " << se_beta << " gamma " << se_gamma << " a "
                                    << std::sqrt(cov(0, 0)) << " b " << std::sqrt(cov(1, 1)));
  CHECK(std::fabs(g.weights.alpha - truth.alpha) < 4 * se_alpha);
  CHECK(std::fabs(g.weights.beta - truth.beta) < 4 * se_beta);
  CHECK(std::fabs(g.weights.gamma - truth.gamma) < 4 * se_gamma);
  CHECK(std::fabs(g.a - a) < 4 * std::sqrt(cov(0, 0)));
  CHECK(std::fabs(g.b - b) < 4 * std::sqrt(cov(1, 1)));
}

TEST_CASE("calibrate(): statistics, grouped cross-validation and bootstrap on the corpus") {
  const Corpus& c = corpus();
  const auto moments = moments_of(c.features);
  const MsdmWeights truth{0.55, 0.15, 0.30};
  std::vector<double> x;
  for (const auto& m : moments) x.push_back(msdm_from_moments(m[0], m[1], m[2], truth));
  const auto [a, b] = spanning_curve(x);
  ScoreFile s = c.scores;
  for (std::size_t i = 0; i < s.rows.size(); ++i) s.rows[i].mos = 10 * psychometric(x[i], a, b);  // scores on 0..10

  CalibrateOptions o;
  o.fit_weights = true;
  o.scale = 10;
  o.folds = 3;
  const CalibrationResult r = calibrate(s, c.features, o);
  CHECK(r.calibration.statistics.spearman == doctest::Approx(1.0));
  CHECK(r.calibration.statistics.rmse < 1e-4);
  CHECK(r.calibration.groups.size() == 3);
  CHECK(r.calibration.folds == 3);
  // Every group follows the same law, so out-of-fold predictions are exact
  // too: the cross-validation measures generalisation across source models.
  CHECK(r.calibration.cv.rmse < 1e-3);
  CHECK(r.spearman_interval.lo == doctest::Approx(1.0));
  CHECK(r.calibration.weights.alpha == doctest::Approx(truth.alpha).epsilon(1e-3));

  // The curve alone on MSDM2: monotone relation, positive correlations.
  CalibrateOptions o2;
  o2.metric = "msdm2";
  o2.scale = 10;
  const CalibrationResult r2 = calibrate(s, c.features, o2);
  CHECK(r2.calibration.statistics.pearson > 0);
  CHECK(r2.calibration.pairs.size() == 63);

  o.scale = 1;  // scores up to 10 with scale 1
  CHECK(error_of([&] { calibrate(s, c.features, o); }).find("--scale") != std::string::npos);
  o.scale = 10;
  o.metric = "msdm2";
  CHECK(error_of([&] { calibrate(s, c.features, o); }).find("--metric msdm") != std::string::npos);
}

// ------------------------------------------------------------ files

TEST_CASE("calibration files: round trip, predict/inverse, refused with the file name") {
  const std::string d = fresh_dir("calibration_files");
  Calibration c;
  c.metric = "msdm";
  c.a = 0.8;
  c.b = -3.1;
  c.scale = 5;
  c.has_weights = true;
  c.weights = {0.5, 0.2, 0.3};
  c.statistics = {0.9, 0.85, 0.1, 1};
  c.pairs.push_back({"r.off", "t.off", "r.off", 0.3, 2.5});
  c.groups["r.off"] = {1, 1, 0, 1};
  c.folds = 2;
  c.cv = {0.7, 0.6, 0.2, 1};
  write_calibration(d + "/c.json", c);
  const Calibration r = read_calibration(d + "/c.json");
  CHECK(r.metric == "msdm");
  CHECK(r.a == c.a);
  CHECK(r.b == c.b);
  CHECK(r.scale == 5);
  CHECK(r.has_weights);
  CHECK(r.weights.gamma == 0.3);
  CHECK(r.pairs.size() == 1);
  CHECK(r.pairs[0].mos == 2.5);
  CHECK(r.cv.rmse == 0.2);
  CHECK(r.folds == 2);
  CHECK(r.predict(0.3) == doctest::Approx(5 * (1 - 0.5 * std::erfc(-(0.8 - 3.1 * 0.3) / std::sqrt(2.0)))));
  CHECK(r.inverse(r.predict(0.37)) == doctest::Approx(0.37).epsilon(1e-9));
  CHECK(r.groups.at("r.off").spearman == 1.0);

  // An undefined correlation (one pair in a group) is written as null and read back as NaN.
  c.groups["r.off"] = {std::nan(""), std::nan(""), 0, 1};
  write_calibration(d + "/undefined.json", c);
  CHECK(test::slurp(d + "/undefined.json").find("\"spearman\": null") != std::string::npos);
  const Calibration u = read_calibration(d + "/undefined.json");
  CHECK(std::isnan(u.groups.at("r.off").spearman));
  CHECK(std::isnan(u.groups.at("r.off").pearson));
  CHECK(u.statistics.spearman == 0.9);
  CHECK_THROWS_AS(r.inverse(5.0), Error);
  CHECK_THROWS_AS(r.inverse(-1.0), Error);

  auto err = [&](const std::string& text) {
    write_file(d + "/bad.json", text);
    return error_of([&] { read_calibration(d + "/bad.json"); });
  };
  const std::string p = d + "/bad.json";
  CHECK(err("{").find(p + ": not a JSON calibration file") == 0);
  CHECK(err("{\"metric\":\"msdm\"}") == p + ": calibration file lacks \"parameters\"");
  CHECK(err("{\"metric\":\"msdm\",\"parameters\":{\"a\":1}}") == p + ": calibration file lacks parameters.b");
  CHECK(err("{\"metric\":\"msdm\",\"parameters\":{\"a\":1,\"b\":0}}").find("parameters.b is 0") != std::string::npos);
  CHECK(err("{\"metric\":\"msdm\",\"parameters\":{\"a\":1,\"b\":-2},\"weights\":{\"alpha\":-1,\"beta\":1,\"gamma\":1}}")
            .find("weights must be non-negative") != std::string::npos);
  CHECK(error_of([&] { read_calibration(d + "/none.json"); }).find("none.json") != std::string::npos);
  const std::string svg = plot_svg(c, "MSDM");
  CHECK(svg.find("<svg") != std::string::npos);
  CHECK(svg.find("<polyline") != std::string::npos);
  CHECK(svg.find("</svg>") != std::string::npos);
}

TEST_CASE("msdm calibrate: JSON contract, cached features, calibration file and plot, bad input") {
  const Corpus& c = corpus();
  const auto moments = moments_of(c.features);
  const MsdmWeights truth{0.55, 0.15, 0.30};
  std::vector<double> x;
  for (const auto& m : moments) x.push_back(msdm_from_moments(m[0], m[1], m[2], truth));
  const auto [a, b] = spanning_curve(x);
  std::string csv = "reference,test,group,mos\n";
  for (std::size_t i = 0; i < x.size(); ++i) {
    const auto& r = c.scores.rows[i];
    char mos[64];
    std::snprintf(mos, sizeof mos, "%.17g", psychometric(x[i], a, b));
    csv += r.reference + "," + r.test + "," + r.group + "," + mos + "\n";
  }
  const std::string scores = c.dir + "/scores.csv";
  write_file(scores, csv);
  const std::string out = c.dir + "/cal.json", plot = c.dir + "/cal.svg";
  std::string so, se;
  // The folder's feature cache was filled by corpus(): nothing is recomputed.
  REQUIRE(test::run_tool("calibrate \"" + scores + "\" --metric msdm --fit weights --folds 3 --out \"" + out +
                             "\" --plot \"" + plot + "\" --json",
                         &so, &se) == 0);
  const auto j = nlohmann::json::parse(so);
  CHECK(j["metric"] == "msdm");
  CHECK(j["parameters"]["a"].get<double>() == doctest::Approx(a).epsilon(1e-4));
  CHECK(j["parameters"]["b"].get<double>() == doctest::Approx(b).epsilon(1e-4));
  CHECK(j["weights"]["alpha"].get<double>() == doctest::Approx(truth.alpha).epsilon(1e-4));
  CHECK(j["weights"]["beta"].get<double>() == doctest::Approx(truth.beta).epsilon(1e-4));
  CHECK(j["weights"]["gamma"].get<double>() == doctest::Approx(truth.gamma).epsilon(1e-4));
  CHECK(j["spearman"].get<double>() == doctest::Approx(1.0));
  CHECK(j["pearson"].get<double>() == doctest::Approx(1.0));
  CHECK(j["rmse"].get<double>() < 1e-5);
  CHECK(j["groups"].size() == 3);
  CHECK(j["cv"]["folds"] == 3);
  CHECK(j["pairs"] == 63);
  CHECK(j["features"]["computed"] == 0);
  const Calibration cal = read_calibration(out);
  CHECK(cal.has_weights);
  CHECK(cal.pairs.size() == 63);
  std::ifstream svg(plot);
  CHECK(svg.good());

  // Curve only on MSDM2 (features from the cache too).
  REQUIRE(test::run_tool("calibrate \"" + scores + "\" --metric msdm2 --out \"" + out + "\" --json", &so, &se) == 0);
  CHECK(nlohmann::json::parse(so).contains("weights") == false);
  CHECK(nlohmann::json::parse(so)["features"]["computed"] == 0);

  // Scores that fall as the metric grows (quality): fitted, with a note that
  // budgets will refuse the file.
  std::string reversed = "reference,test,group,mos\n";
  for (std::size_t i = 0; i < x.size(); ++i) {
    const auto& r = c.scores.rows[i];
    char mos[64];
    std::snprintf(mos, sizeof mos, "%.17g", 1.0 - psychometric(x[i], a, b));
    reversed += r.reference + "," + r.test + "," + r.group + "," + mos + "\n";
  }
  write_file(c.dir + "/reversed.csv", reversed);
  REQUIRE(test::run_tool("calibrate \"" + c.dir + "/reversed.csv\" --metric msdm2 --json", &so, &se) == 0);
  CHECK(nlohmann::json::parse(so)["parameters"]["b"].get<double>() > 0);
  CHECK(se.find("the fitted curve falls as msdm2 grows") != std::string::npos);
  CHECK(test::run_tool("calibrate \"" + scores + "\" --metric msdm2 --json", &so, &se) == 0);
  CHECK(se.find("falls") == std::string::npos);

  // A test mesh out of its reference's frame gets a note naming the line.
  {
    Mesh far = load_mesh(c.dir + "/model0_noise_all_0.0010.off");
    for (auto v : far.vertices()) far.set_point(v, far.point(v) + Mesh::Point(100.0, 0, 0));
    save_mesh(c.dir + "/far.off", far);
    write_file(c.dir + "/far.csv", "reference,test,mos\nmodel0.off,model0_noise_all_0.0010.off,0.2\n"
                                   "model0.off,far.off,0.4\nmodel0.off,model0_noise_all_0.0020.off,0.3\n");
    REQUIRE(test::run_tool("calibrate \"" + c.dir + "/far.csv\" --metric msdm2 --no-cache", &so, &se) == 0);
    CHECK(se.find("far.csv:3: ") != std::string::npos);
    CHECK(se.find("far.off: its bounding box does not overlap the reference's") != std::string::npos);
    CHECK(std::count(se.begin(), se.end(), '\n') == 1);
  }

  // What loading says about a file is noted once, naming the line of its
  // first row; --weld joins a soup's seams, and is part of the cache key.
  {
    test::write_soup_obj(load_mesh(c.dir + "/model0.off"), c.dir + "/soup.obj");
    const std::string rows = c.dir + "/soup_dir";
    std::filesystem::create_directories(rows);
    write_file(rows + "/soup.csv", "reference,test,mos\n../model0.off,../soup.obj,0.2\n"
                                   "../model0.off,../model0_noise_all_0.0010.off,0.3\n../model0.off,../soup.obj,0.25\n");
    REQUIRE(test::run_tool("calibrate \"" + rows + "/soup.csv\" --metric msdm2 --json", &so, &se) == 0);
    CHECK(nlohmann::json::parse(so)["features"]["computed"] == 2);
    CHECK(se.find("soup.csv:2: ") != std::string::npos);
    CHECK(se.find("soup.obj: ") != std::string::npos);
    const std::size_t seams = se.find("seams, not joined");
    CHECK(seams != std::string::npos);
    CHECK(se.find("seams, not joined", seams + 1) == std::string::npos);  // once for its two rows
    REQUIRE(test::run_tool("calibrate \"" + rows + "/soup.csv\" --metric msdm2 --weld --json", &so, &se) == 0);
    CHECK(nlohmann::json::parse(so)["features"]["computed"] == 2);  // not the unwelded features of the cache
    CHECK(se.find("soup.obj: welded ") != std::string::npos);
    REQUIRE(test::run_tool("calibrate \"" + rows + "/soup.csv\" --metric msdm2 --weld --json", &so, &se) == 0);
    CHECK(nlohmann::json::parse(so)["features"]["computed"] == 0);
  }

  // Usage errors exit 2, bad files exit 1 naming the line.
  CHECK(test::run_tool("calibrate \"" + scores + "\" --metric msdm2 --fit weights", &so, &se) == 2);
  CHECK(test::run_tool("calibrate \"" + scores + "\" --columns colour=x", &so, &se) == 2);
  write_file(c.dir + "/bad.csv", "reference,test,mos\nmodel0.off,model0_noise_all_0.0010.off,0.2\nmodel0.off,x.off,oops\n");
  CHECK(test::run_tool("calibrate \"" + c.dir + "/bad.csv\"", &so, &se) == 1);
  CHECK(se.find("bad.csv:3: mos 'oops'") != std::string::npos);
  write_file(c.dir + "/missing.csv", "reference,test,mos\nmodel0.off,nothere.off,0.2\nmodel0.off,nothere.off,0.3\n");
  CHECK(test::run_tool("calibrate \"" + c.dir + "/missing.csv\"", &so, &se) == 1);
  CHECK(se.find("missing.csv:2:") != std::string::npos);
  CHECK(test::run_tool("calibrate \"" + scores + "\" --out \"" + scores + "\"", &so, &se) == 1);
  // Scores out of range and too few rows are refused before any mesh is
  // read: the rows name meshes that do not exist, and the message is the
  // score's, not the mesh's.
  write_file(c.dir + "/scale.csv", "reference,test,mos\nmodel0.off,nothere.off,0.5\nmodel0.off,nothere2.off,7.5\n");
  CHECK(test::run_tool("calibrate \"" + c.dir + "/scale.csv\"", &so, &se) == 1);
  CHECK(se.find("scale.csv:3: score 7.5 is outside [0, 1]; give the score scale with --scale") != std::string::npos);
  CHECK(test::run_tool("calibrate \"" + c.dir + "/scale.csv\" --scale 10 --fit weights", &so, &se) == 1);
  CHECK(se.find("weights fit needs at least 4 pairs") != std::string::npos);
  CHECK(test::run_tool("calibrate \"" + c.dir + "/scale.csv\" --scale 10", &so, &se) == 1);
  CHECK(se.find("scale.csv:2: ") != std::string::npos);
  CHECK(se.find("nothere.off: cannot open") != std::string::npos);
  // Two outputs naming one file, and an output over the folder's feature cache.
  const std::string dotted_out = c.dir + "/./cal_same.json";
  CHECK(test::run_tool("calibrate \"" + scores + "\" --out \"" + c.dir + "/cal_same.json\" --plot \"" + dotted_out + "\"",
                       &so, &se) == 2);
  CHECK(se.find("name the same file") != std::string::npos);
  const std::string cache_file = c.dir + "/msdm_features.json";
  const auto cache_size = std::filesystem::file_size(cache_file);
  CHECK(test::run_tool("calibrate \"" + scores + "\" --out \"" + cache_file + "\"", &so, &se) == 2);
  CHECK(se.find("feature cache") != std::string::npos);
  CHECK(test::run_tool("calibrate \"" + scores + "\" --plot \"" + cache_file + "\"", &so, &se) == 2);
  CHECK(std::filesystem::file_size(cache_file) == cache_size);
  CHECK(test::run_tool("calibrate \"" + scores + "\" --folds 4 --metric rms", &so, &se) == 1);
  CHECK(se.find("4 folds need at least 4 groups") != std::string::npos);

  // Scores that do not vary: the correlations are undefined (null), and the
  // flat curve is not written as a calibration file (it could not be used).
  std::string flat = "reference,test,group,mos\n";
  for (const auto& r : c.scores.rows) flat += r.reference + "," + r.test + "," + r.group + ",0.5\n";
  write_file(c.dir + "/flat.csv", flat);
  REQUIRE(test::run_tool("calibrate \"" + c.dir + "/flat.csv\" --json", &so, &se) == 0);
  const auto f = nlohmann::json::parse(so);
  CHECK(f["spearman"].is_null());
  CHECK(f["pearson"].is_null());
  CHECK(f["rmse"].get<double>() == doctest::Approx(0.0));
  const std::string flat_out = c.dir + "/flat.json";
  CHECK(test::run_tool("calibrate \"" + c.dir + "/flat.csv\" --out \"" + flat_out + "\"", &so, &se) == 1);
  CHECK(se.find("flat") != std::string::npos);
  CHECK(!std::filesystem::exists(flat_out));
}
