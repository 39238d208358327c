// Perceptually bounded decimation (issue 3, "Control loop"): halfedge
// collapses ordered by their MSDM2 cost (or by quadric error), each one
// checked against the budget by the incremental engine before it is made, so
// that the score never leaves the budget; the final score is re-measured from
// scratch.
#pragma once

#include "metric/engine.h"
#include "metric/mesh.h"
#include "metric/msdm.h"
#include "metric/msdm2.h"

#include <cstddef>
#include <functional>
#include <optional>

namespace msdm {

enum class CollapseOrder {
  /// Each vertex's candidate is its collapse of least quadric error; candidates
  /// are taken by the change of the pooled MSDM2 sum they make (exact what-if).
  perceptual,
  quadric,  ///< Garland-Heckbert quadric error first; a budget is still checked exactly
};

/// The geometry cap's factor when none is given: with it the perceptual order
/// to a count has the lowest symmetric MSDM2 of the decimators compared and a
/// Hausdorff RMS within 1.5x of the best on every mesh measured (README).
constexpr double kDefaultGeometryCap = 0.7;

struct SimplifyOptions {
  CollapseOrder order = CollapseOrder::perceptual;
  /// The metric of the budget, of the perceptual order and of the reported
  /// value: MSDM2 (default), or MSDM in projection mode (windows per input
  /// vertex, centred on the simplified mesh at its closest point; SPEC).
  EngineMetric metric = EngineMetric::msdm2;
  /// Largest MSDM2 allowed (direction simplified -> input, SPEC; the mean of
  /// both directions with `symmetric`); <= 0: no budget. Needs metric msdm2.
  double max_msdm2 = 0.0;
  /// Largest MSDM allowed; <= 0: no budget. Needs metric msdm.
  double max_msdm = 0.0;
  MsdmOptions msdm;  ///< MSDM's options (projection mode is implied)
  /// The budget, the perceptual order and the reported value are of the
  /// symmetric MSDM2 (SPEC step 4) instead of the one direction (MSDM2 only).
  bool symmetric = false;
  /// Stop at this many vertices (0: as few as the budget allows).
  std::size_t target_vertices = 0;
  Msdm2Options msdm2;  ///< MSDM2's options
  /// Geometric cap of the perceptual order to a target count. With a factor
  /// F > 0, plain quadric-order decimation to target_vertices is run first,
  /// and the perceptual order then only takes collapses whose quadric error
  /// (Garland-Heckbert: the accumulated area-weighted plane quadrics, at the
  /// kept vertex) is at most F times the largest one that run made. When no
  /// collapse is left under the cap before the target, the cap is doubled
  /// (or raised to the least error waiting, if larger). A trade-off: the
  /// collapses are still ranked by the perceptual cost, among the
  /// geometrically mild ones, which keeps the surface closer to the input
  /// (Hausdorff distance) for a somewhat higher score. Unset (the default):
  /// kDefaultGeometryCap with a target count and the perceptual order, none
  /// otherwise; 0: none; F > 0 needs target_vertices and the perceptual
  /// order (see geometry_cap_factor()).
  std::optional<double> geometry_cap;
  /// Sweeps of vertex relaxation after the collapses (0: none). A sweep
  /// visits the live vertices in index order and tries each one that is not
  /// on a boundary or on the bounding box's faces at the minimum of its
  /// quadric (the area-weighted plane quadrics of every input face collapsed
  /// into it: Garland-Heckbert's optimal placement, along the quadric's
  /// well-conditioned directions only), and keeps it there when the step is
  /// at most its longest edge, no face around it turns by 60 degrees or more,
  /// and the tracked score does not rise (else it goes back: the engine's
  /// trial undone, Msdm2Engine::try_moved / undo_moved). The collapses
  /// keep a vertex where it was (halfedge collapses); relaxation moves the
  /// survivors toward the input's surface. The score never rises, so a
  /// budget stays met; with a budget, the collapses the lower score admits
  /// are then made and the result relaxed again, until a round removes
  /// fewer than 1 in 200 of the vertices left. Sweeps stop early when one
  /// moves nothing. Needs an engine: the perceptual order, or a budget
  /// (quadric order to a count follows no metric and is not relaxed).
  int relax_sweeps = 2;
  /// Called now and then during relaxation with (vertices visited, vertices
  /// to visit over all sweeps), last with the total.
  std::function<void(std::size_t, std::size_t)> relax_progress;
  /// Number the result's vertices in the order they first appear in its
  /// faces (isolated ones last), as an STL file of it reads back, instead of
  /// keeping the input's order: the re-measured value is then that of the
  /// written STL, to the last bit.
  bool number_by_faces = false;
  /// Called now and then with (vertices left, current score); the score is
  /// -1 where no engine follows the mesh (quadric order without a budget:
  /// the score is measured at the end only).
  std::function<void(std::size_t, double)> progress;
  /// Called now and then with the vertices left during the geometry cap's
  /// first pass (plain quadric-order decimation to the target, which sets
  /// the cap's unit; 5 s on the 112k dragon).
  std::function<void(std::size_t)> cap_progress;
  /// Called while the candidate collapses are first ranked, with (vertices
  /// ranked, vertices to rank): first with 0, last with the total, and about
  /// every quarter second between. In perceptual order each vertex's
  /// candidate costs a what-if of the engine: on a mesh of 100k vertices this
  /// phase takes minutes before the first collapse.
  std::function<void(std::size_t, std::size_t)> ranking_progress;
};

struct SimplifyResult {
  std::size_t vertices_in = 0, vertices_out = 0;
  std::size_t faces_in = 0, faces_out = 0;
  std::size_t collapses = 0;
  std::size_t refused_by_budget = 0;  ///< candidates popped and refused because they would exceed the budget (over all rounds)
  double tracked_value = 0.0;         ///< the engine's score at the end (-1 when no engine ran)
  double value = 0.0;                 ///< the metric of the result re-measured from scratch (symmetric with `symmetric`)
  /// Simplification runs made: 1, or more when the re-measured score of a run
  /// exceeded the budget (see simplify()).
  int runs = 1;
  /// With geometry_cap: the cap's starting and final values (quadric
  /// errors), and how many times it was raised. The largest quadric error
  /// of a collapse made is at most `final_cap`.
  double start_cap = 0.0, final_cap = 0.0;
  std::size_t cap_raises = 0;
  /// The largest quadric error of a collapse made (0 when none).
  double max_quadric_error = 0.0;
  /// Engines that followed the mesh: 2 where the perceptual order's what-ifs
  /// were shared out between two engines on two threads (a coarse mesh, whose
  /// what-ifs are too small to keep a thread team busy; one MSDM2 direction or
  /// MSDM, 2 threads or more), else 1; 0 when no engine ran. The same result
  /// either way.
  int engines = 0;
  /// Relaxation (SimplifyOptions::relax_sweeps): the relaxations made (1
  /// without a budget; with one, a round of collapses follows each that
  /// moved a vertex, see relax_sweeps), the sweeps over all of them, the
  /// vertices tried (one per vertex and sweep with a place to go) and those
  /// kept at their new place, and the tracked score before the first (the
  /// score after the last is tracked_value). All 0 when no relaxation ran.
  int relax_rounds = 0;
  int relax_sweeps = 0;
  std::size_t relax_tried = 0, relax_moved = 0;
  double relax_from = 0.0;
};

/// The geometry cap's factor simplify() applies: the one given, or
/// kDefaultGeometryCap when none is (with a target count and the perceptual
/// order; else 0); 0: no cap.
double geometry_cap_factor(const SimplifyOptions& options);

/// Simplifies `mesh` (which starts as a copy of `reference`, or any earlier
/// simplification of it) by halfedge collapses. Every collapse keeps the mesh
/// manifold (OpenMesh's is_collapse_ok and its Decimater's tetrahedron test),
/// flips no face normal (each changed face keeps a positive dot product with
/// its normal before), moves no boundary vertex and no vertex that spans the
/// bounding box (so maxdim, the metric's unit, stays that of the input). With a
/// budget, no collapse that would take the tracked score over it is made. Then
/// the kept vertices are relaxed (relax_sweeps; with a budget, in rounds with
/// the collapses the lowered score admits), which never raises the score. The
/// result is re-measured on the mesh rebuilt from its live elements; the
/// tracked and re-measured scores differ in rounding (MSDM2) and, for MSDM,
/// also where exact nearest-neighbour ties of eq. 11 fall to the halfedge
/// order, which the rebuild changes: a run whose re-measured score exceeds the
/// budget is repeated with the budget lowered by twice the excess, up to 4
/// runs; the caller checks `value` against the budget. Throws msdm::Error as
/// msdm2() or msdm(), when the options mix the metrics (a budget of the other
/// metric, `symmetric` with MSDM), and when geometry_cap is set without a
/// target count or with the quadric order. At the end the mesh is rebuilt from
/// its live vertices and faces, in their order.
SimplifyResult simplify(const Mesh& reference, Mesh& mesh, const SimplifyOptions& options);

}  // namespace msdm
