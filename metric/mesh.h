// The mesh type of the library and the one exception type it throws.
#pragma once

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <cstdio>
#include <stdexcept>
#include <string>

namespace msdm {

/// Double-precision triangle mesh (DESIGN.md, "Conventions"). Status
/// attributes are present so that OpenMesh's Decimater and garbage
/// collection work on it directly.
struct MeshTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
  VertexAttributes(OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Status);
  EdgeAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge);
};
using Mesh = OpenMesh::TriMesh_ArrayKernelT<MeshTraits>;

/// A number for a message, as printf's %g writes it with `digits`
/// significant digits (8, 0.0627, 1.57e+03).
inline std::string message_number(double v, int digits = 6) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

/// Invalid input or a failed operation. The message names the file, the
/// element and what is wrong, on one line.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace msdm
