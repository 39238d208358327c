// Attacks on a watermarked mesh (Cho, Prost, Jung 2007, section on
// robustness): distortionless ones (similarity transform, vertex reordering)
// and distortions (additive noise, Taubin smoothing, coordinate quantization,
// simplification, injectable). Every random choice comes from a seed through
// splitmix64, so the attacked meshes are the same on every platform.
#pragma once

#include "metric/mesh.h"

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace msdm {

/// Parameters of a similarity transform x -> scale * R x + translation.
struct Similarity {
  double rotation[3][3];
  double scale = 1.0;
  Mesh::Point translation;
};

/// A random similarity: a rotation uniform over SO(3) (unit quaternion of 4
/// normal deviates, by Box-Muller), a scale in [0.5, 2] (log-uniform) and a
/// translation of up to the bounding-box diagonal `extent` per axis.
Similarity random_similarity(std::uint64_t seed, double extent);

/// Applies a similarity to every vertex.
void apply_similarity(Mesh& mesh, const Similarity& s);

/// The mesh with its vertices in a random order (and its faces listed in a
/// random order, each face's vertices renamed): the same surface, other
/// indices. `permutation`, when given, receives new index -> old index.
Mesh reorder_vertices(const Mesh& mesh, std::uint64_t seed, std::vector<int>* permutation = nullptr);

/// One attack of the standard list.
struct Attack {
  std::string name;         ///< noise, smoothing, quantization, simplification, similarity, reordering
  double parameter = 0.0;   ///< amplitude (of maxdim), iterations, bits, kept fraction of the vertices, scale
  bool has_parameter = true;  ///< false for reordering
  bool keeps_connectivity = true;  ///< false for simplification and reordering
  std::function<Mesh(const Mesh&)> apply;
};

/// The simplification step of the simplification attack: a copy of the mesh
/// simplified to (about) `target_vertices` vertices. algorithms/ cannot reach
/// the perceptual simplifier of control/, so the caller injects it
/// (control/strength_search.cpp's run_attacks passes msdm::simplify in
/// quadric order).
using SimplifyStep = std::function<Mesh(const Mesh& mesh, std::size_t target_vertices)>;

/// The simplification step used when none is given: OpenMesh quadric
/// decimation (decimate_quadric, algorithms/decimate.h).
Mesh decimate_quadric_step(const Mesh& mesh, std::size_t target_vertices);

/// The attacks of the issue, in this order: additive uniform noise of 0.001,
/// 0.003 and 0.005 of maxdim per coordinate; Taubin smoothing (lambda 0.5,
/// mu -0.53) of 10, 30 and 50 iterations; quantization to 8, 9, 10, 11 and
/// 12 bits; simplification to 50% and 25% of the vertices (target
/// llround(fraction * vertices), by `simplify_step`, decimate_quadric_step
/// when empty); a random similarity transform; a random vertex reordering.
/// `seed` drives the noise, the similarity and the reordering.
std::vector<Attack> standard_attacks(std::uint64_t seed = 1, SimplifyStep simplify_step = {});

}  // namespace msdm
