#include "calibration/features.h"

#include "calibration/atomic_write.h"
#include "metric/baselines.h"
#include "metric/mesh_io.h"
#include "metric/msdm.h"
#include "metric/msdm2.h"
#include "metric/parallel.h"
#include "metric/surface.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <mutex>

namespace msdm {

const std::vector<std::string>& feature_names() {
  static const std::vector<std::string> names = {"msdm", "msdm2", "hausdorff", "hausdorff_mean", "hausdorff_rms", "rms"};
  return names;
}

double feature_value(const PairFeatures& f, const std::string& name) {
  if (name == "msdm") {
    if (!f.has_msdm) throw Error("MSDM is not available for this pair");
    return f.msdm;
  }
  if (name == "msdm2") return f.msdm2;
  if (name == "hausdorff") return f.hausdorff;
  if (name == "hausdorff_mean") return f.hausdorff_mean;
  if (name == "hausdorff_rms") return f.hausdorff_rms;
  if (name == "rms") {
    if (!f.has_rms) throw Error("vertex RMS needs meshes with the same vertex count");
    return f.rms;
  }
  throw Error("unknown metric '" + name + "' (msdm, msdm2, hausdorff, hausdorff_mean, hausdorff_rms, rms)");
}

std::string content_hash(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open");
  std::uint64_t h = 0xcbf29ce484222325ull;  // FNV-1a 64
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    const std::streamsize n = in.gcount();
    for (std::streamsize i = 0; i < n; ++i) {
      h ^= static_cast<unsigned char>(buf[i]);
      h *= 0x100000001b3ull;
    }
  }
  if (in.bad()) throw Error(path + ": cannot read");
  char out[17];
  std::snprintf(out, sizeof out, "%016llx", static_cast<unsigned long long>(h));
  return out;
}

std::string feature_parameters(const LoadOptions& load) {
  return std::string("v2;msdm:curvature=0.005,window=0.015,plain;msdm2:scales=3,reference,forward;"
                     "hausdorff:forward,10/face,seed=1;rms:vertex") +
         (load.weld ? ";load:weld" : "");
}

namespace {

nlohmann::json to_json(const PairFeatures& f) {
  return {{"has_msdm", f.has_msdm}, {"msdm_projected", f.msdm_projected}, {"msdm", f.msdm},
          {"moment_L", f.moment_L}, {"moment_C", f.moment_C},             {"moment_S", f.moment_S},
          {"msdm2", f.msdm2},       {"hausdorff", f.hausdorff},           {"hausdorff_mean", f.hausdorff_mean},
          {"hausdorff_rms", f.hausdorff_rms}, {"has_rms", f.has_rms},     {"rms", f.rms}};
}

bool from_json(const nlohmann::json& j, PairFeatures& f) {
  try {
    f.has_msdm = j.at("has_msdm").get<bool>();
    f.msdm_projected = j.at("msdm_projected").get<bool>();
    f.msdm = j.at("msdm").get<double>();
    f.moment_L = j.at("moment_L").get<double>();
    f.moment_C = j.at("moment_C").get<double>();
    f.moment_S = j.at("moment_S").get<double>();
    f.msdm2 = j.at("msdm2").get<double>();
    f.hausdorff = j.at("hausdorff").get<double>();
    f.hausdorff_mean = j.at("hausdorff_mean").get<double>();
    f.hausdorff_rms = j.at("hausdorff_rms").get<double>();
    f.has_rms = j.at("has_rms").get<bool>();
    f.rms = j.at("rms").get<double>();
    return true;
  } catch (const nlohmann::json::exception&) {
    return false;  // an entry of another layout: recompute it
  }
}

PairFeatures compute_pair(const Surface& ref, const Surface& test) {
  PairFeatures f;
  MsdmOptions mo;
  mo.threads = 1;
  mo.project = !same_connectivity(ref, test);
  f.msdm_projected = mo.project;
  const MsdmResult m = msdm(ref, test, mo);
  f.has_msdm = true;
  f.msdm = m.value;
  f.moment_L = m.moment_L;
  f.moment_C = m.moment_C;
  f.moment_S = m.moment_S;
  Msdm2Options o2;
  o2.threads = 1;
  f.msdm2 = msdm2(ref, test, false, o2).value;
  SamplingOptions so;
  so.threads = 1;
  const HausdorffResult h = hausdorff(ref, test, so);
  f.hausdorff = h.forward.max;
  f.hausdorff_mean = h.forward.mean;
  f.hausdorff_rms = h.forward.rms;
  if (ref.vertex_count() == test.vertex_count()) {
    f.has_rms = true;
    f.rms = vertex_rms(ref, test);
  }
  return f;
}

}  // namespace

std::vector<PairFeatures> compute_features(const ScoreFile& scores, const std::string& cache_path, int threads,
                                           const std::function<void(std::size_t, std::size_t)>& progress,
                                           std::size_t* computed, std::vector<std::string>* notes,
                                           const LoadOptions& load) {
  const std::size_t n = scores.rows.size();
  const std::string params = feature_parameters(load);
  std::vector<std::string> keys(n);
  std::map<std::string, std::string> hashes;  // path -> content hash (each file read once)
  for (std::size_t i = 0; i < n; ++i) {
    const ScoreRow& r = scores.rows[i];
    for (const std::string* p : {&r.reference_path, &r.test_path})
      if (!hashes.count(*p)) {
        try {
          hashes[*p] = content_hash(*p);
        } catch (const Error& e) {
          throw Error(scores.path + ":" + std::to_string(r.line) + ": " + e.what());
        }
      }
    keys[i] = hashes[r.reference_path] + "-" + hashes[r.test_path];
  }

  nlohmann::json cache = nlohmann::json::object();
  if (!cache_path.empty() && std::filesystem::exists(cache_path)) {
    try {
      nlohmann::json j = nlohmann::json::parse(read_text(cache_path));
      if (j.is_object() && j.value("parameters", "") == params && j.contains("pairs") && j["pairs"].is_object())
        cache = j["pairs"];
    } catch (const std::exception&) {
      cache = nlohmann::json::object();  // unreadable cache: start afresh (it is only a cache)
    }
  }

  std::vector<PairFeatures> out(n);
  std::vector<char> have(n, 0);
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < n; ++i) {
    if (cache.contains(keys[i]) && from_json(cache[keys[i]], out[i])) have[i] = 1;
    else todo.push_back(i);
  }
  // Pairs sharing a key are computed once.
  std::map<std::string, std::size_t> first;
  std::vector<std::size_t> unique;
  for (std::size_t i : todo)
    if (first.emplace(keys[i], i).second) unique.push_back(i);

  std::size_t done = n - todo.size();
  if (progress) progress(done, n);
  std::vector<std::string> errors(unique.size()), frames(unique.size());
  // What loading said about each file, by the first pair that read it.
  std::vector<std::vector<std::pair<std::string, std::string>>> loaded(unique.size());
  std::mutex mutex;
  const long m = static_cast<long>(unique.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(resolve_threads(threads))
  for (long u = 0; u < m; ++u) {
    const std::size_t i = unique[u];
    const ScoreRow& r = scores.rows[i];
    try {
      Surface ref, test;
      {
        std::lock_guard<std::mutex> lock(mutex);  // mesh loading stays serial (IO-bound, keeps memory bounded)
        for (const std::string* path : {&r.reference_path, &r.test_path}) {
          LoadReport report;
          Surface s = Surface::from_mesh(load_mesh(*path, &report, load));
          for (const std::string& line : report.notes()) loaded[u].push_back({*path, line});
          (path == &r.reference_path ? ref : test) = std::move(s);
        }
      }
      if (const std::string why = frame_mismatch(ref.bbox, test.bbox); !why.empty())
        frames[u] = scores.path + ":" + std::to_string(r.line) + ": " + r.test_path + ": " + why;
      out[i] = compute_pair(ref, test);
    } catch (const std::exception& e) {
      errors[u] = scores.path + ":" + std::to_string(r.line) + ": " + e.what();
    }
    std::lock_guard<std::mutex> lock(mutex);
    done += 1;
    if (progress) progress(done, n);
  }
  for (const auto& e : errors)
    if (!e.empty()) throw Error(e);
  if (notes) {
    std::set<std::pair<std::string, std::string>> noted;  // each file's load notes once
    for (std::size_t u = 0; u < unique.size(); ++u) {
      const ScoreRow& r = scores.rows[unique[u]];
      for (const auto& note : loaded[u])
        if (noted.insert(note).second)
          notes->push_back(scores.path + ":" + std::to_string(r.line) + ": " + note.first + ": " + note.second);
      if (!frames[u].empty()) notes->push_back(std::move(frames[u]));
    }
  }
  for (std::size_t i : todo) out[i] = out[first[keys[i]]];
  if (done != n && progress) progress(n, n);
  if (computed) *computed = unique.size();

  if (!cache_path.empty() && !unique.empty()) {
    for (std::size_t i : unique) cache[keys[i]] = to_json(out[i]);
    nlohmann::json j = {{"format", "msdm-feature-cache"}, {"parameters", params}, {"pairs", cache}};
    write_text_atomic(cache_path, j.dump(1) + "\n");
  }
  return out;
}

}  // namespace msdm
