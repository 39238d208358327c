#include "algorithms/quantize.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace msdm {

double quantization_step(double range, int bits) {
  // Draco: max_quantized_value = 2^q - 1, delta = range / max_quantized_value.
  return range / (std::ldexp(1.0, bits) - 1.0);
}

QuantizationFrame quantization_frame(const Mesh& mesh) {
  if (mesh.n_vertices() == 0) throw Error("quantize: the mesh has no vertex");
  Mesh::Point lo = mesh.point(*mesh.vertices_begin()), hi = lo;
  for (auto v : mesh.vertices()) {
    const Mesh::Point& p = mesh.point(v);
    for (int c = 0; c < 3; ++c) {
      lo[c] = std::min(lo[c], p[c]);
      hi[c] = std::max(hi[c], p[c]);
    }
  }
  QuantizationFrame f;
  f.origin = lo;
  f.range = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  if (!(f.range > 0.0)) throw Error("quantize: the mesh's bounding box is a single point");
  return f;
}

double quantization_max_index(int bits) { return std::ldexp(1.0, bits) - 1.0; }

double quantize_coordinate(double x, double origin, double step, double max_index) {
  // Nearest grid index, clamped to the grid (rounding can only reach its ends).
  const double index = std::clamp(std::floor((x - origin) / step + 0.5), 0.0, max_index);
  return origin + index * step;
}

QuantizationReport quantize_positions(Mesh& mesh, int bits) {
  if (bits < 1 || bits > max_quantization_bits)
    throw Error("quantize: bits must be in [1, " + std::to_string(max_quantization_bits) + "], got " +
                std::to_string(bits));
  const QuantizationFrame frame = quantization_frame(mesh);

  QuantizationReport r;
  r.bits = bits;
  r.step = quantization_step(frame.range, bits);
  const double max_index = quantization_max_index(bits);
  double sum_sq = 0.0;
  for (auto v : mesh.vertices()) {
    Mesh::Point& p = mesh.point(v);
    Mesh::Point q;
    for (int c = 0; c < 3; ++c) {
      q[c] = quantize_coordinate(p[c], frame.origin[c], r.step, max_index);
      r.max_coordinate_error = std::max(r.max_coordinate_error, std::abs(q[c] - p[c]));
    }
    const double d2 = (q - p).sqrnorm();
    sum_sq += d2;
    r.max_error = std::max(r.max_error, std::sqrt(d2));
    p = q;
  }
  r.rms_error = std::sqrt(sum_sq / double(mesh.n_vertices()));
  return r;
}

FaceChanges face_changes(const Mesh& before, const Mesh& after) {
  if (before.n_vertices() != after.n_vertices() || before.n_faces() != after.n_faces())
    throw Error("face_changes: the meshes differ in vertex or face count (" + std::to_string(before.n_vertices()) +
                " and " + std::to_string(after.n_vertices()) + " vertices, " + std::to_string(before.n_faces()) +
                " and " + std::to_string(after.n_faces()) + " faces)");
  FaceChanges out;
  auto normal = [](const Mesh& m, Mesh::FaceHandle f) {
    auto h = m.halfedge_handle(f);
    const Mesh::Point& a = m.point(m.from_vertex_handle(h));
    const Mesh::Point& b = m.point(m.to_vertex_handle(h));
    const Mesh::Point& c = m.point(m.to_vertex_handle(m.next_halfedge_handle(h)));
    return OpenMesh::cross(b - a, c - a);  // twice the area, along the normal
  };
  for (auto f : before.faces()) {
    const auto n0 = normal(before, f), n1 = normal(after, Mesh::FaceHandle(f.idx()));
    const bool had_area = n0.sqrnorm() > 0.0, has_area = n1.sqrnorm() > 0.0;
    out.collapsed += had_area && !has_area;
    out.flipped += had_area && has_area && OpenMesh::dot(n0, n1) < 0.0;
  }
  return out;
}

}  // namespace msdm
