// MSDM (2006) in projection mode (SPEC "Projection mode": the window of the
// test mesh centred at its closest point to each reference vertex) between a
// fixed reference R and a degraded surface D that changes, kept up to date
// after every edit at the cost of the edit. Same formulas as msdm()
// (detail::msdm_terms, the same blocked pooling of eq. 15), so the value
// equals msdm(R, D, project) of the same state.
#pragma once

#include "metric/msdm.h"
#include "metric/msdm2_tracker.h"
#include "metric/surface.h"

#include <cstddef>
#include <memory>
#include <vector>

namespace msdm {

class MsdmTracker {
 public:
  /// MSDM of `degraded` (live triangles: alive[f] != 0; alive empty: all)
  /// against `reference`, windows per reference vertex, options.project
  /// implied. maxdim is the reference's, so the radii never change. The
  /// three arguments are kept by reference and read at every update. Throws
  /// Error as msdm().
  MsdmTracker(const Surface& reference, const Surface& degraded, const std::vector<char>& alive,
              const MsdmOptions& options);
  ~MsdmTracker();

  /// After an edit of D, as Msdm2ReverseTracker::update.
  void update(const SurfaceEdit& edit, const std::vector<int>& faces);
  void begin_trial();
  void rollback();
  void keep();  ///< ends the trial keeping its state

  double value() const { return res_.value; }
  /// Current moments, local values (per reference vertex), windows, samples.
  const MsdmResult& result() const { return res_; }
  /// Windows the last update recomputed; every counted one after a full
  /// evaluation.
  std::size_t walked() const { return walked_; }

 private:
  void full_evaluation();
  void pool();
  struct Impl;
  std::unique_ptr<Impl> impl_;
  MsdmResult res_;
  std::size_t walked_ = 0;
};

}  // namespace msdm
