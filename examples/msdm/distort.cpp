// msdm distort IN OUTDIR: the seed's corpus of distorted versions (noise
// addition, Taubin smoothing, on the whole mesh or on its smooth,
// intermediate or rough regions; Lavoue et al. 2006 section 3.1.1) and a
// manifest CSV ready for `msdm calibrate`.
#include "commands.h"

#include "algorithms/distortions.h"
#include "calibration/atomic_write.h"
#include "calibration/scores.h"
#include "metric/mesh_io.h"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <iostream>
#include <map>
#include <memory>

namespace msdm::tool {

namespace {

namespace fs = std::filesystem;

struct DistortCli {
  std::string input, outdir;
  bool corpus_seed = false;
  std::string corpus;
  double noise = -1;
  int taubin = -1;
  std::string region = "all";
  std::uint64_t seed = 1;
  bool json = false;
};

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

int run_distort(const DistortCli& o) {
  const int modes = (!o.corpus.empty()) + (o.noise >= 0) + (o.taubin >= 0);
  if (modes != 1) throw UsageError("give exactly one of --corpus seed, --noise A, --taubin N");
  if (!o.corpus.empty() && o.region != "all") throw UsageError("--region applies to --noise and --taubin, not to --corpus");
  std::vector<Distortion> versions;
  if (!o.corpus.empty()) {
    versions = seed_corpus();
  } else {
    Distortion d;
    d.region = parse_region(o.region);
    if (o.noise >= 0) {
      d.kind = Distortion::Kind::noise;
      d.amplitude = o.noise;
    } else {
      d.kind = Distortion::Kind::taubin;
      d.iterations = o.taubin;
    }
    versions.push_back(d);
  }

  const Mesh input = load_input(o.input);
  std::error_code ec;
  fs::create_directories(o.outdir, ec);
  if (ec || !fs::is_directory(o.outdir)) throw Error(o.outdir + ": cannot create the output folder (" + ec.message() + ")");
  const std::string stem = fs::path(o.input).stem().string();
  const fs::path out(o.outdir);
  const std::string manifest = (out / "manifest.csv").string();
  ensure_not_input(manifest, {o.input});
  // A study fills the manifest's mos column (or subject columns) in place:
  // never write over those scores, nor over the meshes they rate.
  if (fs::exists(manifest)) {
    int scored = 0;
    try {
      scored = first_scored_line(manifest);
    } catch (const Error& e) {
      throw Error(std::string(e.what()) + "; it is not a manifest this tool can read, so nothing was written (move "
                                          "it or choose another folder)");
    }
    if (scored > 0)
      throw Error(manifest + " already holds opinion scores (line " + std::to_string(scored) +
                  "); nothing written (move it or choose another folder)");
  }
  // The reference as the manifest sees it: relative to the manifest's folder.
  fs::path ref_rel = fs::relative(fs::absolute(o.input), fs::absolute(out), ec);
  if (ec || ref_rel.empty()) ref_rel = fs::absolute(o.input);

  std::map<Region, std::vector<char>> masks;  // one roughness analysis per region
  struct Written {
    Distortion d;
    std::string file;
    std::size_t moved;
  };
  std::vector<Written> written;
  for (const Distortion& d : versions) {
    if (d.region != Region::all && !masks.count(d.region)) masks[d.region] = region_mask(input, d.region);
    const std::vector<char>* mask = d.region == Region::all ? nullptr : &masks[d.region];
    Mesh m = input;
    if (d.kind == Distortion::Kind::noise)
      add_uniform_noise(m, d.amplitude, o.seed, mask);
    else
      taubin_smooth(m, d.iterations, mask);
    const std::string file = stem + "_" + d.name() + ".off";
    const std::string path = (out / file).string();
    ensure_not_input(path, {o.input});
    save_mesh(path, m);
    // Vertices whose position changed (not those the region offers: noise of
    // amplitude 0, or smoothing where the surface is already flat, moves none).
    std::size_t moved = 0;
    for (auto v : input.vertices()) moved += m.point(v) != input.point(v);
    written.push_back({d, file, moved});
  }
  std::string csv = "reference,test,group,mos,kind,region,strength\n";
  for (const Written& w : written)
    csv += csv_field(ref_rel.string()) + "," + csv_field(w.file) + "," + csv_field(stem) + ",," +
           (w.d.kind == Distortion::Kind::noise ? "noise" : "taubin") + "," + region_name(w.d.region) + "," +
           (w.d.kind == Distortion::Kind::noise ? fmt::format("{}", w.d.amplitude) : std::to_string(w.d.iterations)) +
           "\n";
  write_text_atomic(manifest, csv);

  if (o.json) {
    nlohmann::ordered_json j;
    j["input"] = o.input;
    j["outdir"] = o.outdir;
    j["manifest"] = manifest;
    j["seed"] = o.seed;
    j["vertices"] = input.n_vertices();
    nlohmann::ordered_json v = nlohmann::ordered_json::array();
    for (const Written& w : written) {
      nlohmann::ordered_json e;
      e["test"] = w.file;
      e["kind"] = w.d.kind == Distortion::Kind::noise ? "noise" : "taubin";
      e["region"] = region_name(w.d.region);
      if (w.d.kind == Distortion::Kind::noise) e["amplitude"] = w.d.amplitude;
      else e["iterations"] = w.d.iterations;
      e["moved_vertices"] = w.moved;
      v.push_back(e);
    }
    j["versions"] = v;
    j["count"] = written.size();
    std::cout << json_text(j) << "\n";
  } else {
    std::cout << fmt::format("input            {}  ({} vertices)\n", o.input, input.n_vertices());
    for (const Written& w : written)
      std::cout << fmt::format("  {:<44} {} of {} vertices moved\n", w.file, w.moved, input.n_vertices());
    std::cout << fmt::format("manifest         {}  ({} versions, seed {}, empty mos column)\n", manifest,
                             written.size(), o.seed);
  }
  return 0;
}

}  // namespace

std::function<int()> add_distort(CLI::App& app) {
  auto o = std::make_shared<DistortCli>();
  CLI::App* c = app.add_subcommand("distort", "Write distorted versions of a mesh (the seed's corpus) and a manifest");
  c->add_option("IN", o->input, "mesh to distort: OFF, PLY, OBJ or STL")->required();
  c->add_option("OUTDIR", o->outdir, "folder of the versions and manifest.csv (created if missing)")->required();
  c->add_option("--corpus", o->corpus, "seed: the 21 versions of the seed paper (section 3.1.1)")
      ->check(CLI::IsMember({"seed"}));
  c->add_option("--noise", o->noise, "uniform noise of maximum deviation A (fraction of the largest bbox side)")
      ->check(finite_number())
      ->check(CLI::Range(0.0, 1.0));
  c->add_option("--taubin", o->taubin, "Taubin smoothing, N iterations (lambda 0.5, mu -0.53)")->check(CLI::Range(0, 100000));
  c->add_option("--region", o->region, "all (default), smooth, intermediate or rough (terciles of roughness)")
      ->check(CLI::IsMember({"all", "smooth", "intermediate", "rough"}));
  c->add_option("--seed", o->seed, "noise seed (default 1); the same seed gives the same meshes")
      ->check(non_negative_number());
  c->add_flag("--json", o->json, "print one JSON object");
  add_weld(*c);
  return [o] { return run_distort(*o); };
}

}  // namespace msdm::tool
