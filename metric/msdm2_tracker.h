// One direction of MSDM2 (SPEC "MSDM2 (2011)") whose windows walk a surface D
// that may change, against a fixed reference R: the state the score depends
// on (projections, curvature fields, every window's score, pooled sums) and
// the update that recomputes only what an edit can reach (DESIGN.md, "The one
// idea"). A full evaluation is the same update with every vertex dirty;
// msdm2_direction() is exactly that.
#pragma once

#include "metric/closest_point.h"
#include "metric/msdm2.h"
#include "metric/surface.h"

#include <cstddef>
#include <memory>
#include <vector>

namespace msdm {

/// What changed in D since the last update. D's arrays (points, rings) already
/// hold the new state; the tracker still holds the old one for what it
/// derived.
struct SurfaceEdit {
  std::vector<int> moved;            ///< vertices whose position changed
  std::vector<Vec3> old_positions;   ///< their previous positions, in the same order
  std::vector<int> rewired;          ///< vertices whose ring (targets or betas) changed, `removed` included
  std::vector<int> old_neighbours;   ///< the previous ring targets of `rewired` (any order, repeats allowed)
  std::vector<int> removed;          ///< vertices that left the surface (now isolated; their point is kept)
};

/// What either MSDM2 tracker (Msdm2Tracker, Msdm2ReverseTracker) exposes of
/// the direction it follows: the value, the pooled sum it comes from, the
/// local values and the window samples of the current state.
class Msdm2DirectionState {
 public:
  double value() const { return value_; }                  ///< (mean of local^3)^(1/3)
  double pooled_sum() const { return pooled_sum_; }        ///< sum of local^3 over the counted vertices
  std::size_t counted() const { return counted_; }         ///< non-isolated vertices of the walked surface
  const std::vector<double>& local() const { return local_; }  ///< per vertex of the walked surface
  std::size_t samples() const { return samples_; }         ///< window samples of the current state, all scales
  /// Windows (centres, all their scales in one walk) the last update walked;
  /// every non-isolated vertex after a full evaluation.
  std::size_t walked() const { return walked_; }

  /// The result in the shape of msdm2_direction().
  Msdm2Direction result() const {
    Msdm2Direction out;
    out.value = value_;
    out.local = local_;
    out.samples = samples_;
    out.phases = phases_;
    return out;
  }
  /// The steps' seconds of the last full evaluation (Msdm2Tracker; zero for
  /// the reverse tracker).
  const Msdm2Phases& phases() const { return phases_; }

 protected:
  Msdm2Phases phases_;
  double value_ = 0.0, pooled_sum_ = 0.0;
  std::size_t counted_ = 0, samples_ = 0, walked_ = 0;
  std::vector<double> local_;
};

class Msdm2Tracker : public Msdm2DirectionState {
 public:
  /// `reference` must outlive the tracker; `degraded` is read at every update
  /// (the caller edits it and describes the edit). With `incremental` off, the
  /// tracker evaluates once with the smallest memory and update() is refused.
  Msdm2Tracker(const Surface& reference, const Surface& degraded, const Msdm2Options& options, bool incremental);
  ~Msdm2Tracker();

  /// Brings every derived quantity up to date with D after `edit`. When D's
  /// bounding box changed (the radii are fractions of maxdim) everything is
  /// recomputed.
  void update(const SurfaceEdit& edit);

  /// While a trial is open, update() records what it overwrites, and
  /// rollback() restores the state of begin_trial() (a what-if evaluation).
  /// The caller restores D itself (points, rings, bbox) before rollback().
  void begin_trial();
  void rollback();
  /// Ends the trial keeping its state (what update() made of it).
  void keep();

  double maxdim() const { return maxdim_; }

 private:
  void full_evaluation();
  struct Impl;
  std::unique_ptr<Impl> impl_;
  double maxdim_ = 0.0;
};

}  // namespace msdm
