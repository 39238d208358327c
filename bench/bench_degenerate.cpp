// Benchmark of `msdm compare` on degenerate copies of a mesh: what broken
// writers and over-eager processing produce, where a search structure built
// for sound meshes can lose its footing (bench/RESULTS.md, "compare", the
// paragraphs on degenerate copies). For each mesh it writes the copies below
// into OUT (the cache's degenerate/ folder by default), runs
// `msdm compare MESH COPY --metric all --symmetric --json` on each, and prints
// a markdown table: the tool's metric time, its peak memory, and the values.
// With --simplify R it runs `msdm simplify COPY OUT --target-ratio R --json`
// instead (OUT beside the copy, STEM_simplified.off): the decimation's time,
// its peak memory, the vertices kept and the score (the trackers' radius
// queries see every piled vertex as near every other); --simplify-with A,B,..
// adds those arguments to it (`--simplify-with --symmetric`, or
// `--simplify-with --metric,msdm`), the score column then being that metric's.
//
//   collapse30, collapse90  30 % / 90 % of the vertices (a fixed draw) moved
//                           onto the position of one vertex: their faces become
//                           spikes from that point (a writer that left
//                           vertices at the origin)
//   flat                    every z set to 0 (a mesh flattened onto a plane,
//                           compared from afar)
//   line                    90 % of the vertices moved onto the x axis
//   bits2                   coordinates quantized to 2 bits (`msdm quantize`'s
//                           rounding): faces collapsed onto a few points and
//                           segments
//   none                    the mesh itself, unchanged (what the others cost
//                           against it)
//
//   bench_degenerate [--cache DIR] [--data DIR] [--out DIR] [--msdm TOOL] [--timeout S] [--copies A,B,..]
//                    [--simplify R [--simplify-with A,B,..]] MESH...
//   MESH: cow | bimba | armadillo | dragon-res2 | dragon-res3 | dragon-res4 | dragon-vrip | a path
#include "algorithms/quantize.h"
#include "metric/mesh_io.h"
#include "bench/bench_util.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

using namespace msdm;

namespace {

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "bench_degenerate: " << why << "\n"
            << "usage: bench_degenerate [--cache DIR] [--data DIR] [--out DIR] [--msdm TOOL] [--timeout S] "
               "[--copies none,collapse30,collapse90,flat,line,bits2] [--simplify R [--simplify-with A,B,..]] MESH...\n";
  std::exit(2);
}

std::string fmt(double v, int digits = 4) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

// The copy `kind` of `mesh`, in place. The draws are fixed (seed 1), so the
// same mesh gives the same copy.
void degrade(Mesh& mesh, const std::string& kind) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Mesh::VertexHandle> vs(mesh.vertices_begin(), mesh.vertices_end());
  if (kind == "collapse30" || kind == "collapse90") {
    const double fraction = kind == "collapse30" ? 0.3 : 0.9;
    const Mesh::Point onto = mesh.point(vs[vs.size() / 3]);
    for (auto v : vs)
      if (u(rng) < fraction) mesh.set_point(v, onto);
  } else if (kind == "flat") {
    for (auto v : vs) {
      Mesh::Point p = mesh.point(v);
      p[2] = 0.0;
      mesh.set_point(v, p);
    }
  } else if (kind == "line") {
    for (auto v : vs)
      if (u(rng) < 0.9) mesh.set_point(v, Mesh::Point(mesh.point(v)[0], 0.0, 0.0));
  } else if (kind == "bits2") {
    quantize_positions(mesh, 2);
  } else if (kind != "none") {
    usage("unknown copy '" + kind + "'");
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string cache = bench::default_cache(MSDM_BENCH_DEFAULT_CACHE), data = MSDM_BENCH_SHARED_DATA, out, tool = MSDM_BENCH_TOOL;
  double timeout = 900.0, simplify = 0.0;
  std::vector<std::string> copies = {"collapse30", "collapse90", "flat", "line", "bits2"};
  std::vector<std::string> meshes, simplify_with;
  bench::for_each_arg(
      argc, argv,
      [&](const std::string& arg, const bench::ArgValue& value) {
        if (arg == "--cache") cache = value();
        else if (arg == "--data") data = value();
        else if (arg == "--out") out = value();
        else if (arg == "--msdm") tool = value();
        else if (arg == "--timeout") timeout = std::stod(value());
        else if (arg == "--simplify") {
          simplify = std::stod(value());
          if (!(simplify > 0.0 && simplify < 1.0)) usage("--simplify takes a ratio in (0, 1)");
        }
        else if (arg == "--simplify-with") {
          std::stringstream list(value());
          for (std::string a; std::getline(list, a, ',');) simplify_with.push_back(a);
        } else if (arg == "--copies") {
          copies.clear();
          std::stringstream list(value());
          for (std::string c; std::getline(list, c, ',');) copies.push_back(c);
        } else if (!arg.empty() && arg[0] == '-') usage("unknown option " + arg);
        else meshes.push_back(arg);
      },
      usage);
  if (meshes.empty()) usage("name at least one mesh");
  if (!simplify_with.empty() && !(simplify > 0.0)) usage("--simplify-with needs --simplify R");
  if (out.empty()) out = cache + "/degenerate";
  std::filesystem::create_directories(out);
  std::vector<std::string> problems;
  if (simplify > 0.0)
    std::cout << "| mesh | copy | vertices | simplify time (s) | peak RSS (MiB) | vertices kept | "
              << (simplify_with.empty() ? "MSDM2" : "score") << " |\n"
              << "|---|---|---:|---:|---:|---:|---:|\n";
  else
    std::cout << "| mesh | copy | vertices | metric time (s) | peak RSS (MiB) | MSDM2 sym. | MSDM sym. | Hausdorff RMS sym. |\n"
              << "|---|---|---:|---:|---:|---:|---:|---:|\n";
  for (const std::string& name : meshes) {
    const std::string path = bench::named_mesh(name, data, cache);
    if (!bench::file_exists(path)) {
      problems.push_back(name + ": " + path + " is missing (bench/fetch_dragon.sh fetches the dragon)");
      continue;
    }
    for (const std::string& kind : copies) {
      const std::string copy = out + "/" + bench::stem_of(path) + "_" + kind + ".off";
      std::size_t vertices = 0;
      try {
        Mesh mesh = load_mesh(path);
        degrade(mesh, kind);
        vertices = mesh.n_vertices();
        save_mesh(copy, mesh);
      } catch (const std::exception& e) {
        problems.push_back(name + " " + kind + ": " + e.what());
        continue;
      }
      const std::string simplified = out + "/" + bench::stem_of(copy) + "_simplified.off";
      std::vector<std::string> cmd =
          simplify > 0.0 ? std::vector<std::string>{tool, "simplify", copy, simplified, "--target-ratio", fmt(simplify, 6), "--json"}
                         : std::vector<std::string>{tool, "compare", path, copy, "--metric", "all", "--symmetric", "--json"};
      if (simplify > 0.0) cmd.insert(cmd.end(), simplify_with.begin(), simplify_with.end());
      const int columns = simplify > 0.0 ? 3 : 4;
      const bench::ProcessResult r = bench::run_process(cmd, out + "/" + bench::stem_of(copy) + ".stderr.txt", timeout);
      std::string row = "| " + name + " | " + kind + " | " + bench::thousands(vertices) + " | ";
      auto dashes = [&] {
        std::string d;
        for (int c = 0; c < columns; ++c) d += " - |";
        return d;
      };
      if (r.timed_out) {
        row += "over " + fmt(timeout) + " (stopped) |" + dashes();
        problems.push_back(name + " " + kind + ": stopped after " + fmt(timeout) + " s");
      } else if (r.exit_code != 0) {
        row += "exit " + std::to_string(r.exit_code) + ": " + bench::first_line(r.stderr_text) + " |" + dashes();
      } else if (simplify > 0.0) {
        // The tool's JSON has no memory figure for simplify: the child's ru_maxrss.
        const auto seconds = bench::json_number(r.stdout_text, "seconds");
        const std::size_t at = r.stdout_text.find("\"vertices\"");
        const auto kept = at == std::string::npos ? std::nullopt : bench::json_number(r.stdout_text.substr(at), "output");
        const auto value = bench::json_number(r.stdout_text, "value");
        row += (seconds ? bench::fixed(*seconds, 2) : "-") + " | " + bench::fixed(r.max_rss_kib / 1024.0, 1) + " | " +
               (kept ? bench::thousands(std::size_t(*kept)) : "-") + " | " + (value ? fmt(*value) : "-") + " |";
      } else {
        auto number = [&](const std::string& key) {
          const auto v = bench::json_number(r.stdout_text, key);
          return v ? fmt(*v) : std::string("-");
        };
        const auto seconds = bench::json_number(r.stdout_text, "seconds");
        const auto peak = bench::json_number(r.stdout_text, "peak_rss_bytes");
        row += (seconds ? bench::fixed(*seconds, 2) : "-") + " | " + (peak ? bench::fixed(*peak / 1048576.0, 1) : "-") +
               " | " + number("msdm2") + " | " + number("msdm") + " | " + number("hausdorff_rms") + " |";
      }
      std::cout << row << "\n" << std::flush;
      std::cerr << " ";
      for (const std::string& c : cmd) std::cerr << " " << bench::shell_quote(c);
      std::cerr << "\n";
    }
  }
  return bench::finish(argc, argv, problems);
}
