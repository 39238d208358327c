// Per-pair features of a score file, computed once and cached: MSDM's three
// pooled moments and value, MSDM2, Hausdorff distances and vertex RMS.
#pragma once

#include "calibration/scores.h"
#include "metric/mesh_io.h"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace msdm {

struct PairFeatures {
  bool has_msdm = false;        ///< false when MSDM could not run (see msdm_note)
  bool msdm_projected = false;  ///< different connectivity: MSDM in projection mode
  double msdm = 0.0;            ///< with the seed's weights
  double moment_L = 0.0, moment_C = 0.0, moment_S = 0.0;  ///< pooled mean(L^3), mean(C^3), mean(S^3)
  double msdm2 = 0.0;           ///< 3 scales, test -> reference, reference interpolation
  double hausdorff = 0.0, hausdorff_mean = 0.0, hausdorff_rms = 0.0;  ///< test -> reference, of the bbox diagonal
  bool has_rms = false;         ///< same vertex count
  double rms = 0.0;             ///< vertex RMS, of the bbox diagonal
};

/// Names accepted by feature_value: msdm, msdm2, hausdorff, hausdorff_mean,
/// hausdorff_rms, rms.
const std::vector<std::string>& feature_names();

/// The feature called `name` of one pair; throws msdm::Error when the name is
/// unknown or the pair lacks that feature (MSDM or RMS of meshes that do not
/// correspond).
double feature_value(const PairFeatures& f, const std::string& name);

/// 64-bit FNV-1a of a file's bytes, as 16 hex digits. Throws msdm::Error
/// naming the file when it cannot be read.
std::string content_hash(const std::string& path);

/// The parameters the features depend on, as one string (part of the cache
/// key): the metrics' and the loader's (v2: faces turned to one orientation,
/// byte-order marks skipped; "weld" with LoadOptions::weld).
std::string feature_parameters(const LoadOptions& load = {});

/// Features of every row of `scores`, in row order, parallel over pairs
/// (each pair's metrics single-threaded, so results do not depend on the
/// thread count). Pairs whose key (content hashes of both files + the
/// parameters) is in the JSON cache file `cache_path` are read from it; the
/// others are computed and the cache is rewritten atomically (cache_path ""
/// disables caching). `progress(done, total)` is called after each pair, from
/// one thread at a time. `*computed` (optional) receives the number of pairs
/// computed rather than read. `*notes` (optional) receives, per pair
/// computed whose test mesh is not in the reference's frame and units
/// (frame_mismatch), a line naming the score file's line and the mesh, and
/// per mesh file read, its LoadReport::notes (once per file, naming the line
/// of its first row), in row order. Meshes are read with `load`. Throws
/// msdm::Error naming the score file's line when a mesh cannot be read.
std::vector<PairFeatures> compute_features(const ScoreFile& scores, const std::string& cache_path, int threads = 0,
                                           const std::function<void(std::size_t, std::size_t)>& progress = {},
                                           std::size_t* computed = nullptr, std::vector<std::string>* notes = nullptr,
                                           const LoadOptions& load = {});

}  // namespace msdm
