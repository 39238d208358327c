// msdm compare REF TEST: MSDM, MSDM2 and geometric baselines of one pair.
#include "commands.h"

#include "metric/baselines.h"
#include "metric/mesh_io.h"
#include "metric/msdm.h"
#include "metric/msdm2.h"
#include "metric/surface.h"

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

namespace msdm::tool {

namespace {

/// Peak resident memory of this process so far (VmHWM), in bytes; 0 when
/// /proc is not there. Per address space, so unlike a parent's ru_maxrss it
/// does not count the pages of the process that started this one.
std::size_t peak_rss_bytes() {
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    if (key == "VmHWM:") {
      std::size_t kib = 0;
      in >> kib;
      return kib * 1024;
    }
    in.ignore(1 << 20, '\n');
  }
  return 0;
}

struct CompareOptions {
  std::string reference, test;
  std::string metric = "msdm2";
  int scales = 3;
  bool symmetric = false;
  std::string interpolation = "reference";
  std::string weights;
  bool project = false;
  bool gaussian = false;
  std::string map, local;
  std::string map_range;
  int threads = 0;
  bool json = false;
};

MsdmWeights parse_weights(const std::string& text) {
  MsdmWeights w;
  if (text.empty()) return w;
  std::stringstream ss(text);
  std::string item;
  std::vector<double> v;
  while (std::getline(ss, item, ',')) {
    double x = 0.0;
    if (!parse_finite(item, &x))
      throw UsageError("--weights takes ALPHA,BETA,GAMMA, three finite numbers; got '" + text + "'");
    v.push_back(x);
  }
  if (v.size() != 3 || v[0] < 0 || v[1] < 0 || v[2] < 0 || v[0] + v[1] + v[2] <= 0)
    throw UsageError("--weights takes ALPHA,BETA,GAMMA, three non-negative numbers, not all 0; got '" + text + "'");
  return {v[0], v[1], v[2]};
}

std::pair<double, double> parse_range(const std::string& text, const std::vector<double>& values) {
  if (text.empty()) {
    double hi = 0;
    for (double v : values) hi = std::max(hi, v);
    return {0.0, hi > 0 ? hi : 1.0};
  }
  const auto comma = text.find(',');
  double lo = 0.0, hi = 0.0;
  if (comma == std::string::npos || !parse_finite(text.substr(0, comma), &lo) ||
      !parse_finite(text.substr(comma + 1), &hi) || !(hi > lo))
    throw UsageError("--map-range takes LO,HI, two finite numbers with LO < HI; got '" + text + "'");
  return {lo, hi};
}

/// For two meshes of as many vertices and faces: how many faces are the same
/// triangle written from another corner or facing the other way, or -1 when
/// some face is another triangle altogether.
long turned_faces(const Surface& a, const Surface& b) {
  if (a.face_count() != b.face_count()) return -1;
  long turned = 0;
  for (std::size_t f = 0; f < a.face_count(); ++f) {
    if (a.triangles[f] == b.triangles[f]) continue;
    std::array<int, 3> x = a.triangles[f], y = b.triangles[f];
    std::sort(x.begin(), x.end());
    std::sort(y.begin(), y.end());
    if (x != y) return -1;
    ++turned;
  }
  return turned;
}

int run_compare(const CompareOptions& o) {
  set_threads(o.threads);
  const MsdmWeights weights = parse_weights(o.weights);
  const bool all = o.metric == "all";
  if ((!o.map.empty() || !o.local.empty()) && (o.metric == "hausdorff" || o.metric == "gld"))
    throw UsageError("--map and --local need a metric with local values (msdm, msdm2 or all)");
  for (const std::string* out : {&o.map, &o.local})
    if (!out->empty()) ensure_not_input(*out, {o.reference, o.test});
  if (!o.map.empty()) check_output(o.map, false);  // a PLY whatever its extension
  if (!o.local.empty()) check_output(o.local, false);
  if (!o.map.empty() && !o.local.empty() && same_file(o.map, o.local))
    throw UsageError("--map and --local name the same file");

  // The metrics work on the flat Surface views; the OpenMesh meshes are freed
  // as soon as their view exists (peak memory), except the one a --map is
  // written on (MSDM's local values belong to REF's vertices, the others to TEST's).
  const bool map_on_ref = o.metric == "msdm";
  Mesh ref_mesh, test_mesh;
  std::size_t ear_cut = 0;  // polygons of either file whose triangles depend on the positions
  auto load_view = [&](const std::string& path, Mesh& keep, bool keep_it) {
    LoadReport report;
    Mesh m = load_input(path, &report);
    ear_cut += report.ear_cut_polygons;
    Surface s = Surface::from_mesh(m);
    if (keep_it) keep = std::move(m);
    return s;
  };
  using clock = std::chrono::steady_clock;
  const auto loading = clock::now();
  const Surface ref = load_view(o.reference, ref_mesh, !o.map.empty() && map_on_ref);
  const Surface test = load_view(o.test, test_mesh, !o.map.empty() && !map_on_ref);
  // Reading, checking and repairing both files and making the views the
  // metrics read (not in `seconds`, the metric's time).
  const double load_seconds = std::chrono::duration<double>(clock::now() - loading).count();
  const bool same = same_connectivity(ref, test);
  if (const std::string why = frame_mismatch(ref.bbox, test.bbox); !why.empty())
    note(o.test + ": " + why);

  const auto t0 = clock::now();
  nlohmann::ordered_json values = nlohmann::ordered_json::object();
  nlohmann::ordered_json skipped = nlohmann::ordered_json::object();
  std::vector<std::string> lines;
  double value = 0.0;
  const std::vector<double>* local = nullptr;
  const Mesh* local_mesh = nullptr;
  std::unique_ptr<Msdm2Result> m2;
  std::unique_ptr<MsdmResult> m1;

  if (o.metric == "msdm2" || all) {
    Msdm2Options opt;
    opt.scales = o.scales;
    opt.interpolation = o.interpolation == "barycentric" ? Interpolation::barycentric : Interpolation::reference;
    opt.threads = o.threads;
    m2 = std::make_unique<Msdm2Result>(msdm2(ref, test, o.symmetric, opt));
    values["msdm2"] = m2->value;
    lines.push_back(fmt::format("MSDM2            {:.17g}  ({} scale{}, {}, {} interpolation)", m2->value, o.scales,
                                o.scales > 1 ? "s" : "", o.symmetric ? "symmetric" : "test -> reference",
                                o.interpolation));
    if (o.symmetric)
      lines.push_back(fmt::format("  test -> ref    {:.17g}\n  ref -> test    {:.17g}", m2->forward.value,
                                  m2->backward.value));
    local = &m2->forward.local;
    local_mesh = &test_mesh;
    if (!all) value = m2->value;
  }
  if (o.metric == "msdm" || all) {
    if (!same && !o.project) {
      const long turned = ref.vertex_count() == test.vertex_count() ? turned_faces(ref, test) : -1;
      const std::string counts =
          ref.vertex_count() != test.vertex_count()
              ? std::to_string(ref.vertex_count()) + " and " + std::to_string(test.vertex_count()) + " vertices"
              : std::to_string(ref.vertex_count()) + " vertices each, different faces" +
                    (turned > 0 ? "; " + std::to_string(turned) +
                                      (turned == 1 ? " is the same triangle" : " are the same triangles") +
                                      " written from another corner or facing the other way"
                                : std::string()) +
                    (ear_cut ? "; " + std::to_string(ear_cut) +
                                   (ear_cut == 1 ? " concave polygon was cut at its ears"
                                                 : " concave polygons were cut at their ears") +
                                   ", which follows the positions"
                             : std::string());
      const std::string why =
          "different connectivity (" + counts + "): MSDM needs the same connectivity; use MSDM2, or --project";
      if (!all) throw Error("MSDM: " + why);
      skipped["msdm"] = why;
    } else {
      MsdmOptions opt;
      opt.weights = weights;
      opt.project = o.project;
      opt.gaussian = o.gaussian;
      opt.threads = o.threads;
      m1 = std::make_unique<MsdmResult>(msdm(ref, test, opt));
      values["msdm"] = m1->value;
      lines.push_back(fmt::format("MSDM             {:.17g}  (weights {}, {}, {}{})", m1->value, weights.alpha,
                                  weights.beta, weights.gamma, o.project ? ", projection mode" : ""));
      lines.push_back(fmt::format("  predicted MOS  {:.6g}  (seed eq. 17, watermarking fit)", psychometric(m1->value)));
      if (!all) {
        value = m1->value;
        local = &m1->local;
        local_mesh = &ref_mesh;
      }
    }
  }
  if (o.metric == "hausdorff" || all) {
    SamplingOptions so;
    so.threads = o.threads;
    const HausdorffResult h = hausdorff(ref, test, so);
    const DistanceStats& d = o.symmetric ? h.symmetric : h.forward;
    values["hausdorff_max"] = d.max;
    values["hausdorff_mean"] = d.mean;
    values["hausdorff_rms"] = d.rms;
    lines.push_back(fmt::format("Hausdorff max    {:.6g}  mean {:.6g}  rms {:.6g}  (of the reference's bbox "
                                "diagonal, {}, {} samples)",
                                d.max, d.mean, d.rms, o.symmetric ? "symmetric" : "test -> reference",
                                h.forward.samples + (o.symmetric ? h.backward.samples : 0)));
    if (!all) value = d.max;
  }
  if (o.metric == "gld" || all) {
    if (!same) {
      const std::string why = "different connectivity: GLD needs the same connectivity";
      if (!all) throw Error("GLD: " + why);
      skipped["gld"] = why;
    } else {
      const double g = gld(ref, test);
      const double r = vertex_rms(ref, test);
      values["gld"] = g;
      values["vertex_rms"] = r;
      lines.push_back(fmt::format("GLD              {:.6g}  (Karni-Gotsman)\nvertex RMS       {:.6g}  (of the bbox "
                                  "diagonal)",
                                  g, r));
      if (!all) value = g;
    }
  }
  const double seconds = std::chrono::duration<double>(clock::now() - t0).count();
  if (all) value = values.contains("msdm2") ? double(values["msdm2"]) : 0.0;

  if (local && !o.local.empty()) save_values(o.local, *local);
  if (local && !o.map.empty()) {
    const auto [lo, hi] = parse_range(o.map_range, *local);
    save_quality_ply(o.map, *local_mesh, *local, lo, hi);
  }

  if (o.json) {
    nlohmann::ordered_json j;
    j["reference"] = o.reference;
    j["test"] = o.test;
    j["metric"] = o.metric;
    j["value"] = value;
    j["vertices"] = {{"reference", ref.vertex_count()}, {"test", test.vertex_count()}};
    j["seconds"] = seconds;
    j["load_seconds"] = load_seconds;
    if (all) {
      j["values"] = values;
      j["skipped"] = skipped;
    }
    if (m2 && o.symmetric) j["directions"] = {{"test_to_reference", m2->forward.value}, {"reference_to_test", m2->backward.value}};
    if (m1) {
      j["moments"] = {{"L", m1->moment_L}, {"C", m1->moment_C}, {"S", m1->moment_S}};
      j["mos"] = psychometric(m1->value);  // seed eq. 17, watermarking fit
    }
    if (m2) {
      j["samples"] = m2->forward.samples + m2->backward.samples;
      // MSDM2's steps, both directions added (a profile: `seconds` holds them and the rest).
      const Msdm2Phases &f = m2->forward.phases, &b = m2->backward.phases;
      j["msdm2_phases"] = {{"index", f.index + b.index},
                           {"projection", f.projection + b.projection},
                           {"curvature", f.curvature + b.curvature},
                           {"windows", f.windows + b.windows}};
    }
    j["peak_rss_bytes"] = peak_rss_bytes();
    std::cout << json_text(j) << "\n";
  } else {
    auto sizes = [](const Surface& s) {
      return fmt::format("{} vert{}, {} face{}", s.vertex_count(), s.vertex_count() == 1 ? "ex" : "ices",
                         s.face_count(), s.face_count() == 1 ? "" : "s");
    };
    std::cout << fmt::format("reference        {}  ({})\n", o.reference, sizes(ref));
    std::cout << fmt::format("test             {}  ({})\n", o.test, sizes(test));
    for (const auto& l : lines) std::cout << l << "\n";
    for (const auto& [name, why] : skipped.items()) std::cout << fmt::format("{:<16} skipped: {}\n", name, std::string(why));
    std::cout << fmt::format("time             {:.3f} s  (loading {:.3f} s)\n", seconds, load_seconds);
    if (local && !o.map.empty()) std::cout << "map              " << o.map << "\n";
    if (local && !o.local.empty()) std::cout << "local values     " << o.local << "\n";
  }
  return 0;
}

}  // namespace

std::function<int()> add_compare(CLI::App& app) {
  auto o = std::make_shared<CompareOptions>();
  CLI::App* c = app.add_subcommand("compare", "Measure how visible the change from REF to TEST is");
  c->add_option("REF", o->reference, "reference (original) mesh: OFF, PLY, OBJ or STL")->required();
  c->add_option("TEST", o->test, "test (processed) mesh")->required();
  c->add_option("--metric", o->metric, "msdm, msdm2 (default), hausdorff, gld or all")
      ->check(CLI::IsMember({"msdm", "msdm2", "hausdorff", "gld", "all"}));
  c->add_option("--scales", o->scales, "MSDM2 scales (default 3)")->check(CLI::Range(1, 64));
  c->add_flag("--symmetric", o->symmetric, "mean of both directions (MSDM2), max of both (Hausdorff)");
  c->add_option("--interpolation", o->interpolation, "MSDM2 curvature matching: reference (default) or barycentric")
      ->check(CLI::IsMember({"reference", "barycentric"}));
  c->add_option("--weights", o->weights, "MSDM weights ALPHA,BETA,GAMMA (default 0.4,0.4,0.2)");
  c->add_flag("--project", o->project, "MSDM on meshes of different connectivity (windows at closest points)");
  c->add_flag("--gaussian", o->gaussian, "MSDM: Gaussian-weighted windows, as the reference implementation");
  c->add_option("--map", o->map, "write the local values as a vertex-coloured PLY (quality property too)");
  c->add_option("--map-range", o->map_range, "colour scale LO,HI of --map (default 0,max)");
  c->add_option("--local", o->local, "write the local values, one per line in vertex order");
  add_threads_json(*c, o->threads, o->json);
  add_weld(*c);
  return [o] { return run_compare(*o); };
}

}  // namespace msdm::tool
