// Benchmark of the two perceptual loops on real meshes: the bits `msdm
// quantize` chooses at MSDM budgets 0.1, 0.2, 0.3 against the fixed bit depths
// of Draco (11) and gltfpack (14), and the watermark strength `msdm watermark
// embed` reaches at the same budgets with the bit error rates of the marks
// under the standard attacks. Prints markdown tables (bench/run_quantize.sh
// writes them into bench/RESULTS.md).
//
//   bench_quantize [--cache DIR] [--data DIR] [--payload-bits N] [--threads N] MESH...
//   MESH: bimba | armadillo | dragon-res2 | dragon-res3 | dragon-res4 | a path
#include "algorithms/quantize.h"
#include "algorithms/watermark.h"
#include "control/bit_search.h"
#include "control/mesh_score.h"
#include "control/strength_search.h"
#include "metric/mesh_io.h"
#include "bench/bench_util.h"

#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using namespace msdm;

namespace {

using clock_type = std::chrono::steady_clock;
using bench::since;

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "bench_quantize: " << why << "\n";
  std::exit(2);
}

std::string fmt(double v, int digits = 4) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

struct MeshRun {
  std::string name, path;
  std::size_t vertices = 0;
  // quantization
  std::map<double, BitSearchResult> bits;
  std::map<double, double> bits_seconds;
  double draco = 0, gltfpack = 0;
  // watermark
  std::map<double, StrengthSearchResult> strength;
  std::map<double, double> strength_seconds;
  std::map<double, std::vector<AttackOutcome>> attacks;
  std::string problem;
};

}  // namespace

int main(int argc, char** argv) {
  std::string cache = bench::default_cache(MSDM_BENCH_DEFAULT_CACHE), data = MSDM_BENCH_SHARED_DATA;
  std::size_t payload_bits = 64;
  int threads = 0;
  std::vector<std::string> names;
  bench::for_each_arg(
      argc, argv,
      [&](const std::string& a, const bench::ArgValue& value) {
        if (a == "--cache") cache = value();
        else if (a == "--data") data = value();
        else if (a == "--payload-bits") payload_bits = std::stoul(value());
        else if (a == "--threads") threads = std::stoi(value());
        else names.push_back(a);
      },
      usage);
  if (names.empty()) names = {"bimba", "armadillo", "dragon-res2"};
  if (threads > 0) omp_set_num_threads(threads);

  const std::vector<double> budgets = {0.1, 0.2, 0.3};
  const std::string key = "msdm-bench";
  std::vector<int> payload(payload_bits);
  {
    SplitMix64 rng(2007);
    for (int& b : payload) b = int(rng.next() >> 63);
  }

  std::vector<MeshRun> runs;
  for (const std::string& n : names) {
    MeshRun r;
    r.name = n;
    r.path = bench::named_mesh(n, data, cache);
    std::cerr << "== " << r.name << " (" << r.path << ")\n";
    try {
      const Mesh mesh = load_mesh(r.path);
      r.vertices = mesh.n_vertices();
      const MeshScorer scorer(mesh, ScoreMetric::msdm, threads);
      auto score = [&](const Mesh& m) { return scorer.score(m); };
      for (double b : budgets) {
        const auto t0 = clock_type::now();
        r.bits[b] = search_bits(mesh, score, b);
        r.bits_seconds[b] = since(t0);
        std::cerr << "  quantize budget " << b << ": " << r.bits[b].bits << " bits, " << r.bits_seconds[b] << " s\n";
      }
      for (int q : {11, 14}) {
        Mesh m = mesh;
        quantize_positions(m, q);
        (q == 11 ? r.draco : r.gltfpack) = score(m);
      }
      for (double b : budgets) {
        const auto t0 = clock_type::now();
        r.strength[b] = search_strength(mesh, key, payload, score, b);
        r.strength_seconds[b] = since(t0);
        std::cerr << "  watermark budget " << b << ": alpha " << r.strength[b].strength << ", "
                  << r.strength_seconds[b] << " s\n";
        if (r.strength[b].found) {
          const MeshScorer marked(r.strength[b].marked, ScoreMetric::msdm, threads);
          r.attacks[b] = run_attacks(r.strength[b].marked, key, payload, marked);
          r.strength[b].marked = Mesh();  // free it
        }
      }
    } catch (const std::exception& e) {
      r.problem = e.what();
      std::cerr << "  problem: " << r.problem << "\n";
    }
    runs.push_back(std::move(r));
  }

  // ---- quantization table
  std::cout << "\n| mesh | vertices | bits at MSDM <= 0.1 (score; q-1) | bits at <= 0.2 | bits at <= 0.3 | MSDM at 11 bits (Draco) | MSDM at 14 bits (gltfpack) | search s (0.1 / 0.2 / 0.3) |\n";
  std::cout << "|---|---:|---|---|---|---:|---:|---|\n";
  for (const MeshRun& r : runs) {
    if (!r.problem.empty() && r.bits.empty()) continue;
    std::cout << "| " << r.name << " | " << r.vertices;
    for (double b : budgets) {
      const BitSearchResult& s = r.bits.at(b);
      double below = -1;
      for (const auto& [q, v] : s.curve)
        if (q == s.bits - 1) below = v;
      std::cout << " | " << (s.found ? std::to_string(s.bits) + " (" + fmt(s.value) + "; " + std::to_string(s.bits - 1) +
                                           ": " + fmt(below) + ")"
                                     : "not found");
    }
    std::cout << " | " << fmt(r.draco) << " | " << fmt(r.gltfpack) << " | " << fmt(r.bits_seconds.at(0.1), 3) << " / "
              << fmt(r.bits_seconds.at(0.2), 3) << " / " << fmt(r.bits_seconds.at(0.3), 3) << " |\n";
  }
  std::cout << "\ncurves (bits: MSDM, every depth the searches evaluated):\n\n";
  for (const MeshRun& r : runs) {
    if (r.bits.empty()) continue;
    std::map<int, double> all;
    for (const auto& [b, s] : r.bits)
      for (const auto& [q, v] : s.curve) all[q] = v;
    std::cout << "- " << r.name << ":";
    for (const auto& [q, v] : all) std::cout << " " << q << ": " << fmt(v);
    std::cout << "\n";
  }

  // ---- watermark strength table
  std::cout << "\n| mesh | payload bits | alpha at MSDM <= 0.1 (score) | alpha at <= 0.2 | alpha at <= 0.3 | embeddings scored (0.1 / 0.2 / 0.3) | search s (0.1 / 0.2 / 0.3) |\n";
  std::cout << "|---|---:|---|---|---|---|---|\n";
  for (const MeshRun& r : runs) {
    if (r.strength.size() != budgets.size()) continue;
    std::cout << "| " << r.name << " | " << payload_bits;
    for (double b : budgets) {
      const StrengthSearchResult& s = r.strength.at(b);
      std::cout << " | " << (s.found ? fmt(s.strength, 3) + " (" + fmt(s.value) + ")" : "none (min alpha " +
                                                                                        fmt(s.curve.empty() ? 0 : s.curve.front().value) + ")");
    }
    std::cout << " | " << r.strength.at(0.1).curve.size() << " / " << r.strength.at(0.2).curve.size() << " / "
              << r.strength.at(0.3).curve.size() << " | " << fmt(r.strength_seconds.at(0.1), 3) << " / "
              << fmt(r.strength_seconds.at(0.2), 3) << " / " << fmt(r.strength_seconds.at(0.3), 3) << " |\n";
  }

  // ---- BER tables, one per budget
  for (double b : budgets) {
    std::vector<const MeshRun*> with;
    for (const MeshRun& r : runs)
      if (r.attacks.count(b)) with.push_back(&r);
    if (with.empty()) continue;
    std::cout << "\nBER (score of the attacked mesh against the marked one) of the mark embedded at MSDM <= " << b << ":\n\n";
    std::cout << "| attack | parameter |";
    for (const MeshRun* r : with) std::cout << " " << r->name << " (alpha " << fmt(r->strength.at(b).strength, 3) << ") |";
    std::cout << "\n|---|---:|";
    for (std::size_t i = 0; i < with.size(); ++i) std::cout << "---|";
    std::cout << "\n";
    const std::vector<AttackOutcome>& first = with.front()->attacks.at(b);
    for (std::size_t i = 0; i < first.size(); ++i) {
      std::cout << "| " << first[i].name << " | " << (first[i].has_parameter ? fmt(first[i].parameter) : "-") << " |";
      for (const MeshRun* r : with) {
        const AttackOutcome& o = r->attacks.at(b)[i];
        std::cout << " " << (std::isnan(o.ber) ? "-" : fmt(o.ber, 3)) << " (" << fmt(o.value, 3)
                  << (o.metric == "msdm" ? "" : ", " + o.metric) << ") |";
      }
      std::cout << "\n";
    }
  }
  std::vector<std::string> problems;
  for (const MeshRun& r : runs)
    if (!r.problem.empty()) problems.push_back(r.name + ": " + r.problem);
  return bench::finish(argc, argv, problems);
}
