// The windows of one MSDM2 direction (SPEC "MSDM2 (2011)", step 2), shared by
// the two trackers: the data every window reads (WindowField: W's points and
// the curvature pairs per scale), every window's score and sample count per
// scale, their recomputation after an edit, and the record of what changed
// during a trial. Msdm2Tracker (W = D) and Msdm2ReverseTracker (W = R) fill
// the data and say which windows an edit reaches; a full evaluation is every
// window marked (DESIGN.md).
#pragma once

#include "metric/msdm2.h"
#include "metric/surface.h"

#include <cstddef>
#include <cstdint>
#include <tuple>
#include <utility>
#include <vector>

namespace msdm {

class WindowScores {
 public:
  /// Sizes the data for W (`rings`, which must outlive this) and the window
  /// radii rw (increasing). With `keep_scores` off, only the combined local
  /// values of evaluate_all() are produced (one-shot, smallest memory), and
  /// windows cannot be recomputed one by one.
  void reset(const Surface& rings, const std::vector<double>& rw, bool keep_scores);

  int scales() const { return scales_; }
  /// The data, for filling in full (not recorded). The curvatures are sized
  /// on first use after reset(), so that a caller can free what it no longer
  /// needs before (peak memory).
  std::vector<WindowPoint>& points() { return point_; }
  std::vector<double>& curvatures();  ///< k[v * 2 scales + 2 s + side]
  const WindowPoint& point(int v) const { return point_[v]; }
  double curvature(int v, int s, int side) const { return k_[index(v, s, side)]; }

  /// Changes of the data (recorded while a trial is open). side 0: W's
  /// curvature, side 1: the matched curvature of the other mesh.
  void set_point(int v, const WindowPoint& p);
  void set_curvature(int v, int s, int side, double value);

  /// Every window, all scales; local[v] = mean of the scales (0 for isolated
  /// vertices, SPEC). Not recorded.
  void evaluate_all(int threads, std::vector<double>& local);

  /// Marks the window of v at scale s for recompute().
  void mark(int v, int s);
  /// Recomputes the marked windows (all marked scales of a vertex in one walk)
  /// and appends their vertices to `touched`.
  void recompute(int threads, std::vector<int>& touched);
  /// Mean of v's scale scores (SPEC step 3); 0 when v is isolated.
  double combine(int v) const;
  std::size_t samples() const { return samples_; }

  /// Trials: begin_trial() starts recording, rollback() restores the state
  /// of begin_trial(), and both end it when done. save_all() keeps a copy of
  /// the whole state (before a full recompute during a trial), which
  /// rollback() then restores.
  void begin_trial();
  void save_all();
  void rollback();
  /// Ends the trial keeping the state update() made.
  void keep();

 private:
  std::size_t index(int v, int s, int side) const { return std::size_t(v) * 2 * scales_ + 2 * s + side; }
  WindowField field() const;

  const Surface* rings_ = nullptr;
  int scales_ = 0;
  std::vector<double> rw_;
  bool keep_ = false;
  std::vector<WindowPoint> point_;
  std::vector<double> k_;
  std::vector<double> score_;            // [v * scales + s]
  std::vector<std::uint32_t> count_;     // samples of the window (v, s)
  std::vector<std::uint64_t> mask_;      // scales of v to recompute
  std::vector<int> marked_;
  std::vector<Msdm2Scratch> scratch_;    // one per thread
  std::size_t samples_ = 0;

  struct Journal {
    bool open = false;
    std::vector<std::pair<int, WindowPoint>> point;
    std::vector<std::pair<std::size_t, double>> k;
    std::vector<std::tuple<std::size_t, double, std::uint32_t>> score;
    std::size_t samples = 0;
    bool all = false;  // save_all(): the copies below hold the state
    std::vector<WindowPoint> point_all;
    std::vector<double> rw_all, k_all, score_all;
    std::vector<std::uint32_t> count_all;
    /// Restores the recorded old values into the given arrays (newest first).
    void undo(std::vector<WindowPoint>& points, std::vector<double>& ks, std::vector<double>& scores,
              std::vector<std::uint32_t>& counts) const;
  } journal_;
};

}  // namespace msdm
