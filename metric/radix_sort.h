// A stable least-significant-digit radix sort, for the orders the library
// builds over every vertex or every polygon side (a comparison sort of those
// was a visible part of loading a mesh and of laying out its rings).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace msdm {

/// Sorts `items` by key(item), an unsigned integer below 2^key_bits, keeping
/// the order of items with equal keys (stable). Passes of 11 bits, each a
/// count and a scatter into a second buffer of the same size.
template <class T, class KeyFn>
void radix_sort(std::vector<T>& items, int key_bits, KeyFn&& key) {
  constexpr int kDigit = 11;
  constexpr std::uint64_t kMask = (std::uint64_t(1) << kDigit) - 1;
  if (items.size() < 2) return;
  std::vector<T> other(items.size());
  std::vector<std::size_t> count(std::size_t(kMask) + 2);
  for (int shift = 0; shift < key_bits; shift += kDigit) {
    std::fill(count.begin(), count.end(), 0);
    for (const T& x : items) ++count[((std::uint64_t(key(x)) >> shift) & kMask) + 1];
    for (std::size_t b = 0; b <= kMask; ++b) count[b + 1] += count[b];
    for (const T& x : items) other[count[(std::uint64_t(key(x)) >> shift) & kMask]++] = x;
    items.swap(other);
  }
}

/// Bits needed to hold values up to n (at least 1).
inline int bits_for(std::uint64_t n) {
  int b = 1;
  while (b < 64 && (n >> b) != 0) ++b;
  return b;
}

}  // namespace msdm
