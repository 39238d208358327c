// Uniform quantization of vertex positions (the convention of Draco's
// position attribute quantization): one cubic grid whose side is the largest
// side of the bounding box, 2^q - 1 steps along it, origin at the bounding
// box's minimum corner; each coordinate goes to the nearest grid value and is
// written back dequantized.
#pragma once

#include "metric/mesh.h"

#include <cstddef>

namespace msdm {

/// Largest bit depth quantize_positions accepts (Draco allows up to 30).
constexpr int max_quantization_bits = 30;

/// What quantizing a mesh did.
struct QuantizationReport {
  int bits = 0;             ///< q
  double step = 0.0;        ///< grid step: largest bbox side / (2^q - 1), mesh units
  double max_error = 0.0;   ///< largest Euclidean displacement of a vertex, mesh units
  double rms_error = 0.0;   ///< sqrt(mean over vertices of the squared displacement), mesh units
  double max_coordinate_error = 0.0;  ///< largest displacement of one coordinate (<= step / 2)
};

/// Grid step of q bits on a mesh whose bounding box has largest side `range`:
/// range / (2^q - 1).
double quantization_step(double range, int bits);

/// The frame of the Draco grid of a mesh: its origin is the bounding box's
/// minimum corner, its range the box's largest side.
struct QuantizationFrame {
  Mesh::Point origin;
  double range = 0.0;
};

/// The quantization frame of `mesh`. Throws msdm::Error when the mesh has no
/// vertex or its bounding box is a single point.
QuantizationFrame quantization_frame(const Mesh& mesh);

/// Largest grid index of q bits: 2^q - 1.
double quantization_max_index(int bits);

/// The grid value nearest to coordinate x on the grid origin + i step, i an
/// integer in [0, max_index]: origin + clamp(floor((x - origin) / step + 0.5),
/// 0, max_index) step.
double quantize_coordinate(double x, double origin, double step, double max_index);

/// Quantizes every vertex position of `mesh` to `bits` bits per coordinate and
/// writes the dequantized positions back: x' = min_x + round((x - min_x) / s) s,
/// s = quantization_step(largest bbox side, bits); each coordinate moves by at
/// most s / 2. Connectivity is untouched (vertices may coincide afterwards).
/// Throws msdm::Error when bits is not in [1, max_quantization_bits], the mesh
/// has no vertex, or its bounding box is a single point.
QuantizationReport quantize_positions(Mesh& mesh, int bits);

/// What moving the vertices did to the faces: `after` is `before` with other
/// positions (same connectivity). Quantization can fold faces over or flatten
/// them to zero area; the metrics compare curvature and do not see movement
/// within a plane, so a flat mesh scores 0 even when its faces fold.
struct FaceChanges {
  std::size_t collapsed = 0;  ///< faces of positive area before, zero area after
  std::size_t flipped = 0;    ///< faces whose normal turned by more than 90 degrees
};

/// The face changes from `before` to `after`; throws msdm::Error when their
/// vertex or face counts differ.
FaceChanges face_changes(const Mesh& before, const Mesh& after);

}  // namespace msdm
