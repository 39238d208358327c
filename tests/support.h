// Shared helpers of the test suites: generated meshes and access to ../shared/data.
#pragma once

#include "metric/mesh.h"

#include <functional>
#include <string>

namespace msdm::test {

/// Path of a file in ../shared/data, or "" when that folder is absent (the
/// caller then skips with a visible message, see require_shared()).
std::string shared_data(const std::string& relative);

/// True when ../shared/data is present; otherwise prints one visible
/// "SKIPPED: ..." line naming the test and returns false.
bool require_shared(const char* what);

/// Fresh scratch path under the build tree's tests/tmp.
std::string temp_path(const std::string& name);

/// Geodesic sphere: an icosahedron subdivided `levels` times, projected on the
/// sphere of radius `radius` centred at the origin.
Mesh make_sphere(double radius, int levels);

/// Open cylinder of radius `radius` and height `height` around the z axis,
/// `around` x `along` quads split into triangles.
Mesh make_cylinder(double radius, double height, int around, int along);

/// Square grid of n x n quads (split into triangles) in the plane z = 0, side `size`.
Mesh make_plane(double size, int n);

/// Finely tessellated surface patch: a jittered triangular lattice of the
/// given spacing over the disc of radius `extent` of the (u, v) plane, mapped
/// to 3D by `map`. Vertex 0 is the image of (0, 0). The jitter (a fraction of
/// the spacing) breaks the exact symmetries of regular grids.
Mesh make_patch(const std::function<Mesh::Point(double, double)>& map, double extent, double spacing,
                double jitter, unsigned seed);

/// Appends `part`, moved by `shift`, to `mesh` as a component of its own
/// (its vertices after mesh's, its faces in its order).
void append_moved(Mesh& mesh, const Mesh& part, const Mesh::Point& shift);

/// Copy of `mesh` with every coordinate moved by a uniform random offset in
/// [-amplitude, amplitude] (fixed seed).
Mesh add_noise(const Mesh& mesh, double amplitude, unsigned seed);

/// Copy of `mesh` with every `every`-th vertex from index `every` on moved
/// onto vertex 0 (a writer's pile: each keeps its ring, so its faces become
/// spikes from that point to the rest of the surface).
Mesh pile_vertices(const Mesh& mesh, int every);

/// Writes `mesh` to `path` as an OBJ triangle soup: every face on three
/// vertices of its own (17 significant digits), in face order.
void write_soup_obj(const Mesh& mesh, const std::string& path);

/// The whole content of a file ("" when it cannot be read).
std::string slurp(const std::string& path);

/// Runs the msdm tool with `args`; returns its exit code and fills stdout/stderr.
int run_tool(const std::string& args, std::string* out = nullptr, std::string* err = nullptr);

}  // namespace msdm::test
