// The pooled sums of the metrics (sum of local^3 over the counted vertices,
// SPEC MSDM2 step 3; MSDM's moments, eq. 15), kept per block of vertices so that an update
// re-adds only the blocks it touched and still gets, bit for bit, the total a
// full evaluation gets (the blocks are always added in order).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace msdm {

class BlockedSum {
 public:
  static constexpr int kBlock = 1024;  ///< vertices per block

  /// Sizes the blocks for `vertices` vertices (all sums 0).
  void resize(std::size_t vertices) {
    const std::size_t blocks = (vertices + kBlock - 1) / kBlock;
    sum_.assign(blocks, 0.0);
    count_.assign(blocks, 0);
  }
  int blocks() const { return int(sum_.size()); }
  static int block_of(int v) { return v / kBlock; }

  /// Recomputes block b of a sum over `n` vertices: term(v) summed in vertex
  /// order over the vertices with counted(v).
  template <class Counted, class Term>
  void set_block(int b, int n, Counted&& counted, Term&& term) {
    double sum = 0.0;
    std::uint32_t count = 0;
    for (int v = b * kBlock, end = std::min(n, (b + 1) * kBlock); v < end; ++v) {
      if (!counted(v)) continue;
      sum += term(v);
      ++count;
    }
    sum_[b] = sum;
    count_[b] = count;
  }
  template <class Counted, class Term>
  void set_all(int n, Counted&& counted, Term&& term) {
    resize(std::size_t(n));
    for (int b = 0; b < blocks(); ++b) set_block(b, n, counted, term);
  }
  /// The sum of local^3 (SPEC MSDM2 step 3; MSDM eq. 15), block b or all.
  template <class Counted>
  void set_block(int b, const std::vector<double>& local, Counted&& counted) {
    set_block(b, int(local.size()), counted, [&](int v) { return local[v] * local[v] * local[v]; });
  }
  template <class Counted>
  void set_all(const std::vector<double>& local, Counted&& counted) {
    set_all(int(local.size()), counted, [&](int v) { return local[v] * local[v] * local[v]; });
  }

  double block_sum(int b) const { return sum_[b]; }
  std::uint32_t block_count(int b) const { return count_[b]; }
  void restore(int b, double sum, std::uint32_t count) {
    sum_[b] = sum;
    count_[b] = count;
  }

  /// The total over the blocks in order and the number of counted vertices.
  void total(double& pooled, std::size_t& counted) const {
    double sum = 0.0;
    std::size_t count = 0;
    for (std::size_t b = 0; b < sum_.size(); ++b) {
      sum += sum_[b];
      count += count_[b];
    }
    pooled = sum;
    counted = count;
  }
  /// Same, and the cubic mean cbrt(sum / count) of a sum of cubes (0 when
  /// nothing is counted).
  void total(double& pooled, std::size_t& counted, double& value) const {
    total(pooled, counted);
    value = counted ? std::cbrt(pooled / double(counted)) : 0.0;
  }

 private:
  std::vector<double> sum_;
  std::vector<std::uint32_t> count_;
};

}  // namespace msdm
