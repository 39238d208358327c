// The other direction of MSDM2 (SPEC step 4's R -> D): windows walk the fixed
// reference R, whose vertices are projected on a degraded surface D that
// changes (simplification, moved vertices). Same formulas as Msdm2Tracker
// (msdm2_windows, matched_curvature, vertex_curvatures; metric/window_scores.h); the bookkeeping is the
// mirror image: R's windows and curvature never change, D's curvature and
// the projections of R's vertices on D do.
#pragma once

#include "metric/msdm2.h"
#include "metric/msdm2_tracker.h"
#include "metric/surface.h"

#include <cstddef>
#include <memory>
#include <vector>

namespace msdm {

class Msdm2ReverseTracker : public Msdm2DirectionState {
 public:
  /// MSDM2 iterating the vertices of `reference` against `degraded`, whose
  /// live triangles are those f with alive[f] != 0 (alive empty: all). maxdim
  /// is the reference's (SPEC: the walked mesh's), so it never changes. All
  /// three arguments are kept by reference and read at every update. Throws
  /// Error as msdm2_direction.
  Msdm2ReverseTracker(const Surface& reference, const Surface& degraded, const std::vector<char>& alive,
                      const Msdm2Options& options);
  ~Msdm2ReverseTracker();

  /// Brings everything up to date after an edit of D: `edit` as for
  /// Msdm2Tracker (D's rings and points already changed), `faces` the
  /// triangles of D whose geometry changed or that died (alive[f] = 0 now).
  void update(const SurfaceEdit& edit, const std::vector<int>& faces);

  /// As Msdm2Tracker: update() inside a trial is undone by rollback(), which
  /// the caller calls after restoring D (points, rings, triangles, alive).
  void begin_trial();
  void rollback();
  void keep();  ///< ends the trial keeping its state

  // value(), pooled_sum(), counted(), local(), samples(), result(): of R's
  // vertices (Msdm2DirectionState).

 private:
  void full_evaluation();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace msdm
