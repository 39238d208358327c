#include "algorithms/adaptive_quantize.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace msdm {

namespace {

/// Bits of a vertex count field: ceil(log2(V + 1)), the width of V in binary.
std::uint64_t count_field_bits(std::size_t vertices) {
  std::uint64_t w = 0;
  for (std::size_t v = vertices; v > 0; v >>= 1) ++w;
  return w;
}

struct Builder {
  const OctreeOptions& options;
  Octree& tree;
  const std::vector<std::array<int, 3>>& key;  // cell coordinates at max_depth

  void node(int depth, std::array<int, 3> index, std::vector<int> vertices) {
    ++tree.nodes;
    if (depth < options.max_depth && vertices.size() > options.leaf_vertices) {
      const int shift = options.max_depth - depth - 1;
      std::array<std::vector<int>, 8> child;
      for (int v : vertices) {
        const auto& k = key[std::size_t(v)];
        child[std::size_t(((k[0] >> shift) & 1) + 2 * ((k[1] >> shift) & 1) + 4 * ((k[2] >> shift) & 1))].push_back(v);
      }
      vertices.clear();
      vertices.shrink_to_fit();
      for (int c = 0; c < 8; ++c)
        node(depth + 1, {2 * index[0] + (c & 1), 2 * index[1] + ((c >> 1) & 1), 2 * index[2] + ((c >> 2) & 1)},
             std::move(child[std::size_t(c)]));
      return;
    }
    OctreeCell cell;
    cell.depth = depth;
    cell.index = index;
    cell.size = std::ldexp(tree.frame.range, -depth);
    for (int c = 0; c < 3; ++c) cell.lo[c] = tree.frame.origin[c] + index[std::size_t(c)] * cell.size;
    for (int v : vertices) tree.leaf_of_vertex[std::size_t(v)] = int(tree.leaves.size());
    cell.vertices = std::move(vertices);
    tree.leaves.push_back(std::move(cell));
  }
};

void check_bits(int bits, const char* what) {
  if (bits < 1 || bits > max_quantization_bits)
    throw Error(std::string("adaptive quantization: ") + what + " must be in [1, " +
                std::to_string(max_quantization_bits) + "], got " + std::to_string(bits));
}

}  // namespace

Octree build_octree(const Mesh& mesh, const OctreeOptions& options) {
  if (options.max_depth < 0 || options.max_depth > max_octree_depth)
    throw Error("octree: the depth must be in [0, " + std::to_string(max_octree_depth) + "], got " +
                std::to_string(options.max_depth));
  Octree tree;
  tree.frame = quantization_frame(mesh);
  tree.vertices = mesh.n_vertices();
  tree.leaf_of_vertex.assign(tree.vertices, -1);
  const int cells = 1 << options.max_depth;
  const double scale = double(cells) / tree.frame.range;
  std::vector<std::array<int, 3>> key(tree.vertices);
  std::vector<int> all(tree.vertices);
  for (auto v : mesh.vertices()) {
    const Mesh::Point& p = mesh.point(v);
    for (int c = 0; c < 3; ++c)
      key[std::size_t(v.idx())][std::size_t(c)] =
          std::min(cells - 1, int(std::floor((p[c] - tree.frame.origin[c]) * scale)));
    all[std::size_t(v.idx())] = v.idx();
  }
  Builder{options, tree, key}.node(0, {0, 0, 0}, std::move(all));
  return tree;
}

AdaptiveBitCount count_adaptive_bits(const Octree& tree, const std::vector<int>& leaf_bits) {
  if (leaf_bits.size() != tree.leaves.size())
    throw Error("adaptive quantization: " + std::to_string(leaf_bits.size()) + " bit depths for " +
                std::to_string(tree.leaves.size()) + " cells");
  AdaptiveBitCount b;
  b.structure = tree.nodes;
  b.occupancy = tree.leaves.size();
  for (std::size_t i = 0; i < tree.leaves.size(); ++i) {
    const std::size_t n = tree.leaves[i].vertices.size();
    if (n == 0) continue;
    check_bits(leaf_bits[i], "a cell's bit depth");
    b.payload += 3u * std::uint64_t(leaf_bits[i]) * n;
    b.counts += count_field_bits(tree.vertices);
    b.depths += cell_depth_field_bits;
  }
  return b;
}

std::uint64_t uniform_quantization_bits(std::size_t vertices, int bits) {
  return 3u * std::uint64_t(bits) * vertices + cell_depth_field_bits;
}

void quantize_cell(const Mesh& original, const Octree& tree, std::size_t leaf, int bits, Mesh& target) {
  check_bits(bits, "bits");
  if (leaf >= tree.leaves.size()) throw Error("adaptive quantization: no cell " + std::to_string(leaf));
  if (original.n_vertices() != tree.vertices || target.n_vertices() != tree.vertices)
    throw Error("adaptive quantization: the mesh does not have the octree's " + std::to_string(tree.vertices) +
                " vertices");
  const double step = quantization_step(tree.frame.range, bits);
  const double max_index = quantization_max_index(bits);
  for (int v : tree.leaves[leaf].vertices) {
    const Mesh::Point& p = original.point(Mesh::VertexHandle(v));
    Mesh::Point q;
    for (int c = 0; c < 3; ++c) q[c] = quantize_coordinate(p[c], tree.frame.origin[c], step, max_index);
    target.set_point(Mesh::VertexHandle(v), q);
  }
}

AdaptiveQuantizationReport quantize_adaptive(Mesh& mesh, const Octree& tree, const std::vector<int>& leaf_bits) {
  AdaptiveQuantizationReport r;
  r.bits = count_adaptive_bits(tree, leaf_bits);
  if (mesh.n_vertices() != tree.vertices)
    throw Error("adaptive quantization: the mesh does not have the octree's " + std::to_string(tree.vertices) +
                " vertices");
  const Mesh original = mesh;
  for (std::size_t i = 0; i < tree.leaves.size(); ++i)
    if (!tree.leaves[i].vertices.empty()) quantize_cell(original, tree, i, leaf_bits[i], mesh);
  double sum_sq = 0.0;
  for (auto v : mesh.vertices()) {
    const Mesh::Point d = mesh.point(v) - original.point(v);
    for (int c = 0; c < 3; ++c) r.max_coordinate_error = std::max(r.max_coordinate_error, std::abs(d[c]));
    sum_sq += d.sqrnorm();
    r.max_error = std::max(r.max_error, d.norm());
  }
  r.rms_error = std::sqrt(sum_sq / double(std::max<std::size_t>(1, mesh.n_vertices())));
  return r;
}

}  // namespace msdm
