// Vertices at one position: which points of a set share their coordinates.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <vector>

namespace msdm {

/// The bits of a point's three coordinates, as a sortable key (points of any
/// type with [0..2]: CGAL's, OpenMesh's, Vec3). With
/// `signed_zeros` false, -0 and +0 give the same key (the same position for
/// a reader of a file); with it true they differ (the same inputs to every
/// floating-point computation: an answer computed from one is, bit for bit,
/// the answer computed from the other).
template <class Point>
std::array<std::uint64_t, 3> position_key(const Point& p, bool signed_zeros = false) {
  std::array<std::uint64_t, 3> key;
  for (int k = 0; k < 3; ++k) {
    const double v = signed_zeros ? double(p[k]) : p[k] + 0.0;  // + 0.0 turns -0 into +0
    std::memcpy(&key[k], &v, sizeof v);
  }
  return key;
}

/// For every point, the index of the first point with its key (position_key
/// with `signed_zeros`): i itself for the first of each. O(n log n).
template <class Point>
std::vector<std::uint32_t> first_at_position(const std::vector<Point>& points, bool signed_zeros = false) {
  struct Key {
    std::array<std::uint64_t, 3> position;
    std::uint32_t index;
  };
  std::vector<Key> keys(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) keys[i] = {position_key(points[i], signed_zeros), std::uint32_t(i)};
  std::sort(keys.begin(), keys.end(), [](const Key& a, const Key& b) {
    return a.position != b.position ? a.position < b.position : a.index < b.index;
  });
  std::vector<std::uint32_t> first(points.size());
  for (std::size_t i = 0; i < keys.size(); ++i)
    first[keys[i].index] = i > 0 && keys[i].position == keys[i - 1].position ? first[keys[i - 1].index] : keys[i].index;
  return first;
}

}  // namespace msdm
