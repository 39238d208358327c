// The incremental metric engine (DESIGN.md, "The one idea"): MSDM2 of a
// working mesh D, edited in place with OpenMesh, against a fixed reference R,
// kept up to date after every edit at the cost of the edit. Built on
// Msdm2Tracker, the same code a full evaluation runs.
#pragma once

#include "metric/mesh.h"
#include "metric/msdm.h"
#include "metric/msdm2.h"
#include "metric/msdm2_reverse.h"
#include "metric/msdm2_tracker.h"
#include "metric/msdm_tracker.h"
#include "metric/surface.h"

#include <array>
#include <cstddef>
#include <memory>
#include <utility>
#include <vector>

namespace msdm {

/// The metric an engine follows.
enum class EngineMetric {
  msdm2,  ///< MSDM2 (2011), any connectivity, in the directions of Msdm2Sides
  msdm,   ///< MSDM (2006) in projection mode: windows per reference vertex, centred on D at its closest point
};

/// Which directions of MSDM2 the engine follows (SPEC steps 3 and 4).
enum class Msdm2Sides {
  forward,    ///< D -> R: windows on the working mesh D (SPEC's direction, `msdm compare`'s default)
  backward,   ///< R -> D: windows on the reference, projected on the changing D
  symmetric,  ///< both; the value is their mean (`msdm compare --symmetric`)
};

/// The score of a state. `value` is the engine's value (MSDM2: forward,
/// backward or their mean; MSDM). For MSDM2, `pooled_sum` and `counted` are
/// the pooled sum of local^3 and the number of vertices it is pooled over of
/// the forward direction (value = cbrt(pooled_sum / counted)), or of the
/// backward one when the engine follows only that; `forward` and `backward`
/// are the two directions' values (NaN for a direction not followed). For
/// MSDM, pooled_sum is value^3 times counted, the windows (eq. 15), and the
/// two directions are NaN.
struct Msdm2Score {
  double value = 0.0;
  double pooled_sum = 0.0;
  std::size_t counted = 0;
  double forward = 0.0, backward = 0.0;
};

class Msdm2Engine {
 public:
  /// MSDM2 of `working` against `reference` in the directions `sides`
  /// (forward: iterating the vertices of `working`, SPEC direction D -> R).
  /// `working` must outlive the engine and be edited only through it (or with
  /// moved() / before_collapse() + after_collapse() around the edit).
  /// Throws msdm::Error as msdm2_direction().
  Msdm2Engine(const Mesh& reference, Mesh& working, const Msdm2Options& options = {},
              Msdm2Sides sides = Msdm2Sides::forward);
  /// MSDM of `working` against `reference` in projection mode (whatever
  /// options.project says), through the same edits. Throws msdm::Error as
  /// msdm().
  Msdm2Engine(const Mesh& reference, Mesh& working, const MsdmOptions& options);
  ~Msdm2Engine();

  Msdm2Score score() const;
  double value() const;
  EngineMetric metric() const { return msdm_ ? EngineMetric::msdm : EngineMetric::msdm2; }
  Msdm2Sides sides() const { return sides_; }
  /// The MSDM state (moments, local values per reference vertex). Throws
  /// Error when the engine follows MSDM2.
  const MsdmResult& msdm_result() const;
  /// Forward direction, per vertex of the working mesh (OpenMesh index): mean
  /// of the per-scale scores; 0 for deleted and isolated vertices. Throws
  /// Error when the engine does not follow the forward direction.
  const std::vector<double>& local() const;
  /// Backward direction, per vertex of the reference. Throws Error when the
  /// engine does not follow it.
  const std::vector<double>& backward_local() const;
  /// Window samples of the current state, both followed directions.
  std::size_t samples() const;
  /// Windows the last update walked (recomputed), both followed directions:
  /// what an edit cost; every window after construction.
  std::size_t walked() const;
  /// The working mesh as the metric sees it. Its `triangles` are indexed by
  /// OpenMesh face index, deleted faces included (see face_alive()).
  const Surface& working_surface() const { return d_; }
  const std::vector<char>& face_alive() const { return alive_; }

  /// Updates after the caller changed the positions of `vertices` in the
  /// working mesh.
  void moved(const std::vector<int>& vertices);

  /// moved() as a trial, to be ended by keep_moved() (the new state stays)
  /// or by undo_moved() once the caller has put the vertices back where they
  /// were: the state before, restored from the trackers' records instead of
  /// recomputed by another moved() (the same state, bit for bit, at a
  /// fraction of the cost). Nothing else may change the engine in between.
  void try_moved(const std::vector<int>& vertices);
  void keep_moved();
  void undo_moved();

  /// Collapses halfedge h (its from-vertex into its to-vertex, which keeps its
  /// position) in the working mesh and updates. Requires
  /// working.is_collapse_ok(h); throws msdm::Error otherwise.
  void collapse(Mesh::HalfedgeHandle h);

  /// The two halves of collapse() for code that performs the collapse itself
  /// (OpenMesh's Decimater): before_collapse(h), then mesh.collapse(h), then
  /// after_collapse(). Repeated calls for the same collapse are ignored.
  void before_collapse(Mesh::HalfedgeHandle h);
  void after_collapse();

  /// The score collapse(h) would give, at incremental cost; nothing changes.
  Msdm2Score score_after_collapse(Mesh::HalfedgeHandle h);

  /// score_after_collapse(h) as a trial, to be ended by keep_collapse(),
  /// which makes the collapse in the working mesh and keeps the state the
  /// what-if computed (the state collapse(h) gives, bit for bit, without
  /// computing it a second time), or by undo_collapse() (the state before,
  /// as score_after_collapse leaves it). Nothing else may change the engine
  /// or the working mesh in between.
  Msdm2Score try_collapse(Mesh::HalfedgeHandle h);
  void keep_collapse();
  void undo_collapse();

 private:
  void replace_ring(int v, const std::vector<int>& targets, const std::vector<double>& betas);
  /// v's ring and betas read again from the working mesh.
  void refresh_ring(int v);
  void compact_rings();
  void update(const SurfaceEdit& edit);
  /// moved()'s work; the rings it rewrote in moved_rings_.
  void apply_moved(const std::vector<int>& vertices);
  void begin_trials();
  /// Throws when a trial (a move or a collapse) is open: `what` may not run.
  void refuse_during_trials(const char* what) const;
  bool needs_faces() const { return backward_ || msdm_; }
  Mesh& mesh_;
  Msdm2Sides sides_;
  Surface r_;
  Surface d_;
  std::vector<char> alive_;  // per face of d_.triangles
  std::unique_ptr<Msdm2Tracker> tracker_;           // forward
  std::unique_ptr<Msdm2ReverseTracker> backward_;   // backward
  std::unique_ptr<MsdmTracker> msdm_;               // MSDM instead of MSDM2
  // Collapse in progress (before_collapse .. after_collapse).
  int v0_ = -1, v1_ = -1;
  std::vector<int> affected_, old_ring_, faces_;
  bool box_may_shrink_ = false;
  std::vector<int> targets_;
  std::vector<double> betas_;
  std::vector<std::pair<int, int>> saved_ranges_;          // what-if: the rings it overwrites
  std::vector<std::array<int, 3>> saved_triangles_;        // what-if: the triangles it rewrites
  std::vector<int> moved_rings_;  // the rings the last move rewrote
  // try_moved(): the moved vertices' old positions, the box before, and
  // whether a trial is open.
  std::vector<std::pair<int, Vec3>> trial_points_;
  BoundingBox trial_box_;
  bool trial_open_ = false;
  // try_collapse(): the halfedge, the pool's size and the box before, and
  // whether that trial is open.
  Mesh::HalfedgeHandle trial_collapse_;
  std::size_t trial_pool_ = 0;
  BoundingBox trial_collapse_box_;
  bool collapse_open_ = false;
  // keep_collapse(): the trial's rings, copied out of the pool's tail.
  std::vector<int> kept_targets_;
  std::vector<double> kept_betas_;
  std::vector<std::pair<int, int>> kept_spans_;
  std::size_t compacted_size_ = 0;  // live halfedges at the last compaction check
  int threads_ = 1;                 // MSDM2: the options' threads (resolved)
};

}  // namespace msdm
