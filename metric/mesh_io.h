// Mesh input and output in full double precision (SPEC, "Common ground").
//
// Reading goes through CGAL's polygon-soup IO (OFF, PLY ASCII/binary, OBJ,
// STL) and builds the OpenMesh mesh from the soup, keeping the file's vertex
// and face order. OpenMesh's own readers are not used: they parse
// coordinates as float.
#pragma once

#include "metric/mesh.h"

#include <array>
#include <cstddef>
#include <string>
#include <vector>

namespace msdm {

/// What loading had to do to turn the file into a manifold triangle mesh.
struct LoadReport {
  std::size_t file_vertices = 0;         ///< vertices in the file
  std::size_t file_faces = 0;            ///< faces (polygons) in the file
  std::size_t triangulated_polygons = 0; ///< polygons of more than 3 sides, split into triangles
  std::size_t ear_cut_polygons = 0;      ///< of those, concave ones whose fan would fold: cut at their ears
  std::size_t folded_fan_polygons = 0;   ///< such ones too long for ear clipping: fanned all the same
  std::size_t dropped_faces = 0;         ///< faces that repeat a vertex index (no triangle)
  std::size_t turned_faces = 0;          ///< faces whose corner order was reversed to orient them like their neighbours
  std::size_t split_vertices = 0;        ///< vertices added to split non-manifold vertices and edges
  std::size_t isolated_vertices = 0;     ///< vertices with no incident face (kept, in place)
  double largest_side = 0.0;             ///< with isolated vertices: the bounding box's largest side, all vertices
  double largest_side_of_faces = 0.0;    ///< ... and over the vertices of faces only
  std::size_t duplicate_positions = 0;   ///< vertices at the position of an earlier vertex (kept)
  std::size_t seam_vertices = 0;         ///< of those, ones LoadOptions::weld would join onto an earlier one (seams)
  std::size_t welded_vertices = 0;       ///< with LoadOptions::weld: vertices whose faces went to an earlier one
  bool welded_copies_removed = false;    ///< with LoadOptions::drop_welded: those vertices left the vertex list
  std::size_t degenerate_triangles = 0;  ///< zero-area triangles (kept)
  /// Values of an ASCII PLY's properties the metric does not use (not x, y,
  /// z, nor face indices) that CGAL cannot read as their type ('nan', 'inf',
  /// a real beyond a float's range, an integer beyond a short's or an int's):
  /// read as 0. The first one, and its property.
  std::size_t zeroed_values = 0;
  std::string zeroed_value, zeroed_property;
  /// OBJ vertices written "v x y z w" with w other than 1: read as x y z (w
  /// weighs rational curves), as CGAL, Blender and tinyobjloader read them.
  /// The first one (0-based) and its w as written.
  std::size_t weighted_vertices = 0, first_weighted_vertex = 0;
  std::string first_weight;

  /// One human-readable line per non-zero count, e.g.
  /// "triangulated 12 polygons into triangles".
  std::vector<std::string> notes() const;
};

/// What load_mesh may change beyond what a manifold triangle mesh needs.
struct LoadOptions {
  /// Join faces that meet at a seam of duplicated vertices (as OBJ exporters
  /// write at normal or texture seams, or a triangle soup): an edge that two
  /// faces write on different vertices at the same two positions (compared
  /// exactly) becomes one edge, its ends' vertices joined onto the lowest
  /// index (edges of three or more faces are not joined: they would be
  /// non-manifold). Vertices that share a position and no edge (a pinch: two fans
  /// touching at a point) stay apart. The joined vertices stay in the vertex
  /// list, in place, without faces (no window, left out of every mean). Off
  /// by default: SPEC keeps duplicates.
  bool weld = false;
  /// With weld: the joined copies leave the vertex list (the vertices after
  /// them move up, in order), for a result that is a new mesh rather than the
  /// file's vertices moved (simplify). Vertex i is then the i-th vertex of
  /// the file that was not joined onto another.
  bool drop_welded = false;
};

/// Reads OFF, PLY (ASCII and binary), OBJ or STL, chosen by extension
/// (case-insensitive). Vertex i of the result is vertex i of the file; vertices
/// added to split non-manifold configurations come after them. Faces keep the
/// file's order; those written the other way round from their neighbours are
/// turned (LoadReport::turned_faces). A leading UTF-8 byte-order mark is
/// skipped and classic Mac line ends are read as line ends; PLY triangle
/// strips (`tristrips`), integer coordinates and face indices of any integer
/// type are read; values of an ASCII PLY's unused properties that CGAL cannot
/// read are read as 0, and OBJ vertex weights ignored (both said in the
/// report). Throws msdm::Error (one line naming the file) when the path
/// cannot be read, the file is empty, truncated or malformed, a face index is
/// out of range, a coordinate is NaN, infinite or not a decimal number, or no
/// face, or no face of non-zero area, is left.
Mesh load_mesh(const std::string& path, LoadReport* report = nullptr, const LoadOptions& options = {});

/// Writes OFF, PLY (ASCII, double coordinates), OBJ or STL by extension with
/// coordinates printed to 17 significant digits, so that load_mesh reads back
/// the same doubles. Written to a temporary name in the same folder and
/// renamed, so the file appears whole or not at all.
///
/// STL stores each facet's corners and no vertex list: on reading, corners at
/// one position become one vertex, numbered in order of first appearance in
/// the facets, and vertices without a face are gone. save_mesh refuses an STL
/// file that would read back as another mesh (StlReadBack::losses, an
/// msdm::Error naming the file); a mere renumbering is written.
void save_mesh(const std::string& path, const Mesh& mesh);

/// True when save_mesh would write `path` as STL (by its extension).
bool is_stl_path(const std::string& path);

/// What reading `mesh` back from an STL file would change.
struct StlReadBack {
  std::size_t isolated = 0;  ///< vertices without a face: lost
  std::size_t merged = 0;    ///< vertices at the position of an earlier one: merged with it
  bool renumbered = false;   ///< vertices not in order of first appearance in the faces
  /// The losses as a clause ("3 isolated vertices would be lost"), or an
  /// empty string when the mesh reads back the same but for its numbering.
  std::string losses() const;
};
StlReadBack stl_read_back(const Mesh& mesh);

/// The documented colour scale of the per-vertex maps: value v in [lo, hi]
/// goes to t = (v - lo) / (hi - lo) clamped to [0, 1], then blue (t = 0)
/// -> cyan (0.25) -> green (0.5) -> yellow (0.75) -> red (1), linear between.
std::array<unsigned char, 3> heat_color(double value, double lo, double hi);

/// Writes a binary little-endian PLY with double coordinates, the faces, a
/// per-vertex colour (heat_color over [lo, hi]) and the value itself as a
/// per-vertex `quality` property (double), viewable in MeshLab. `values` has
/// one entry per vertex of `mesh`. Atomic like save_mesh.
void save_quality_ply(const std::string& path, const Mesh& mesh, const std::vector<double>& values,
                      double lo, double hi);

/// Writes one value per line (17 significant digits), in vertex order. Atomic.
void save_values(const std::string& path, const std::vector<double>& values);

/// True when the two paths name the same file: the same inode where both
/// exist (links included), else the same canonical path.
bool same_file(const std::string& a, const std::string& b);

/// Throws msdm::Error now, before any work, when a file could not be written
/// at `path` later: its folder does not exist, is not a folder or is not
/// writable, or `path` names a folder; with `mesh`, also an extension that
/// save_mesh does not know. (The write itself stays atomic.)
void check_output(const std::string& path, bool mesh);

/// Throws msdm::Error when `output` names the same file as one of `inputs`
/// (nothing is ever written over an input file).
void ensure_not_input(const std::string& output, const std::vector<std::string>& inputs);

}  // namespace msdm
