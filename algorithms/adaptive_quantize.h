// Spatially adaptive position quantization (issue 5, "Going further"): the
// cube of the Draco grid (origin at the bounding box's minimum corner, side
// the box's largest side, algorithms/quantize.h) is cut into an octree, and
// every leaf cell c has its own bit depth q_c. A vertex of cell c is
// quantized on the global grid of q_c bits (2^q_c - 1 steps over the largest
// side, the same grid quantize_positions(mesh, q_c) uses), so a cell at the
// uniform depth q is exactly uniform quantization to q bits there.
//
// Bit accounting (fixed-length fields, no entropy coding, as the "bits" of
// uniform quantization): the decoder reads the tree, then the vertices cell
// by cell in the leaves' order (a codec sends the vertices in that order and
// codes the connectivity against it), each coordinate in q_c bits.
//   payload   = sum over vertices of 3 q_cell
//   structure = 1 bit per node of the tree (split or leaf)
//   occupancy = 1 bit per leaf (empty or not)
//   counts    = ceil(log2(V + 1)) bits per non-empty leaf: its vertex count
//   depths    = 5 bits per non-empty leaf: its q_c (1..30)
//   total     = payload + structure + occupancy + counts + depths
// Uniform quantization at q bits costs 3 q V + 5 (its q) by the same rules.
// The grid's frame (origin and largest side, 4 numbers) is common to both and
// counted in neither.
#pragma once

#include "algorithms/quantize.h"
#include "metric/mesh.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace msdm {

/// Largest octree depth build_octree accepts.
constexpr int max_octree_depth = 10;

/// Bits of the field that stores a leaf's bit depth (q <= 30 < 2^5).
constexpr int cell_depth_field_bits = 5;

struct OctreeOptions {
  int max_depth = 2;                ///< leaves are at most this deep (0: one cell, the whole cube)
  std::size_t leaf_vertices = 64;   ///< a node holding at most this many vertices is not split
};

/// One leaf of the octree: an axis-aligned cube of the grid's cube.
struct OctreeCell {
  int depth = 0;                  ///< 0 for the whole cube
  std::array<int, 3> index{};     ///< integer position among the 2^depth cells per axis
  Mesh::Point lo;                 ///< minimum corner
  double size = 0.0;              ///< side: range / 2^depth
  std::vector<int> vertices;      ///< the vertices it holds (OpenMesh indices, increasing)
};

/// The octree over a mesh's quantization cube.
struct Octree {
  QuantizationFrame frame;            ///< the Draco frame (quantization_frame of the mesh)
  std::size_t vertices = 0;           ///< vertex count of the mesh it was built on
  std::size_t nodes = 0;              ///< nodes of the tree, leaves included
  std::vector<OctreeCell> leaves;     ///< depth first; a node's 8 children in index order x + 2 y + 4 z
  std::vector<int> leaf_of_vertex;    ///< vertex -> its leaf (index into `leaves`)
};

/// Builds the octree of `mesh`: starting from the cube of its quantization
/// frame, a node is split into 8 children while it is shallower than
/// max_depth and holds more than leaf_vertices vertices (empty children are
/// leaves). Vertex v belongs to the cell containing it, cell coordinate
/// min(2^d - 1, floor((x - origin) / range * 2^d)) per axis at depth d (the
/// cube's far faces belong to the last cells). Throws msdm::Error as
/// quantization_frame() and when max_depth is not in [0, max_octree_depth].
Octree build_octree(const Mesh& mesh, const OctreeOptions& options = {});

/// Bits of an adaptive quantization (accounting in the file comment).
struct AdaptiveBitCount {
  std::uint64_t payload = 0;    ///< sum over vertices of 3 q_cell
  std::uint64_t structure = 0;  ///< 1 bit per node
  std::uint64_t occupancy = 0;  ///< 1 bit per leaf
  std::uint64_t counts = 0;     ///< ceil(log2(V + 1)) bits per non-empty leaf
  std::uint64_t depths = 0;     ///< cell_depth_field_bits per non-empty leaf
  std::uint64_t header() const { return structure + occupancy + counts + depths; }
  std::uint64_t total() const { return payload + header(); }
};

/// Bits of `tree` with leaf bit depths `leaf_bits` (one per leaf; ignored for
/// empty leaves). Throws msdm::Error when leaf_bits has the wrong size or a
/// non-empty leaf's depth is not in [1, max_quantization_bits].
AdaptiveBitCount count_adaptive_bits(const Octree& tree, const std::vector<int>& leaf_bits);

/// Bits of uniform quantization of `vertices` vertices to `bits` bits by the
/// same accounting: 3 bits vertices + cell_depth_field_bits.
std::uint64_t uniform_quantization_bits(std::size_t vertices, int bits);

/// Writes into `target` the positions of leaf `leaf`'s vertices quantized to
/// `bits` bits from their positions in `original` (the mesh the tree was
/// built on): quantize_coordinate on the global grid of `bits` bits of the
/// tree's frame. Other vertices are untouched. Throws msdm::Error when
/// `bits` is not in [1, max_quantization_bits], the leaf does not exist or
/// either mesh does not have the tree's vertex count.
void quantize_cell(const Mesh& original, const Octree& tree, std::size_t leaf, int bits, Mesh& target);

/// What an adaptive quantization did.
struct AdaptiveQuantizationReport {
  AdaptiveBitCount bits;
  double max_error = 0.0;             ///< largest Euclidean displacement of a vertex, mesh units
  double rms_error = 0.0;             ///< sqrt(mean squared displacement), mesh units
  double max_coordinate_error = 0.0;  ///< largest displacement of one coordinate (<= the cell's step / 2)
};

/// Quantizes every vertex of `mesh` (the mesh `tree` was built on) with its
/// leaf's bit depth and writes the dequantized positions back. Throws
/// msdm::Error as count_adaptive_bits() and when the mesh does not have the
/// tree's vertex count.
AdaptiveQuantizationReport quantize_adaptive(Mesh& mesh, const Octree& tree, const std::vector<int>& leaf_bits);

}  // namespace msdm
