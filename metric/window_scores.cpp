#include "metric/window_scores.h"

#include "metric/tracker_support.h"

#include <omp.h>

#include <algorithm>

namespace msdm {

void WindowScores::reset(const Surface& rings, const std::vector<double>& rw, bool keep_scores) {
  rings_ = &rings;
  scales_ = int(rw.size());
  rw_ = rw;
  keep_ = keep_scores;
  const std::size_t n = rings.vertex_count();
  point_.assign(n, WindowPoint{});
  k_.clear();
  if (keep_) {
    score_.assign(n * scales_, 0.0);
    count_.assign(n * scales_, 0u);
    mask_.assign(n, 0u);
  }
  marked_.clear();
  samples_ = 0;
}

std::vector<double>& WindowScores::curvatures() {
  const std::size_t size = point_.size() * 2 * scales_;
  if (k_.size() != size) k_.assign(size, 0.0);
  return k_;
}

WindowField WindowScores::field() const {
  return WindowField{rings_, point_.data(), k_.data(), scales_, rw_.data()};
}

void WindowScores::set_point(int v, const WindowPoint& p) {
  if (journal_.open && !journal_.all) journal_.point.emplace_back(v, point_[v]);
  point_[v] = p;
}

void WindowScores::set_curvature(int v, int s, int side, double value) {
  const std::size_t i = index(v, s, side);
  if (journal_.open && !journal_.all) journal_.k.emplace_back(i, k_[i]);
  k_[i] = value;
}

double WindowScores::combine(int v) const {
  if (rings_->isolated(v)) return 0.0;
  const double* score = score_.data() + std::size_t(v) * scales_;
  double sum = score[0];
  for (int s = 1; s < scales_; ++s) sum += score[s];
  return sum / scales_;  // SPEC step 3: mean of the per-scale scores
}

void WindowScores::evaluate_all(int threads, std::vector<double>& local) {
  const int n = int(rings_->vertex_count());
  if (int(scratch_.size()) < threads) scratch_.resize(threads);
  local.assign(n, 0.0);
  const WindowField f = field();
  const std::uint64_t all = scales_ == 64 ? ~std::uint64_t(0) : (std::uint64_t(1) << scales_) - 1;
  std::size_t samples = 0;
#pragma omp parallel num_threads(threads) reduction(+ : samples)
  {
    Msdm2Scratch& scratch = scratch_[omp_get_thread_num()];
    std::vector<double> own_score(keep_ ? 0 : scales_);
    std::vector<std::uint32_t> own_count(keep_ ? 0 : scales_);
#pragma omp for schedule(dynamic, 256)
    for (int i = 0; i < n; ++i) {
      const int v = rings_->vertex_in_locality_order(i);
      if (rings_->isolated(v)) continue;  // no window (SPEC), local 0
      double* score = keep_ ? score_.data() + std::size_t(v) * scales_ : own_score.data();
      std::uint32_t* count = keep_ ? count_.data() + std::size_t(v) * scales_ : own_count.data();
      msdm2_windows(f, v, all, scratch, score, count);
      double sum = score[0];
      samples += count[0];
      for (int s = 1; s < scales_; ++s) {
        sum += score[s];
        samples += count[s];
      }
      local[v] = sum / scales_;  // the arithmetic of combine()
    }
  }
  samples_ = samples;
}

void WindowScores::mark(int v, int s) {
  if (mask_[v] == 0) marked_.push_back(v);
  mask_[v] |= std::uint64_t(1) << s;
}

void WindowScores::recompute(int threads, std::vector<int>& touched) {
  const bool record = journal_.open && !journal_.all;
  std::size_t old_samples = 0, new_samples = 0;
  for (int v : marked_)
    for (int s = 0; s < scales_; ++s) {
      if (!(mask_[v] >> s & 1u)) continue;
      const std::size_t i = std::size_t(v) * scales_ + s;
      old_samples += count_[i];
      if (record) journal_.score.emplace_back(i, score_[i], count_[i]);
    }
  if (int(scratch_.size()) < threads) scratch_.resize(threads);
  const WindowField f = field();
  const int nw = int(marked_.size());
#pragma omp parallel for num_threads(threads) schedule(dynamic, 4) if (old_samples > kParallelSamples)
  for (int i = 0; i < nw; ++i) {
    const int v = marked_[i];
    double* score = score_.data() + std::size_t(v) * scales_;
    std::uint32_t* count = count_.data() + std::size_t(v) * scales_;
    if (!rings_->isolated(v)) {
      msdm2_windows(f, v, mask_[v], scratch_[omp_get_thread_num()], score, count);
    } else {
      for (int s = 0; s < scales_; ++s)
        if (mask_[v] >> s & 1u) score[s] = 0.0, count[s] = 0u;
    }
  }
  for (int v : marked_) {
    for (int s = 0; s < scales_; ++s)
      if (mask_[v] >> s & 1u) new_samples += count_[std::size_t(v) * scales_ + s];
    mask_[v] = 0;
  }
  samples_ = samples_ - old_samples + new_samples;
  touched.insert(touched.end(), marked_.begin(), marked_.end());
  marked_.clear();
}

void WindowScores::begin_trial() {
  journal_ = Journal{};
  journal_.open = true;
  journal_.samples = samples_;
}

void WindowScores::Journal::undo(std::vector<WindowPoint>& points, std::vector<double>& ks,
                                 std::vector<double>& scores, std::vector<std::uint32_t>& counts) const {
  for (auto it = point.rbegin(); it != point.rend(); ++it) points[it->first] = it->second;
  for (auto it = k.rbegin(); it != k.rend(); ++it) ks[it->first] = it->second;
  for (auto it = score.rbegin(); it != score.rend(); ++it) {
    scores[std::get<0>(*it)] = std::get<1>(*it);
    counts[std::get<0>(*it)] = std::get<2>(*it);
  }
}

void WindowScores::save_all() {
  if (!journal_.open || journal_.all) return;
  // Copies of the state with the recorded changes undone: the state of
  // begin_trial().
  journal_.all = true;
  journal_.rw_all = rw_;
  journal_.point_all = point_;
  journal_.k_all = k_;
  journal_.score_all = score_;
  journal_.count_all = count_;
  journal_.undo(journal_.point_all, journal_.k_all, journal_.score_all, journal_.count_all);
}

void WindowScores::keep() { journal_ = Journal{}; }

void WindowScores::rollback() {
  Journal& j = journal_;
  if (j.all) {
    rw_ = std::move(j.rw_all);
    point_ = std::move(j.point_all);
    k_ = std::move(j.k_all);
    score_ = std::move(j.score_all);
    count_ = std::move(j.count_all);
  } else {
    j.undo(point_, k_, score_, count_);
  }
  samples_ = j.samples;
  journal_ = Journal{};
}

}  // namespace msdm
