// Benchmark of spatially adaptive quantization (control/adaptive_bit_search.h,
// what `msdm quantize --adaptive` runs): at each budget, the bits of uniform
// quantization (q* of search_bits, 3 q* V + 5) against the total bits of the
// octree cells with their own depths (payload + header), the score of both,
// the trials and the time. Prints a markdown table.
//
//   bench_adaptive_quantize [--data DIR] [--cache DIR] [--metric msdm|msdm2] [--budgets 0.1,0.2,0.3]
//                           [--depths 2,3] [--leaf-vertices N] [--order ratio|vertices] [--threads N] MESH...
//   MESH: bimba | armadillo | dragon-res2 | dragon-res3 | dragon-res4 | a path
#include "control/adaptive_bit_search.h"
#include "control/mesh_score.h"
#include "metric/mesh_io.h"
#include "bench/bench_util.h"

#include <omp.h>

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using namespace msdm;

namespace {

std::string fmt(double v, int digits = 4) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "bench_adaptive_quantize: " << why << "\n";
  std::exit(2);
}

std::vector<double> numbers(const std::string& list) {
  std::vector<double> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(std::stod(item));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string cache = bench::default_cache(MSDM_BENCH_DEFAULT_CACHE), data = MSDM_BENCH_SHARED_DATA;
  std::string metric = "msdm", order = "ratio";
  std::vector<double> budgets = {0.1, 0.2, 0.3}, depths = {2, 3};
  std::size_t leaf_vertices = 64;
  int threads = 0;
  std::vector<std::string> names;
  bench::for_each_arg(
      argc, argv,
      [&](const std::string& a, const bench::ArgValue& value) {
        if (a == "--cache") cache = value();
        else if (a == "--data") data = value();
        else if (a == "--metric") metric = value();
        else if (a == "--budgets") budgets = numbers(value());
        else if (a == "--depths") depths = numbers(value());
        else if (a == "--leaf-vertices") leaf_vertices = std::stoul(value());
        else if (a == "--order") order = value();
        else if (a == "--threads") threads = std::stoi(value());
        else names.push_back(a);
      },
      usage);
  if (metric != "msdm" && metric != "msdm2") usage("--metric must be msdm or msdm2");
  if (order != "ratio" && order != "vertices") usage("--order must be ratio or vertices");
  if (names.empty()) names = {"bimba", "armadillo"};
  if (threads > 0) omp_set_num_threads(threads);
  const ScoreMetric sm = metric == "msdm" ? ScoreMetric::msdm : ScoreMetric::msdm2;

  std::cout << "| mesh | vertices | " << metric << " budget | octree depth | cells | q* (score) | uniform bits (per vertex) "
            << "| adaptive bits (per vertex; header) | saved | adaptive " << metric << " | bits: vertices "
            << "| trials (kept) | uniform s | adaptive s |\n";
  std::cout << "|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---|---:|---:|---:|\n";
  std::vector<std::string> problems;
  for (const std::string& n : names) {
    const std::string path = bench::named_mesh(n, data, cache);
    std::cerr << "== " << n << " (" << path << ")\n";
    try {
      const Mesh mesh = load_mesh(path);
      const MeshScorer scorer(mesh, sm, threads);
      const double V = double(mesh.n_vertices());
      for (double b : budgets)
        for (double d : depths) {
          AdaptiveSearchOptions o;
          o.octree.max_depth = int(d);
          o.octree.leaf_vertices = leaf_vertices;
          o.order = order == "ratio" ? CellOrder::best_ratio : CellOrder::most_vertices;
          o.threads = threads;
          const AdaptiveSearchResult r = search_adaptive_bits(mesh, scorer, b, o);
          if (!r.found) {
            problems.push_back(n + ": no uniform bit depth within " + fmt(b));
            continue;
          }
          std::map<int, std::size_t> histogram;
          for (std::size_t i = 0; i < r.tree.leaves.size(); ++i)
            if (!r.tree.leaves[i].vertices.empty()) histogram[r.leaf_bits[i]] += r.tree.leaves[i].vertices.size();
          std::string h;
          for (auto it = histogram.rbegin(); it != histogram.rend(); ++it)
            h += (h.empty() ? "" : ", ") + std::to_string(it->first) + ": " + std::to_string(it->second);
          std::cout << "| " << n << " | " << mesh.n_vertices() << " | " << fmt(b) << " | " << int(d) << " | " << r.cells
                    << " | " << r.uniform.bits << " (" << fmt(r.uniform.value) << ") | " << r.uniform_bits << " ("
                    << fmt(double(r.uniform_bits) / V) << ") | " << r.bits.total() << " ("
                    << fmt(double(r.bits.total()) / V) << "; " << r.bits.header() << ") | "
                    << fmt(100.0 * (1.0 - double(r.bits.total()) / double(r.uniform_bits)), 3) << " % | "
                    << fmt(r.value) << " | " << h << " | " << r.trials << " (" << r.kept << ") | "
                    << fmt(r.uniform_seconds, 3) << " | " << fmt(r.seconds - r.uniform_seconds, 3) << " |"
                    << std::endl;
          std::cerr << "  budget " << b << " depth " << d << ": " << r.seconds << " s\n";
        }
    } catch (const std::exception& e) {
      problems.push_back(n + ": " + e.what());
      std::cerr << "  problem: " << e.what() << "\n";
    }
  }
  return bench::finish(argc, argv, problems);
}
