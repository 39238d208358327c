// Mesh IO (SPEC "Common ground"): full double precision, file order, repair
// counts, refusal of broken files with one-line messages, atomic writes.
//
#include "metric/mesh_io.h"
#include "metric/msdm.h"
#include "metric/msdm2.h"
#include "metric/radix_sort.h"
#include "support.h"

#include <doctest/doctest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

using namespace msdm;
namespace fs = std::filesystem;

namespace {

void write_file(const std::string& path, const std::string& bytes) {
  // A fresh file: ext4 flushes a truncated-and-rewritten one on close, which
  // makes the thousands of small files below slow.
  std::error_code ec;
  fs::remove(path, ec);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  REQUIRE(out.good());
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Fresh empty folder under the test tmp tree.
std::string fresh_dir(const std::string& name) {
  const std::string dir = test::temp_path(name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::set<std::string> listing(const std::string& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

/// load_mesh(path) must throw msdm::Error with a one-line message naming the
/// path; returns the message.
std::string load_error(const std::string& path) {
  try {
    load_mesh(path);
  } catch (const Error& e) {
    const std::string what = e.what();
    INFO("message: " << what);
    CHECK(what.find(path) != std::string::npos);
    CHECK(what.find('\n') == std::string::npos);
    CHECK(what.find('\r') == std::string::npos);
    return what;
  }
  FAIL_CHECK("no msdm::Error for " << path);
  return "";
}

/// Loads or throws msdm::Error with a one-line message naming the path; any
/// other exception (or a crash) fails the test. Returns whether it loaded.
bool loads_or_refuses(const std::string& path) {
  try {
    load_mesh(path);
    return true;
  } catch (const Error& e) {
    const std::string what = e.what();
    if (what.find(path) == std::string::npos || what.find('\n') != std::string::npos)
      FAIL_CHECK("bad message for " << path << ": " << what);
    return false;
  }
}

std::array<int, 3> corners(const Mesh& mesh, int f) {
  std::array<int, 3> c = {-1, -1, -1};
  int k = 0;
  for (auto v : mesh.fv_range(Mesh::FaceHandle(f))) {
    if (k < 3) c[k] = v.idx();
    ++k;
  }
  REQUIRE(k == 3);
  return c;
}

/// Face f of `mesh` has corners at positions a, b, c in this cyclic order.
bool face_at(const Mesh& mesh, int f, const std::array<Mesh::Point, 3>& expected) {
  const auto c = corners(mesh, f);
  for (int r = 0; r < 3; ++r) {
    bool all = true;
    for (int k = 0; k < 3; ++k) all = all && mesh.point(Mesh::VertexHandle(c[(k + r) % 3])) == expected[k];
    if (all) return true;
  }
  return false;
}

double face_area(const Mesh& mesh, int f) {
  const auto c = corners(mesh, f);
  const auto a = mesh.point(Mesh::VertexHandle(c[0]));
  const auto b = mesh.point(Mesh::VertexHandle(c[1]));
  const auto d = mesh.point(Mesh::VertexHandle(c[2]));
  return 0.5 * OpenMesh::cross(b - a, d - a).norm();
}

/// A sphere whose coordinates are doubles no float can hold.
Mesh unfloatable_sphere() {
  Mesh mesh = test::make_sphere(1.0, 2);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1e-9, 1e-9);
  for (auto v : mesh.vertices()) {
    auto p = mesh.point(v);
    for (int k = 0; k < 3; ++k) p[k] = 0.1 + p[k] / 3.0 + u(rng);
    mesh.set_point(v, p);
  }
  return mesh;
}

/// The low `size` bytes of u, most significant first when `big`.
std::string int_bytes(std::uint64_t u, std::size_t size, bool big) {
  std::string s(size, '\0');
  for (std::size_t k = 0; k < size; ++k) s[k] = static_cast<char>((u >> (8 * (big ? size - 1 - k : k))) & 0xff);
  return s;
}
std::string le32(std::uint32_t v) { return int_bytes(v, 4, false); }
std::string be32(std::uint32_t v) { return int_bytes(v, 4, true); }
template <class T>
std::string raw(T v) {
  std::string s(sizeof v, '\0');
  std::memcpy(&s[0], &v, sizeof v);  // the test machine is little-endian (x86, ARM)
  return s;
}
std::string be_float(float f) {
  std::uint32_t u = 0;
  std::memcpy(&u, &f, 4);
  return be32(u);
}

const char* tetra_off =
    "OFF\n4 4 0\n"
    "0 0 0\n1 0 0\n0 1 0\n0 0 1\n"
    "3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n";

std::string ply_ascii_header(std::size_t nv, std::size_t nf, const char* coord = "double") {
  std::string h = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(nv) + "\n";
  for (const char* c : {"x", "y", "z"}) h += std::string("property ") + coord + " " + c + "\n";
  h += "element face " + std::to_string(nf) + "\nproperty list uchar int vertex_indices\nend_header\n";
  return h;
}

std::string ply_binary_header(std::size_t nv, std::size_t nf, const char* coord = "double",
                              const char* list = "uchar int") {
  std::string h = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(nv) + "\n";
  for (const char* c : {"x", "y", "z"}) h += std::string("property ") + coord + " " + c + "\n";
  h += "element face " + std::to_string(nf) + "\nproperty list " + list + " vertex_indices\nend_header\n";
  return h;
}

std::string stl_binary(const std::vector<std::array<float, 9>>& triangles) {
  std::string s(80, ' ');
  s += le32(static_cast<std::uint32_t>(triangles.size()));
  for (const auto& t : triangles) {
    for (int k = 0; k < 3; ++k) s += raw(0.0f);
    for (float x : t) s += raw(x);
    s += std::string(2, '\0');
  }
  return s;
}

}  // namespace

// ---------------------------------------------------------------- precision, order

TEST_CASE("round trip keeps doubles that float cannot hold, in every format") {
  const Mesh mesh = unfloatable_sphere();
  std::size_t unfloatable = 0;
  for (auto v : mesh.vertices())
    for (int k = 0; k < 3; ++k) unfloatable += double(float(mesh.point(v)[k])) != mesh.point(v)[k];
  REQUIRE(unfloatable == 3 * mesh.n_vertices());

  const std::string dir = fresh_dir("io_roundtrip");
  for (const std::string ext : {".off", ".obj", ".ply", ".OFF", ".Ply", ".OBJ"}) {
    CAPTURE(ext);
    const std::string path = dir + "/sphere" + ext;
    save_mesh(path, mesh);
    LoadReport report;
    const Mesh back = load_mesh(path, &report);
    REQUIRE(back.n_vertices() == mesh.n_vertices());
    REQUIRE(back.n_faces() == mesh.n_faces());
    bool same = true;
    for (auto v : mesh.vertices()) same = same && back.point(Mesh::VertexHandle(v.idx())) == mesh.point(v);
    CHECK(same);
    bool faces = true;
    for (int f = 0; f < int(mesh.n_faces()); ++f) faces = faces && corners(back, f) == corners(mesh, f);
    CHECK(faces);
    CHECK(report.notes().empty());
  }

  // STL has no shared vertices: compare the corner positions of every face.
  for (const std::string ext : {".stl", ".STL"}) {
    const std::string path = dir + "/sphere" + ext;
    save_mesh(path, mesh);
    const Mesh back = load_mesh(path);
    REQUIRE(back.n_faces() == mesh.n_faces());
    CHECK(back.n_vertices() == mesh.n_vertices());
    bool same = true;
    for (int f = 0; f < int(mesh.n_faces()); ++f) {
      const auto c = corners(mesh, f);
      std::array<Mesh::Point, 3> expected;
      for (int k = 0; k < 3; ++k) expected[k] = mesh.point(Mesh::VertexHandle(c[k]));
      same = same && face_at(back, f, expected);
    }
    CHECK(same);
  }
}

TEST_CASE("a UTF-8 byte-order mark before the text is not part of it, in every format") {
  // Windows editors write one; it hid OFF's and PLY's keyword, an OBJ's first
  // vertex (its faces then pointed one vertex off), and made an ASCII STL read
  // as binary records (one zero-area triangle).
  const std::string dir = fresh_dir("io_bom");
  const Mesh mesh = test::add_noise(test::make_sphere(1.0, 1), 1e-3, 5);
  for (const char* ext : {".off", ".obj", ".ply", ".stl"}) {
    CAPTURE(ext);
    const std::string plain = dir + "/plain" + std::string(ext), marked = dir + "/marked" + std::string(ext);
    save_mesh(plain, mesh);
    std::string text = test::slurp(plain);
    if (std::string(ext) == ".ply") {  // save_mesh writes binary PLY bodies: an ASCII one for the test
      std::ostringstream ascii;
      ascii.precision(17);
      ascii << "ply\nformat ascii 1.0\nelement vertex " << mesh.n_vertices()
            << "\nproperty double x\nproperty double y\nproperty double z\nelement face " << mesh.n_faces()
            << "\nproperty list uchar int vertex_indices\nend_header\n";
      for (auto v : mesh.vertices()) ascii << mesh.point(v)[0] << " " << mesh.point(v)[1] << " " << mesh.point(v)[2] << "\n";
      for (int f = 0; f < int(mesh.n_faces()); ++f) {
        const auto c = corners(mesh, f);
        ascii << "3 " << c[0] << " " << c[1] << " " << c[2] << "\n";
      }
      text = ascii.str();
      write_file(plain, text);
    }
    write_file(marked, "\xEF\xBB\xBF" + text);
    const Mesh a = load_mesh(plain);
    LoadReport report;
    const Mesh b = load_mesh(marked, &report);
    REQUIRE(b.n_vertices() == a.n_vertices());
    REQUIRE(b.n_faces() == a.n_faces());
    bool same = true;
    for (auto v : a.vertices()) same = same && b.point(v) == a.point(v);
    for (int f = 0; f < int(a.n_faces()); ++f) same = same && corners(b, f) == corners(a, f);
    CHECK(same);
    CHECK(report.notes().empty());
  }
  // A binary STL's header is free bytes: one that starts with the mark's
  // bytes is read as binary, all its triangles.
  const std::string binary = "\xEF\xBB\xBF" + stl_binary({{0, 0, 0, 1, 0, 0, 0, 1, 0}, {0, 0, 0, 0, 0, 1, 1, 0, 0}}).substr(3);
  write_file(dir + "/binary.stl", binary);
  const Mesh b = load_mesh(dir + "/binary.stl");
  CHECK(b.n_faces() == 2);
  CHECK(b.n_vertices() == 4);
}

TEST_CASE("an STL file neither ASCII nor laid out as binary is refused, with the counts") {
  // CGAL read such bytes as binary records all the same: a count below the
  // records gave the first records, silently.
  const std::string dir = fresh_dir("io_stl_layout");
  const std::string two = stl_binary({{0, 0, 0, 1, 0, 0, 0, 1, 0}, {0, 0, 0, 0, 0, 1, 1, 0, 0}});
  std::string one_declared = two, none_declared = two;
  one_declared.replace(80, 4, le32(1));
  none_declared.replace(80, 4, le32(0));
  const struct {
    const char* name;
    std::string bytes;
    const char* says;
  } cases[] = {
      {"count_below.stl", one_declared, "its header declares 1 triangle, 134 bytes with the header, but the file has 184"},
      {"count_zero.stl", none_declared, "its header declares 0 triangles, 84 bytes with the header, but the file has 184"},
      {"cut.stl", two.substr(0, 150), "declares 2 triangles, 184 bytes with the header, but the file has 150"},
      {"stray_byte.stl", "x" + std::string("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
                                         "endloop\nendfacet\nendsolid t\n"), "does not start with 'solid'"},
      {"short.stl", "hello", "it has 5 bytes, fewer than the 84"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.name);
    write_file(dir + "/" + c.name, c.bytes);
    const std::string what = load_error(dir + "/" + c.name);
    CHECK(what.find(c.says) != std::string::npos);
  }
  write_file(dir + "/two.stl", two);
  CHECK(load_mesh(dir + "/two.stl").n_faces() == 2);
}

TEST_CASE("PLY triangle strips (tristrips) read as their triangles, in ASCII and binary") {
  // Stanford's plytools and the Digital Michelangelo models store faces as
  // strips: in a b c d ..., triangles (a b c), (c b d), (c d e), ...; -1 ends
  // a strip; a repeated index joins strips (no triangle). CGAL reads none.
  const std::string dir = fresh_dir("io_strips");
  const std::vector<std::array<double, 3>> points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  auto header = [&](const char* format, const char* index_type) {
    std::string h = std::string("ply\nformat ") + format + " 1.0\nelement vertex 4\nproperty double x\n"
                    "property double y\nproperty double z\nelement tristrips 1\nproperty list int " + index_type +
                    " vertex_indices\nend_header\n";
    return h;
  };
  // The tetrahedron as one strip 0 1 2 3 0 1; as two strips (-1 restarts);
  // and as two strips joined by repeated indices (3 3 2 2: four triangles
  // without area, which keep the parity).
  const std::vector<std::int64_t> one = {0, 1, 2, 3, 0, 1};
  const std::vector<std::int64_t> two = {0, 1, 2, 3, -1, 2, 3, 0, 1};
  const std::vector<std::int64_t> joined = {0, 1, 2, 3, 3, 2, 2, 3, 0, 1};
  const std::array<std::array<int, 3>, 4> expected = {{{0, 1, 2}, {2, 1, 3}, {2, 3, 0}, {0, 3, 1}}};
  std::vector<std::pair<std::string, std::string>> files;
  for (const auto* strip : {&one, &two, &joined}) {
    const std::string tag = strip == &one ? "one" : strip == &two ? "two" : "joined";
    std::string ascii = header("ascii", "int");
    for (const auto& p : points) ascii += std::to_string(p[0]) + " " + std::to_string(p[1]) + " " + std::to_string(p[2]) + "\n";
    ascii += std::to_string(strip->size());
    for (const std::int64_t i : *strip) ascii += " " + std::to_string(i);
    files.push_back({tag + "_ascii.ply", ascii + "\n"});
    for (const bool big : {false, true})
      for (const char* type : {"int", "uint"}) {
        std::string b = header(big ? "binary_big_endian" : "binary_little_endian", type);
        for (const auto& p : points)
          for (const double x : p) {
            std::uint64_t u = 0;
            std::memcpy(&u, &x, 8);
            std::string bytes(8, '\0');
            for (int k = 0; k < 8; ++k) bytes[k] = char((u >> (8 * (big ? 7 - k : k))) & 0xff);
            b += bytes;
          }
        b += big ? be32(std::uint32_t(strip->size())) : le32(std::uint32_t(strip->size()));
        for (const std::int64_t i : *strip) b += big ? be32(std::uint32_t(i)) : le32(std::uint32_t(i));  // -1 -> 0xffffffff
        files.push_back({tag + (big ? "_be_" : "_le_") + type + ".ply", b});
      }
  }
  for (const auto& [name, bytes] : files) {
    CAPTURE(name);
    write_file(dir + "/" + name, bytes);
    LoadReport report;
    const Mesh mesh = load_mesh(dir + "/" + name, &report);
    REQUIRE(mesh.n_vertices() == 4);
    REQUIRE(mesh.n_faces() == 4);
    for (int f = 0; f < 4; ++f) CHECK(corners(mesh, f) == expected[f]);
    for (auto e : mesh.edges()) CHECK(!mesh.is_boundary(e));  // closed, one orientation
    CHECK(report.notes().empty());
  }
  std::string bad = header("ascii", "int") + "0 0 0\n1 0 0\n0 1 0\n0 0 1\n4 0 1 -5 2\n";
  write_file(dir + "/negative.ply", bad);
  CHECK(load_error(dir + "/negative.ply").find("'-5' is not a vertex index or -1") != std::string::npos);
  bad = header("ascii", "int") + "0 0 0\n1 0 0\n0 1 0\n0 0 1\n5 0 1 -1 2 3\n";
  write_file(dir + "/short.ply", bad);
  CHECK(load_error(dir + "/short.ply").find("its triangle strips hold no triangle") != std::string::npos);
}

TEST_CASE("PLY face indices of char, uchar, short and ushort read like int, in ASCII and binary") {
  // CGAL reads int and uint index lists only: these were refused ("no
  // vertex_indices list of int or uint"). A face property after the list
  // checks that the widened body keeps the rest of each item.
  const std::string dir = fresh_dir("io_ply_narrow");
  const std::array<std::array<int, 3>, 4> faces = {{{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}}};
  const std::vector<std::array<float, 3>> points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const struct {
    const char* name;
    std::size_t size;
  } types[] = {{"char", 1}, {"uchar", 1}, {"int8", 1}, {"short", 2}, {"ushort", 2}, {"uint16", 2}};
  for (const auto& t : types)
    for (const char* format : {"ascii", "binary_little_endian", "binary_big_endian"}) {
      const bool ascii = std::string(format) == "ascii", big = std::string(format) == "binary_big_endian";
      const std::string name = std::string(t.name) + "_" + format + ".ply";
      CAPTURE(name);
      std::string f = std::string("ply\nformat ") + format + " 1.0\nelement vertex 4\nproperty float x\n"
                      "property float y\nproperty float z\nelement face 4\nproperty list ushort " + t.name +
                      " vertex_indices\nproperty uchar red\nend_header\n";
      for (const auto& p : points)
        for (const float x : p) {
          if (ascii) {
            f += std::to_string(x) + " ";
          } else {
            std::uint32_t u = 0;
            std::memcpy(&u, &x, 4);
            f += int_bytes(u, 4, big);
          }
        }
      for (const auto& face : faces) {
        f += ascii ? "3" : int_bytes(3, 2, big);
        for (const int i : face) f += ascii ? " " + std::to_string(i) : int_bytes(std::uint64_t(i), t.size, big);
        f += ascii ? " 200\n" : int_bytes(200, 1, big);
      }
      write_file(dir + "/" + name, f);
      LoadReport report;
      const Mesh mesh = load_mesh(dir + "/" + name, &report);
      REQUIRE(mesh.n_vertices() == 4);
      REQUIRE(mesh.n_faces() == 4);
      for (int k = 0; k < 4; ++k) CHECK(corners(mesh, k) == faces[k]);
      for (auto v : mesh.vertices())
        for (int c = 0; c < 3; ++c) CHECK(mesh.point(v)[c] == double(points[v.idx()][c]));
      CHECK(report.notes().empty());
    }
  // A signed index keeps its sign (-1 is no vertex), an unsigned one its value.
  for (const auto& [type, value, says] :
       {std::tuple{"char", std::uint64_t(0xff), "refers to vertex -1,"},
        std::tuple{"ushort", std::uint64_t(0xffff), "refers to vertex 65535,"}}) {
    CAPTURE(type);
    std::string f = std::string("ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n"
                                "property float y\nproperty float z\nelement face 1\nproperty list uchar ") +
                    type + " vertex_indices\nend_header\n" + std::string(48, '\0') + int_bytes(3, 1, false) +
                    int_bytes(0, std::strcmp(type, "char") == 0 ? 1 : 2, false) +
                    int_bytes(1, std::strcmp(type, "char") == 0 ? 1 : 2, false) +
                    int_bytes(value, std::strcmp(type, "char") == 0 ? 1 : 2, false);
    write_file(dir + "/bad.ply", f);
    const std::string what = load_error(dir + "/bad.ply");
    CHECK(what.find(says) != std::string::npos);
  }
}

TEST_CASE("PLY integer coordinates read exactly, in ASCII and binary, every integer type") {
  // CGAL reads float and double coordinates only (it crashed on others):
  // such files were refused. Each type's extremes and a negative value, with
  // a property between the coordinates that is not converted.
  const std::string dir = fresh_dir("io_ply_int_coords");
  const struct {
    const char* name;
    std::size_t size;
    std::int64_t lo, hi;
  } types[] = {{"char", 1, -128, 127},           {"uchar", 1, 0, 255},
               {"short", 2, -32768, 32767},      {"uint16", 2, 0, 65535},
               {"int", 4, -2147483648LL, 2147483647LL}, {"uint", 4, 0, 4294967295LL}};
  for (const auto& t : types)
    for (const char* format : {"ascii", "binary_little_endian", "binary_big_endian"}) {
      const bool ascii = std::string(format) == "ascii", big = std::string(format) == "binary_big_endian";
      const std::string name = std::string(t.name) + "_" + format + ".ply";
      CAPTURE(name);
      const std::int64_t mid = t.lo < 0 ? -1 : 1;
      const std::vector<std::array<std::int64_t, 3>> p = {{t.lo, 0, 0}, {t.hi, 0, mid}, {0, t.hi, 0}, {0, mid, t.hi}};
      std::string f = std::string("ply\nformat ") + format + " 1.0\nelement vertex 4\nproperty " + t.name +
                      " x\nproperty " + t.name + " y\nproperty uchar flag\nproperty " + t.name +
                      " z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n";
      for (const auto& q : p) {
        for (int c = 0; c < 3; ++c) {
          if (c == 2) f += ascii ? "7 " : int_bytes(7, 1, big);
          f += ascii ? std::to_string(q[c]) + " " : int_bytes(std::uint64_t(q[c]), t.size, big);
        }
        if (ascii) f += "\n";
      }
      const int faces[4][3] = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
      for (const auto& face : faces) {
        f += ascii ? "3" : int_bytes(3, 1, big);
        for (const int i : face) f += ascii ? " " + std::to_string(i) : int_bytes(std::uint64_t(i), 4, big);
        if (ascii) f += "\n";
      }
      write_file(dir + "/" + name, f);
      const Mesh mesh = load_mesh(dir + "/" + name);
      REQUIRE(mesh.n_vertices() == 4);
      REQUIRE(mesh.n_faces() == 4);
      for (auto v : mesh.vertices())
        for (int c = 0; c < 3; ++c) CHECK(mesh.point(v)[c] == double(p[v.idx()][c]));
      for (int k = 0; k < 4; ++k) CHECK(corners(mesh, k) == std::array<int, 3>{faces[k][0], faces[k][1], faces[k][2]});
    }
  // A list is no coordinate.
  write_file(dir + "/list.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty list uchar float x\nproperty float y\n"
                                "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                                "1 0 0 0\n1 1 0 0\n1 0 1 0\n3 0 1 2\n");
  CHECK(load_error(dir + "/list.ply").find("PLY vertex property 'x' is a list, not a number") != std::string::npos);
  // An integer property written as a decimal is refused with its item (it
  // was "CGAL could not parse it as PLY").
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                           "property float z\nproperty uchar flag\nelement face 1\n"
                           "property list uchar int vertex_indices\nend_header\n";
  write_file(dir + "/decimal_index.ply", head + "0 0 0 1\n1 0 0 1\n0 1 0 1\n3 0 1.0 2\n");
  CHECK(load_error(dir + "/decimal_index.ply").find("PLY element 'face' item 0: '1.0' is not an integer") !=
        std::string::npos);
  write_file(dir + "/decimal_flag.ply", head + "0 0 0 1\n1 0 0 1.5\n0 1 0 1\n3 0 1 2\n");
  CHECK(load_error(dir + "/decimal_flag.ply").find("PLY element 'vertex' item 1: '1.5' is not an integer") !=
        std::string::npos);
}

TEST_CASE("ASCII PLY: unused properties that CGAL cannot read are read as 0; words that are no number are refused") {
  // MeshLab writes a quality of 'nan' where a filter has no value; CGAL's
  // stream input fails on it, and on 'inf' and on a float beyond its range,
  // so such files were refused as "CGAL could not parse it as PLY".
  const std::string dir = fresh_dir("io_ply_unused");
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                           "property float z\nproperty float quality\nproperty double weight\nelement face 4\n"
                           "property list uchar int vertex_indices\nproperty list uchar float texcoord\nend_header\n";
  const std::string faces = "3 0 2 1 0\n3 0 1 3 2 0.5 nan\n3 1 2 3 0\n3 0 3 2 0\n";
  write_file(dir + "/special.ply", head + "0 0 0 nan 1\n1 0 0 -inf 1e999\n0 1 0 1e39 2\n0 0 1 3.5 4\n" + faces);
  LoadReport report;
  const Mesh mesh = load_mesh(dir + "/special.ply", &report);
  REQUIRE(mesh.n_vertices() == 4);
  REQUIRE(mesh.n_faces() == 4);
  CHECK(mesh.point(mesh.vertex_handle(2)) == Mesh::Point(0, 1, 0));
  CHECK(mesh.point(mesh.vertex_handle(3)) == Mesh::Point(0, 0, 1));
  // nan, -inf, 1e999 (a double's overflow), 1e39 (a float's) and the texcoord's nan.
  CHECK(report.zeroed_values == 5);
  CHECK(report.zeroed_value == "nan");
  CHECK(report.zeroed_property == "quality");
  const auto notes = report.notes();
  CHECK(std::any_of(notes.begin(), notes.end(), [](const std::string& n) {
    return n.find("read 5 values of properties the metric does not use as 0 ('nan' of property 'quality' first)") !=
           std::string::npos;
  }));
  // The same mesh as with finite values there.
  write_file(dir + "/finite.ply", head + "0 0 0 0 1\n1 0 0 0 0\n0 1 0 0 2\n0 0 1 3.5 4\n" +
                                      "3 0 2 1 0\n3 0 1 3 2 0.5 0\n3 1 2 3 0\n3 0 3 2 0\n");
  LoadReport plain;
  const Mesh same = load_mesh(dir + "/finite.ply", &plain);
  CHECK(plain.zeroed_values == 0);
  for (int v = 0; v < 4; ++v) CHECK(same.point(same.vertex_handle(v)) == mesh.point(mesh.vertex_handle(v)));
  for (int f = 0; f < 4; ++f) CHECK(corners(same, f) == corners(mesh, f));
  // A float's largest value and an underflow are read by CGAL: nothing to say.
  write_file(dir + "/range.ply", head + "0 0 0 3.4e38 1e-400\n1 0 0 1e-50 1\n0 1 0 1 2\n0 0 1 3.5 4\n" + faces);
  LoadReport range;
  load_mesh(dir + "/range.ply", &range);
  CHECK(range.zeroed_values == 1);  // the texcoord's nan only
  // A word that is no number at all is a broken file, refused with its item.
  write_file(dir + "/word.ply", head + "0 0 0 abc 1\n1 0 0 1 1\n0 1 0 1 2\n0 0 1 3.5 4\n" + faces);
  CHECK(load_error(dir + "/word.ply").find("PLY element 'vertex' item 0: 'abc' is not a number") != std::string::npos);
  write_file(dir + "/hex.ply", head + "0 0 0 1 1\n1 0 0 1 1\n0 1 0 1 2\n0 0 1 3.5 4\n" +
                                   "3 0 2 1 0\n3 0 1 3 1 0x1p0\n3 1 2 3 0\n3 0 3 2 0\n");
  CHECK(load_error(dir + "/hex.ply").find("PLY element 'face' item 1: '0x1p0' is not a number") != std::string::npos);
  // Integers beyond what CGAL reads as their type (char and uchar through an
  // int; short; an unsigned type wraps a '-', as strtoul does): read as 0 in
  // a property the metric does not use, refused as a vertex in a face.
  const std::string ints = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                           "property float z\nproperty short s\nproperty uchar c\nproperty uint u\nelement face 4\n"
                           "property list uchar int vertex_indices\nend_header\n";
  const std::string ifaces = "3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n";
  write_file(dir + "/ints.ply", ints + "0 0 0 32767 300 -1\n1 0 0 -32768 -300 4294967295\n0 1 0 0 0 0\n0 0 1 0 0 0\n" +
                                    ifaces);
  LoadReport fits;
  load_mesh(dir + "/ints.ply", &fits);
  CHECK(fits.zeroed_values == 0);
  write_file(dir + "/big_ints.ply", ints + "0 0 0 32768 2147483648 -4294967296\n1 0 0 0 0 0\n0 1 0 0 0 0\n0 0 1 0 0 0\n" +
                                        ifaces);
  LoadReport big;
  CHECK(load_mesh(dir + "/big_ints.ply", &big).n_faces() == 4);
  CHECK(big.zeroed_values == 3);
  CHECK(big.zeroed_value == "32768");
  CHECK(big.zeroed_property == "s");
  write_file(dir + "/big_index.ply", ints + "0 0 0 0 0 0\n1 0 0 0 0 0\n0 1 0 0 0 0\n0 0 1 0 0 0\n" +
                                         "3 0 2 1\n3 0 1 99999999999\n3 1 2 3\n3 0 3 2\n");
  CHECK(load_error(dir + "/big_index.ply").find("face 1 refers to vertex 99999999999, but the file has 4 vertices") !=
        std::string::npos);
  // A coordinate is never replaced: beyond a float's range, it is refused.
  write_file(dir + "/coordinate.ply", head + "0 0 0 1 1\n1e39 0 0 1 1\n0 1 0 1 2\n0 0 1 3.5 4\n" + faces);
  CHECK(load_error(dir + "/coordinate.ply").find("vertex 1 has a coordinate '1e39' beyond the range of its type float") !=
        std::string::npos);
}

TEST_CASE("ASCII STL: what CGAL refuses or misreads is refused with its facet and line") {
  // CGAL skips words it does not know inside a facet, so "vertex 0 0 0x1p0"
  // read as (0, 0, 0) and then skipped "x1p0": the last facet below lost its
  // vertex (0, 0, 1) and was dropped, and the tetrahedron scored MSDM2 0.336
  // against itself. The others were refused as "CGAL could not parse it".
  const std::string dir = fresh_dir("io_stl_ascii");
  auto facet = [](const char* a, const char* b, const char* c) {
    return std::string("facet normal 0 0 0\nouter loop\nvertex ") + a + "\nvertex " + b + "\nvertex " + c +
           "\nendloop\nendfacet\n";
  };
  const std::string f0 = facet("0 0 0", "0 1 0", "1 0 0"), f1 = facet("0 0 0", "1 0 0", "0 0 1"),
                    f2 = facet("1 0 0", "0 1 0", "0 0 1");
  const struct {
    const char* name;
    std::string text;
    const char* says;
  } cases[] = {
      {"hex.stl", "solid t\n" + f0 + f1 + f2 + facet("0 0 0", "0 0 0x1p0", "0 1 0") + "endsolid t\n",
       "facet 3 (line 26): '0x1p0' is not a number"},
      {"nan.stl", "solid t\n" + f0 + facet("0 0 0", "1 0 nan", "0 0 1") + "endsolid t\n",
       "facet 1 (line 12) has a non-finite coordinate 'nan'"},
      {"quad.stl", "solid t\n" + f0 + "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\n"
                                     "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n",
       "facet 1 (line 14) has more than 3 vertices; STL facets are triangles"},
      {"two.stl", "solid t\n" + f0 + "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\n",
       "facet 1 (line 14) has 2 vertices; STL facets are triangles"},
      {"cut.stl", "solid t\n" + f0 + "facet normal 0 0 1\nouter loop\nvertex 0 0 0\n", "truncated: facet 1"},
      {"no_end.stl", "solid t\n" + f0 + f1, "truncated: no 'endsolid' after 2 facets"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.name);
    write_file(dir + "/" + c.name, c.text);
    CHECK(load_error(dir + "/" + c.name).find(c.says) != std::string::npos);
  }
  // What CGAL reads stays read: a facet without "normal", extra words, two
  // solids one after the other.
  write_file(dir + "/lenient.stl", "solid a\nfacet\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 1 0 0\nendloop\n"
                                   "endfacet\n" + f1 + "endsolid a\nsolid b\n" + f2 + "endsolid b\n");
  const Mesh m = load_mesh(dir + "/lenient.stl");
  CHECK(m.n_faces() == 3);
  CHECK(m.n_vertices() == 4);
}

TEST_CASE("classic Mac OS line ends (a lone '\\r') read as line ends, and a binary body is left as it is") {
  // Such files read as one line: "has no faces" (OBJ), "truncated" (OFF, PLY).
  const std::string dir = fresh_dir("io_mac_line_ends");
  auto mac = [](std::string text) {
    std::replace(text.begin(), text.end(), '\n', '\r');
    return text;
  };
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n";
  const std::string faces = "3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n";
  const std::vector<std::pair<std::string, std::string>> text_files = {
      {"t.obj", "# tetrahedron\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n"},
      {"t.off", "OFF\n# tetrahedron\n4 4 0\n" + body + faces},
      {"t.ply", ply_ascii_header(4, 4) + body + faces},
      {"t.stl", "solid t\nfacet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 1 0 0\nendloop\nendfacet\n"
                "facet normal 0 -1 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 0 1\nendloop\nendfacet\n"
                "facet normal 1 1 1\nouter loop\nvertex 1 0 0\nvertex 0 1 0\nvertex 0 0 1\nendloop\nendfacet\n"
                "facet normal -1 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 1\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n"}};
  for (const auto& [name, text] : text_files) {
    CAPTURE(name);
    write_file(dir + "/lf_" + name, text);
    write_file(dir + "/cr_" + name, mac(text));
    const Mesh a = load_mesh(dir + "/lf_" + name), b = load_mesh(dir + "/cr_" + name);
    REQUIRE(b.n_vertices() == a.n_vertices());
    REQUIRE(b.n_faces() == 4);
    for (int f = 0; f < 4; ++f) CHECK(corners(b, f) == corners(a, f));
    for (auto v : a.vertices()) CHECK(b.point(v) == a.point(v));
  }
  // Binary PLY and OFF with a Mac header: a coordinate whose bytes hold 0x0d
  // (the float 0x3f80000d) must stay as written.
  float odd = 0;
  const std::uint32_t odd_bits = 0x3f80000du;
  std::memcpy(&odd, &odd_bits, 4);
  std::string ply = mac("ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                        "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n");
  std::string off = mac("OFF BINARY\n") + be32(4) + be32(4) + be32(0);
  const float p[4][3] = {{0, 0, 0}, {odd, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const int f[4][3] = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  for (const auto& q : p)
    for (const float x : q) {
      std::uint32_t u = 0;
      std::memcpy(&u, &x, 4);
      ply += le32(u);
      off += be_float(x);
    }
  for (const auto& t : f) {
    ply += std::string(1, '\3') + le32(std::uint32_t(t[0])) + le32(std::uint32_t(t[1])) + le32(std::uint32_t(t[2]));
    off += be32(3) + be32(t[0]) + be32(t[1]) + be32(t[2]) + be32(0);
  }
  for (const auto& [name, bytes] : {std::pair{"/b.ply", ply}, std::pair{"/b.off", off}}) {
    CAPTURE(name);
    write_file(dir + name, bytes);
    const Mesh mesh = load_mesh(dir + name);
    REQUIRE(mesh.n_faces() == 4);
    CHECK(mesh.point(Mesh::VertexHandle(1))[0] == double(odd));
    for (int k = 0; k < 4; ++k) CHECK(corners(mesh, k) == std::array<int, 3>{f[k][0], f[k][1], f[k][2]});
  }
}

TEST_CASE("an OFF counts line without the edge count reads as with 0, where the file reads no other way") {
  // "4 4" alone: the edge count was taken from the first vertex line, and the
  // file refused as "vertex 0 has 2 numbers". MeshLab reads it.
  const std::string dir = fresh_dir("io_off_two_counts");
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n";
  write_file(dir + "/three.off", "OFF\n4 4 0\n" + body);
  write_file(dir + "/two.off", "OFF\n4 4\n" + body);
  write_file(dir + "/two_comment.off", "OFF\n4 4 # vertices, faces\n" + body);
  write_file(dir + "/next_line.off", "OFF\n4 4\n6\n" + body);  // the edge count on a line of its own: read as it is
  const Mesh expected = load_mesh(dir + "/three.off");
  for (const char* name : {"/two.off", "/two_comment.off", "/next_line.off"}) {
    CAPTURE(name);
    const Mesh m = load_mesh(dir + name);
    REQUIRE(m.n_vertices() == 4);
    REQUIRE(m.n_faces() == 4);
    for (auto v : m.vertices()) CHECK(m.point(v) == expected.point(v));
    for (int f = 0; f < 4; ++f) CHECK(corners(m, f) == corners(expected, f));
  }
  // Read neither way: the first reading's message.
  write_file(dir + "/neither.off", "OFF\n4 4\n0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n");
  CHECK(load_error(dir + "/neither.off").find("vertex 0 has 1 number, expected 3") != std::string::npos);
}

TEST_CASE("an ASCII STL with its keywords in capitals reads as the lower-case file does") {
  // Some CAD exporters write "SOLID", "FACET NORMAL", "OUTER LOOP", "VERTEX";
  // CGAL's reader knew lower case only and took such a file for binary.
  const std::string dir = fresh_dir("io_stl_case");
  const Mesh mesh = test::add_noise(test::make_sphere(1.0, 2), 1e-3, 3);
  save_mesh(dir + "/lower.stl", mesh);
  const std::string text = test::slurp(dir + "/lower.stl");
  REQUIRE(text.rfind("solid", 0) == 0);
  std::string upper = text, capitalised = text;
  for (char& c : upper) c = char(std::toupper(static_cast<unsigned char>(c)));  // 1.5e-3 -> 1.5E-3 too
  for (const char* word : {"solid", "facet", "normal", "outer", "loop", "vertex", "endloop", "endfacet", "endsolid"})
    for (std::size_t at = capitalised.find(word); at != std::string::npos; at = capitalised.find(word, at + 1))
      capitalised[at] = char(std::toupper(static_cast<unsigned char>(capitalised[at])));  // "Facet", "endFacet" ...
  write_file(dir + "/upper.stl", upper);
  write_file(dir + "/capitalised.stl", capitalised);
  const Mesh expected = load_mesh(dir + "/lower.stl");
  for (const char* name : {"/upper.stl", "/capitalised.stl"}) {
    CAPTURE(name);
    const Mesh back = load_mesh(dir + name);
    REQUIRE(back.n_vertices() == expected.n_vertices());
    REQUIRE(back.n_faces() == expected.n_faces());
    bool same = true;
    for (auto v : expected.vertices()) same = same && back.point(v) == expected.point(v);
    for (int f = 0; f < int(expected.n_faces()); ++f) same = same && corners(back, f) == corners(expected, f);
    CHECK(same);
  }
}

TEST_CASE("saved files print 17 significant digits") {
  Mesh mesh;
  auto a = mesh.add_vertex(Mesh::Point(0.1, 1.0 / 3.0, 0.2));
  auto b = mesh.add_vertex(Mesh::Point(1, 0, 0));
  auto c = mesh.add_vertex(Mesh::Point(0, 1, 0));
  mesh.add_face(a, b, c);
  const std::string path = test::temp_path("io_digits.off");
  save_mesh(path, mesh);
  const std::string text = read_file(path);
  CHECK(text.find("0.10000000000000001 0.33333333333333331 0.20000000000000001") != std::string::npos);
}

TEST_CASE("vertices and faces keep the file's order") {
  const std::string path = test::temp_path("io_order.off");
  // Vertices listed out of any geometric order; faces in a scrambled order.
  write_file(path,
             "OFF\n# comment line\n5 4 0\n"
             "0.5 0.5 1\n"
             "1 1 0\n"
             "0 0 0\n"
             "1 0 0\n"
             "0 1 0\n"
             "3 2 3 0\n"
             "3 4 2 0\n"
             "3 3 1 0\n"
             "3 1 4 0\n");
  const Mesh mesh = load_mesh(path);
  REQUIRE(mesh.n_vertices() == 5);
  REQUIRE(mesh.n_faces() == 4);
  CHECK(mesh.point(Mesh::VertexHandle(0)) == Mesh::Point(0.5, 0.5, 1));
  CHECK(mesh.point(Mesh::VertexHandle(1)) == Mesh::Point(1, 1, 0));
  CHECK(mesh.point(Mesh::VertexHandle(2)) == Mesh::Point(0, 0, 0));
  CHECK(mesh.point(Mesh::VertexHandle(4)) == Mesh::Point(0, 1, 0));
  CHECK(corners(mesh, 0) == std::array<int, 3>{2, 3, 0});
  CHECK(corners(mesh, 1) == std::array<int, 3>{4, 2, 0});
  CHECK(corners(mesh, 2) == std::array<int, 3>{3, 1, 0});
  CHECK(corners(mesh, 3) == std::array<int, 3>{1, 4, 0});
}

TEST_CASE("binary PLY with float coordinates (like the Stanford scans) reads the floats exactly") {
  const float xs[4][3] = {{0.1f, 0.2f, 0.3f}, {1.1f, 0.2f, 0.3f}, {0.1f, 1.3f, 0.3f}, {0.1f, 0.2f, 1.7f}};
  std::string header =
      "ply\nformat binary_little_endian 1.0\ncomment scanned\nobj_info whatever\nelement vertex 4\n"
      "property float x\nproperty float y\nproperty float z\nproperty float confidence\nproperty float intensity\n"
      "element face 4\nproperty list uchar int vertex_indices\nend_header\n";
  std::string body;
  for (const auto& p : xs) {
    for (float x : p) body += raw(x);
    body += raw(0.5f) + raw(0.25f);
  }
  const int faces[4][3] = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  for (const auto& f : faces) {
    body += '\3';
    for (int i : f) body += raw(std::int32_t(i));
  }
  const std::string path = test::temp_path("io_float.ply");
  write_file(path, header + body);
  const Mesh mesh = load_mesh(path);
  REQUIRE(mesh.n_vertices() == 4);
  REQUIRE(mesh.n_faces() == 4);
  for (int v = 0; v < 4; ++v)
    for (int k = 0; k < 3; ++k) CHECK(mesh.point(Mesh::VertexHandle(v))[k] == double(xs[v][k]));
}

TEST_CASE("OFF variants: comments, colours, inline counts, binary") {
  const std::string dir = fresh_dir("io_off_variants");
  write_file(dir + "/c.off",
             "COFF\n4 4 6\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n0 0 1 9 9 9 255\n"
             "3 0 2 1 10 10 10\n3 0 1 3\n3 1 2 3\n3 0 3 2\n");
  CHECK(load_mesh(dir + "/c.off").n_faces() == 4);
  write_file(dir + "/inline.off",
             "OFF 4 4 0\n0 0 0\n1 0 0 # a comment\n0 1 0\n0 0 1\n\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2");
  CHECK(load_mesh(dir + "/inline.off").n_faces() == 4);
  write_file(dir + "/comment.off", std::string(tetra_off).replace(8, 1, "0# counts"));
  CHECK(load_mesh(dir + "/comment.off").n_faces() == 4);

  // Binary OFF: big-endian counts and float32 coordinates; every face is
  // followed by a colour count (CGAL 5.5 would misread this file).
  const float p[4][3] = {{0.1f, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1.3f}};
  const int f[4][3] = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  std::string head = "OFF BINARY\n" + be32(4) + be32(4) + be32(6);
  for (const auto& q : p)
    for (float x : q) head += be_float(x);
  std::string with_colour = head, without_colour = head;
  for (const auto& t : f) {
    with_colour += be32(3) + be32(t[0]) + be32(t[1]) + be32(t[2]) + be32(0);
    without_colour += be32(3) + be32(t[0]) + be32(t[1]) + be32(t[2]);
  }
  for (const auto& [name, bytes] : {std::pair{"/b1.off", with_colour}, std::pair{"/b2.off", without_colour}}) {
    write_file(dir + name, bytes);
    const Mesh mesh = load_mesh(dir + name);
    REQUIRE(mesh.n_faces() == 4);
    CHECK(mesh.point(Mesh::VertexHandle(0))[0] == double(0.1f));
    CHECK(mesh.point(Mesh::VertexHandle(3))[2] == double(1.3f));
    CHECK(corners(mesh, 2) == std::array<int, 3>{1, 2, 3});
  }
  write_file(dir + "/bt.off", with_colour.substr(0, with_colour.size() - 6));
  load_error(dir + "/bt.off");
}

TEST_CASE("OBJ with normals, texture coordinates, groups, polylines, tabs and negative indices") {
  const std::string path = test::temp_path("io_rich.obj");
  write_file(path,
             "# exported\nmtllib a.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
             "vn 0 0 1\nvt 0 0\ng group\nusemtl m\ns off\n"
             "f 1/1/1 3/1/1 2/1/1\nf 1//1 2//1 4//1\nl 1 2\nf -3 -2 -1\r\nf\t1\t4\t3\n");
  const Mesh mesh = load_mesh(path);
  REQUIRE(mesh.n_faces() == 4);
  CHECK(corners(mesh, 0) == std::array<int, 3>{0, 2, 1});
  CHECK(corners(mesh, 1) == std::array<int, 3>{0, 1, 3});
  CHECK(corners(mesh, 2) == std::array<int, 3>{1, 2, 3});
  CHECK(corners(mesh, 3) == std::array<int, 3>{0, 3, 2});  // tab-separated (CGAL alone keeps only "1")
}

TEST_CASE("OBJ: comments after a statement, and statements continued on the next line with a backslash") {
  // Before: "f 1 2 4 # side" was refused ("'#' is not a vertex index"), and a
  // face continued with '\' too ("'\' is not a vertex index").
  const std::string plain = test::temp_path("io_obj_plain.obj"), rich = test::temp_path("io_obj_comments.obj");
  write_file(plain, "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n");
  write_file(rich,
             "v 0 0 0 # origin\nv 1 0 0#x\nv 0 \\\n 1 0\nv 0 0 1\n"
             "f 1 3 2 # base\nf 1 2 \\\r\n4\nf 2 \\  \n3 \\\n4\n# a comment ending in a backslash \\\nf 1 4 3\n");
  const Mesh a = load_mesh(plain), b = load_mesh(rich);
  REQUIRE(b.n_vertices() == 4);
  REQUIRE(b.n_faces() == 4);
  for (int f = 0; f < 4; ++f) CHECK(corners(b, f) == corners(a, f));
  for (auto v : a.vertices()) CHECK(b.point(v) == a.point(v));
  // Line numbers in messages are those of the statement's first line.
  const std::string bad = test::temp_path("io_obj_continued_bad.obj");
  write_file(bad, "v 0 0 0\nv 1 0 \\\n0\nv 0 1 0\nf 1 2 \\\n3 x\n");
  try {
    load_mesh(bad);
    FAIL("loaded");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("face 0 (line 5): 'x' is not a vertex index") != std::string::npos);
  }
}

TEST_CASE("OBJ: a vertex weight w is read as x y z and said when it is not 1; seven numbers are a colour") {
  const std::string dir = fresh_dir("io_obj_weight");
  const std::string faces = "f 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n";
  write_file(dir + "/w.obj", "v 0 0 0 1\nv 1 0 0 2\nv 0 1 0\nv 0 0 1 0.5\n" + faces);
  LoadReport report;
  const Mesh mesh = load_mesh(dir + "/w.obj", &report);
  REQUIRE(mesh.n_vertices() == 4);
  CHECK(mesh.point(mesh.vertex_handle(1)) == Mesh::Point(1, 0, 0));  // not divided by 2
  CHECK(mesh.point(mesh.vertex_handle(3)) == Mesh::Point(0, 0, 1));
  CHECK(report.weighted_vertices == 2);  // w = 1 says nothing
  CHECK(report.first_weighted_vertex == 1);
  CHECK(report.first_weight == "2");
  const auto notes = report.notes();
  CHECK(std::any_of(notes.begin(), notes.end(), [](const std::string& n) {
    return n.find("ignored the weight w of 2 vertices ('2' at vertex 1 first)") != std::string::npos;
  }));
  // x y z r g b, as MeshLab and others write vertex colours: no weight.
  write_file(dir + "/rgb.obj", "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nv 0 0 1 1 1 1\n" + faces);
  LoadReport colours;
  load_mesh(dir + "/rgb.obj", &colours);
  CHECK(colours.weighted_vertices == 0);
  CHECK(colours.notes().empty());
}

TEST_CASE("hexadecimal numbers are refused, not read as the 0 before their 'x'") {
  // strtod reads "0x1p0" as 1, CGAL's stream input as 0: the OBJ below
  // loaded with its last vertex at the origin ("1 vertex at the position of
  // an earlier vertex").
  const std::string dir = fresh_dir("io_hex");
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n0 0 0x1p0\n";
  write_file(dir + "/h.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 0x1p0\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n");
  write_file(dir + "/h.off", "OFF\n4 4 0\n" + body + "3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n");
  write_file(dir + "/h.ply", ply_ascii_header(4, 4) + body + "3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n");
  write_file(dir + "/f.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 0x2\n");
  for (const char* name : {"/h.obj", "/h.off", "/h.ply", "/f.off"}) {
    CAPTURE(name);
    try {
      load_mesh(dir + name);
      FAIL("loaded");
    } catch (const Error& e) {
      const std::string m = e.what();
      CHECK(m.find(std::string(name) == "/f.off" ? "'0x2' is not a vertex index" : "'0x1p0' is not a number") !=
            std::string::npos);
    }
  }
}

// ---------------------------------------------------------------- repairs and counts

TEST_CASE("polygons are fan-triangulated, counted, and keep their geometry") {
  // A unit square and a regular pentagon of circumradius 1.
  std::vector<std::array<double, 3>> p = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  for (int k = 0; k < 5; ++k) p.push_back({std::cos(2 * M_PI * k / 5), std::sin(2 * M_PI * k / 5), 1.0});
  const double pentagon = 2.5 * std::sin(2 * M_PI / 5);

  auto number = [](double x) {
    std::ostringstream s;
    s.precision(17);
    s << x;
    return s.str();
  };
  std::string off = "OFF\n9 2 0\n", obj, ply = ply_ascii_header(9, 2);
  for (const auto& q : p) {
    const std::string line = number(q[0]) + " " + number(q[1]) + " " + number(q[2]);
    off += line + "\n";
    ply += line + "\n";
    obj += "v " + line + "\n";
  }
  off += "4 0 1 2 3\n5 4 5 6 7 8\n";
  ply += "4 0 1 2 3\n5 4 5 6 7 8\n";
  obj += "f 1 2 3 4\nf 5 6 7 8 9\n";

  const std::string dir = fresh_dir("io_polygons");
  for (const auto& [name, text] : {std::pair{"/p.off", off}, std::pair{"/p.obj", obj}, std::pair{"/p.ply", ply}}) {
    CAPTURE(name);
    write_file(dir + name, text);
    LoadReport report;
    const Mesh mesh = load_mesh(dir + name, &report);
    CHECK(report.file_faces == 2);
    CHECK(report.triangulated_polygons == 2);
    REQUIRE(mesh.n_faces() == 5);
    CHECK(mesh.n_vertices() == 9);
    // Fans from the first corner, in file order.
    CHECK(corners(mesh, 0) == std::array<int, 3>{0, 1, 2});
    CHECK(corners(mesh, 1) == std::array<int, 3>{0, 2, 3});
    CHECK(corners(mesh, 2) == std::array<int, 3>{4, 5, 6});
    CHECK(corners(mesh, 4) == std::array<int, 3>{4, 7, 8});
    CHECK(face_area(mesh, 0) + face_area(mesh, 1) == doctest::Approx(1.0).epsilon(1e-14));
    CHECK(face_area(mesh, 2) + face_area(mesh, 3) + face_area(mesh, 4) == doctest::Approx(pentagon).epsilon(1e-14));
    bool in_place = true;
    for (int v = 0; v < 9; ++v)
      for (int k = 0; k < 3; ++k)
        in_place = in_place && mesh.point(Mesh::VertexHandle(v))[k] == std::stod(number(p[v][k]));
    CHECK(in_place);
    REQUIRE(report.notes().size() == 1);
    CHECK(report.notes()[0] == "triangulated 2 polygons into triangles");
  }
}

TEST_CASE("concave polygons are cut at their ears: triangles that cover the polygon once, all facing its way") {
  // A fan from a corner that does not see the whole outline makes triangles
  // that face the other way and overlap (the dart below, fanned from corner
  // 0, gives (0,0) (0,2) (1,1): clockwise). The expectation is independent of
  // the triangulation: the shoelace area of the outline, and every
  // triangle's signed area in the polygon's plane positive.
  using Outline = std::vector<std::array<double, 3>>;
  std::vector<Outline> polygons;
  polygons.push_back({{0, 0, 0}, {3, 1, 0}, {0, 2, 0}, {1, 1, 0}});  // a dart, reflex at its last corner
  Outline comb = {{5, 3, 0}, {4, 3, 0}, {4, 1, 0}, {3, 1, 0}, {3, 3, 0}, {2, 3, 0},
                  {2, 1, 0}, {1, 1, 0}, {1, 3, 0}, {0, 3, 0}, {0, 0, 0}, {5, 0, 0}};
  polygons.push_back(comb);  // not star-shaped from any corner
  Outline bent = comb;
  for (auto& q : bent) q[2] = 0.05 * q[0] * q[1];  // and not planar
  polygons.push_back(bent);
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int k = 0; k < 40; ++k) {  // random star-shaped outlines, started anywhere
    const int n = 4 + int(rng() % 40);
    std::vector<double> angle(n);
    for (double& a : angle) a = 2 * M_PI * unit(rng);
    std::sort(angle.begin(), angle.end());
    Outline o;
    for (int i = 0; i < n; ++i) {
      const double r = 0.2 + unit(rng);
      o.push_back({r * std::cos(angle[i]), r * std::sin(angle[i]), 0.0});
    }
    std::rotate(o.begin(), o.begin() + rng() % n, o.end());
    if (k % 2) std::reverse(o.begin(), o.end());  // clockwise too
    polygons.push_back(o);
  }
  int concave = 0;
  for (std::size_t i = 0; i < polygons.size(); ++i) {
    CAPTURE(i);
    const Outline& o = polygons[i];
    const std::size_t n = o.size();
    std::ostringstream obj;
    obj.precision(17);
    for (const auto& q : o) obj << "v " << q[0] << " " << q[1] << " " << q[2] << "\n";
    obj << "f";
    for (std::size_t k = 1; k <= n; ++k) obj << " " << k;
    obj << "\n";
    const std::string path = test::temp_path("io_concave.obj");
    write_file(path, obj.str());
    LoadReport report;
    const Mesh mesh = load_mesh(path, &report);
    REQUIRE(mesh.n_faces() == n - 2);
    CHECK(report.triangulated_polygons == 1);
    CHECK(report.folded_fan_polygons == 0);
    concave += report.ear_cut_polygons == 1;
    // Signed areas in the xy plane (every outline here faces +z or -z).
    auto signed_xy = [](const std::array<double, 3>& a, const std::array<double, 3>& b, const std::array<double, 3>& c) {
      return 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
    };
    double shoelace = 0;
    for (std::size_t k = 0; k < n; ++k) shoelace += signed_xy({0, 0, 0}, o[k], o[(k + 1) % n]);
    const double way = shoelace > 0 ? 1.0 : -1.0;
    double sum = 0, smallest = std::numeric_limits<double>::infinity();
    for (int f = 0; f < int(mesh.n_faces()); ++f) {
      const auto c = corners(mesh, f);
      std::array<std::array<double, 3>, 3> t;
      for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 3; ++j) t[k][j] = mesh.point(Mesh::VertexHandle(c[k]))[j];
      const double a = way * signed_xy(t[0], t[1], t[2]);
      sum += a;
      smallest = std::min(smallest, a);
    }
    CHECK(sum == doctest::Approx(std::abs(shoelace)).epsilon(1e-12));
    CHECK(smallest > 0.0);
  }
  CHECK(concave > 20);  // most random outlines fold their fan: the ear path is exercised
}

TEST_CASE("a concave polygon whose fan covers it keeps the fan (the triangles do not depend on the positions)") {
  // An L from its reflex corner, and a dart whose reflex corner is the first:
  // every fan triangle turns the polygon's way, so the fan covers it once.
  for (const std::string& text : {std::string("v 1 1 0\nv 1 2 0\nv 0 2 0\nv 0 0 0\nv 2 0 0\nv 2 1 0\nf 1 2 3 4 5 6\n"),
                                 std::string("v 1 1 0\nv 0 0 0\nv 3 1 0\nv 0 2 0\nf 1 2 3 4\n")}) {
    const std::string path = test::temp_path("io_concave_fan.obj");
    write_file(path, text);
    LoadReport report;
    const Mesh mesh = load_mesh(path, &report);
    CHECK(report.ear_cut_polygons == 0);
    for (int f = 0; f < int(mesh.n_faces()); ++f) CHECK(corners(mesh, f) == std::array<int, 3>{0, f + 1, f + 2});
    REQUIRE(report.notes().size() == 1);
    CHECK(report.notes()[0] == "triangulated 1 polygon into triangles");
  }
}

TEST_CASE("a polygon of more corners than ear clipping takes is fanned even where the fan folds, and the note says so") {
  // A star of 300 corners (alternating radii), concave at every other corner.
  const int n = 300;
  std::ostringstream obj;
  obj.precision(17);
  for (int k = 0; k < n; ++k) {
    const double r = k % 2 ? 0.5 : 1.0;
    obj << "v " << r * std::cos(2 * M_PI * k / n) << " " << r * std::sin(2 * M_PI * k / n) << " 0\n";
  }
  obj << "f";
  for (int k = 1; k <= n; ++k) obj << " " << k;
  obj << "\n";
  const std::string path = test::temp_path("io_long_concave.obj");
  write_file(path, obj.str());
  LoadReport report;
  const Mesh mesh = load_mesh(path, &report);
  CHECK(mesh.n_faces() == std::size_t(n - 2));
  CHECK(report.ear_cut_polygons == 0);
  CHECK(report.folded_fan_polygons == 1);
  REQUIRE(report.notes().size() == 1);
  CHECK(report.notes()[0] ==
        "triangulated 1 polygon into triangles (1 of more than 256 corners fanned all the same: its triangles fold "
        "over and overlap)");
}

TEST_CASE("a polygon of many sides with repeats is triangulated in linear time") {
  // A disc of n sides whose corner list repeats every corner once more.
  const int n = 60000;
  std::string text = "OFF\n" + std::to_string(n + 1) + " 1 0\n0 0 0\n";
  for (int k = 0; k < n; ++k)
    text += std::to_string(std::cos(2 * M_PI * k / n)) + " " + std::to_string(std::sin(2 * M_PI * k / n)) + " 0\n";
  text += std::to_string(2 * n);
  for (int r = 0; r < 2; ++r)
    for (int k = 1; k <= n; ++k) text += " " + std::to_string(k);
  text += "\n";
  const std::string path = test::temp_path("io_long_polygon.off");
  write_file(path, text);
  LoadReport report;
  const Mesh mesh = load_mesh(path, &report);
  CHECK(mesh.n_faces() == std::size_t(n - 2));
  CHECK(report.triangulated_polygons == 1);
  CHECK(report.isolated_vertices == 1);
}

TEST_CASE("an isolated vertex is kept in place and counted") {
  const std::string path = test::temp_path("io_isolated.off");
  write_file(path, "OFF\n5 4 0\n0 0 0\n1 0 0\n7 8 9\n0 1 0\n0 0 1\n3 0 3 1\n3 0 1 4\n3 1 3 4\n3 0 4 3\n");
  LoadReport report;
  const Mesh mesh = load_mesh(path, &report);
  CHECK(mesh.n_vertices() == 5);
  CHECK(mesh.n_faces() == 4);
  CHECK(mesh.point(Mesh::VertexHandle(2)) == Mesh::Point(7, 8, 9));
  CHECK(mesh.is_isolated(Mesh::VertexHandle(2)));
  CHECK(report.isolated_vertices == 1);
  CHECK(report.split_vertices == 0);
  REQUIRE(report.notes().size() == 1);
  CHECK(report.notes()[0].find("1 isolated vertex") != std::string::npos);
  // (7, 8, 9) is far from the faces' unit box: the note says the box grows.
  CHECK(report.largest_side_of_faces == 1.0);
  CHECK(report.largest_side == 9.0);
  CHECK(report.notes()[0].find("; it widens the bounding box's largest side from 1 to 9, and every radius of the metrics with it") != std::string::npos);
}

TEST_CASE("a mesh most of whose faces are below 1e-12 of its bounding box is refused; a few such faces are kept") {
  // A sphere shrunk to 1e-20 of its size but for one vertex: the bounding box
  // is that vertex's, every other face far below what doubles resolve at
  // that scale (MSDM2 of such a mesh against itself gave 0.58, not 0).
  const std::string dir = fresh_dir("io_unresolvable");
  Mesh shrunk = test::make_sphere(1.0, 3);
  for (auto v : shrunk.vertices())
    if (v.idx() != 0) shrunk.point(v) *= 1e-20;
  save_mesh(dir + "/shrunk.off", shrunk);
  const std::string what = load_error(dir + "/shrunk.off");
  CHECK(what.find("faces are smaller than 1e-12 of the bounding box's largest side") != std::string::npos);
  // The same at 1e-300: no square may underflow to a "zero-area" face.
  for (auto v : shrunk.vertices())
    if (v.idx() != 0) shrunk.point(v) *= 1e-280;
  save_mesh(dir + "/shrunk300.off", shrunk);
  CHECK(load_error(dir + "/shrunk300.off").find("smaller than 1e-12") != std::string::npos);
  // A sphere with a small cluster of tiny faces (far fewer than half) loads.
  Mesh some = test::make_sphere(1.0, 3);
  const std::size_t faces = some.n_faces();
  for (int k = 0; k < 100; ++k) {
    const Mesh::Point o(0.1 * k, 2.0, 0.0);
    some.add_face(some.add_vertex(o), some.add_vertex(o + Mesh::Point(1e-14, 0, 0)),
                  some.add_vertex(o + Mesh::Point(0, 1e-14, 0)));
  }
  save_mesh(dir + "/some.off", some);
  CHECK(load_mesh(dir + "/some.off").n_faces() == faces + 100);
}

TEST_CASE("an isolated vertex inside the faces' bounding box does not widen it, and the note says nothing of it") {
  const std::string path = test::temp_path("io_isolated_inside.off");
  write_file(path, "OFF\n5 4 0\n0 0 0\n1 0 0\n0.2 0.2 0.2\n0 1 0\n0 0 1\n3 0 3 1\n3 0 1 4\n3 1 3 4\n3 0 4 3\n");
  LoadReport report;
  load_mesh(path, &report);
  CHECK(report.isolated_vertices == 1);
  CHECK(report.largest_side == report.largest_side_of_faces);
  REQUIRE(report.notes().size() == 1);
  CHECK(report.notes()[0] == "kept 1 isolated vertex (no incident face)");
}

TEST_CASE("a vertex at the position of an earlier one is kept and counted") {
  const std::string path = test::temp_path("io_duplicate.off");
  // Vertex 4 sits exactly where vertex 0 is (-0 counts as 0).
  write_file(path, "OFF\n5 2 0\n0 0 0\n1 0 0\n0 1 0\n0 -1 0\n-0 0 0\n3 0 1 2\n3 4 3 1\n");
  LoadReport report;
  const Mesh mesh = load_mesh(path, &report);
  CHECK(mesh.n_vertices() == 5);
  CHECK(report.duplicate_positions == 1);
  CHECK(report.isolated_vertices == 0);
}

TEST_CASE("repeated corners are dropped; faces left with fewer than 3 are dropped and counted") {
  const std::string path = test::temp_path("io_repeats.off");
  write_file(path,
             "OFF\n8 5 0\n0 0 0\n1 0 0\n0 1 0\n2 0 0\n0 0 1\n3 0 0\n4 0 0\n5 0 0\n"
             "4 0 1 1 2\n3 0 0 1\n3 1 0 4\n5 5 6 6 7 5\n3 2 1 3\n");
  LoadReport report;
  const Mesh mesh = load_mesh(path, &report);
  CHECK(report.dropped_faces == 1);
  CHECK(report.triangulated_polygons == 0);
  CHECK(report.degenerate_triangles == 1);  // 5 6 7 lie on the x axis
  CHECK(report.split_vertices == 0);
  REQUIRE(mesh.n_faces() == 4);
  CHECK(corners(mesh, 0) == std::array<int, 3>{0, 1, 2});
  CHECK(corners(mesh, 1) == std::array<int, 3>{1, 0, 4});
  CHECK(corners(mesh, 2) == std::array<int, 3>{5, 6, 7});
  CHECK(corners(mesh, 3) == std::array<int, 3>{2, 1, 3});
  CHECK(report.notes().size() == 2);

  write_file(path, "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 0 1\n3 2 2 2\n");
  const std::string what = load_error(path);
  CHECK(what.find("no face left") != std::string::npos);
}

TEST_CASE("a mesh of zero-area triangles only has no surface and is refused; one such triangle among others is kept") {
  // A quad whose corners lie on one line (2 triangles), a single segment
  // triangle, and a point triangle: they loaded with "kept 2 zero-area
  // triangles", and the quad scored MSDM2 0.41 against a tetrahedron.
  const std::string path = test::temp_path("io_no_surface.off");
  write_file(path, "OFF\n4 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 0\n4 0 1 2 3\n");
  CHECK(load_error(path).find("has no surface: all 2 triangles have zero area") != std::string::npos);
  write_file(path, "OFF\n3 1 0\n0 0 0\n1 1 1\n2 2 2\n3 0 1 2\n");
  CHECK(load_error(path).find("has no surface: its one triangle has zero area") != std::string::npos);
  write_file(path, "OFF\n4 2 0\n0 0 0\n0 0 0\n0 0 0\n1 0 0\n3 0 1 2\n3 0 1 3\n");
  CHECK(load_error(path).find("has no surface: all 2 triangles have zero area") != std::string::npos);
  write_file(path, "OFF\n5 2 0\n0 0 0\n1 0 0\n0 1 0\n2 0 0\n3 0 0\n3 0 1 2\n3 1 3 4\n");
  LoadReport report;
  CHECK(load_mesh(path, &report).n_faces() == 2);
  CHECK(report.degenerate_triangles == 1);
}

TEST_CASE("non-manifold input loads with split vertices and every face present") {
  struct Case {
    const char* name;
    std::vector<std::array<double, 3>> points;
    std::vector<std::array<int, 3>> faces;
  };
  const std::vector<Case> cases = {
      {"two tetrahedra sharing one vertex",
       {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {-1, 0, 0}, {0, -1, 0}, {0, 0, -1}},
       {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}, {0, 5, 4}, {0, 4, 6}, {4, 5, 6}, {0, 6, 5}}},
      {"three triangles on one edge",
       {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}},
       {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}}},
      {"the same triangle twice", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}, {0, 1, 2}}},
  };
  for (const auto& c : cases) {
    CAPTURE(c.name);
    std::string text = "OFF\n" + std::to_string(c.points.size()) + " " + std::to_string(c.faces.size()) + " 0\n";
    for (const auto& p : c.points)
      text += std::to_string(p[0]) + " " + std::to_string(p[1]) + " " + std::to_string(p[2]) + "\n";
    for (const auto& f : c.faces)
      text += "3 " + std::to_string(f[0]) + " " + std::to_string(f[1]) + " " + std::to_string(f[2]) + "\n";
    const std::string path = test::temp_path("io_nonmanifold.off");
    write_file(path, text);
    LoadReport report;
    const Mesh mesh = load_mesh(path, &report);
    CHECK(report.split_vertices > 0);
    CHECK(report.split_vertices % 3 == 0);
    CHECK(mesh.n_vertices() == c.points.size() + report.split_vertices);
    REQUIRE(mesh.n_faces() == c.faces.size());
    // The file's vertices stay first, in place; every face keeps its corners' positions.
    for (std::size_t v = 0; v < c.points.size(); ++v)
      CHECK(mesh.point(Mesh::VertexHandle(int(v))) == Mesh::Point(c.points[v][0], c.points[v][1], c.points[v][2]));
    for (std::size_t f = 0; f < c.faces.size(); ++f) {
      std::array<Mesh::Point, 3> expected;
      for (int k = 0; k < 3; ++k) {
        const auto& q = c.points[c.faces[f][k]];
        expected[k] = Mesh::Point(q[0], q[1], q[2]);
      }
      CHECK(face_at(mesh, int(f), expected));
    }
    // The halfedge structure is sound.
    for (auto h : mesh.halfedges()) {
      CHECK(mesh.next_halfedge_handle(h).is_valid());
      if (!mesh.is_boundary(h)) CHECK(mesh.face_handle(h).is_valid());
    }
    bool noted = false;
    for (const auto& n : report.notes()) noted = noted || n.find("non-manifold") != std::string::npos;
    CHECK(noted);
  }
}

namespace {

/// OFF text of `mesh` (17 digits) with the faces of `turn` written with their
/// corners reversed after the first.
std::string off_with_turned_faces(const Mesh& mesh, const std::vector<char>& turn) {
  std::ostringstream out;
  out.precision(17);
  out << "OFF\n" << mesh.n_vertices() << " " << mesh.n_faces() << " 0\n";
  for (auto v : mesh.vertices()) out << mesh.point(v)[0] << " " << mesh.point(v)[1] << " " << mesh.point(v)[2] << "\n";
  for (auto f : mesh.faces()) {
    auto c = corners(mesh, f.idx());
    if (turn[f.idx()]) std::swap(c[1], c[2]);
    out << "3 " << c[0] << " " << c[1] << " " << c[2] << "\n";
  }
  return out.str();
}

}  // namespace

TEST_CASE("faces written the other way round are turned to orient them like their neighbours") {
  SUBCASE("two triangles on one edge in the same direction: the second turns (a tie keeps the first)") {
    const std::string path = test::temp_path("io_turn_two.off");
    write_file(path, "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n0 -1 0\n3 0 1 2\n3 0 1 3\n");
    LoadReport report;
    const Mesh mesh = load_mesh(path, &report);
    CHECK(report.turned_faces == 1);
    CHECK(report.split_vertices == 0);
    CHECK(mesh.n_vertices() == 4);
    REQUIRE(mesh.n_faces() == 2);
    CHECK(corners(mesh, 0) == std::array<int, 3>{0, 1, 2});
    CHECK(face_at(mesh, 1, {Mesh::Point(0, 0, 0), Mesh::Point(0, -1, 0), Mesh::Point(1, 0, 0)}));
    const auto notes = report.notes();
    REQUIRE(notes.size() == 1);
    CHECK(notes[0].find("turned 1 face to orient it") == 0);
  }
  // A bumpy closed sphere, a minority or a majority of its faces turned in
  // the file.
  const Mesh original = test::add_noise(test::make_sphere(1.0, 3), 0.01, 7);
  const std::size_t nf = original.n_faces();
  std::mt19937 rng(11);
  SUBCASE("a minority turned: the file's surface comes back face for face, at distance exactly 0") {
    std::vector<char> turn(nf, 0);
    std::size_t turned = 0;
    for (std::size_t f = 0; f < nf; ++f) turned += (turn[f] = rng() % 10 == 0);
    REQUIRE(turned > 10);
    const std::string path = test::temp_path("io_turn_minority.off");
    write_file(path, off_with_turned_faces(original, turn));
    LoadReport report;
    const Mesh mesh = load_mesh(path, &report);
    CHECK(report.turned_faces == turned);
    CHECK(report.split_vertices == 0);
    REQUIRE(mesh.n_vertices() == original.n_vertices());
    REQUIRE(mesh.n_faces() == nf);
    std::size_t same = 0;
    for (std::size_t f = 0; f < nf; ++f) same += corners(mesh, int(f)) == corners(original, int(f));
    CHECK(same == nf);
    // Before: the turned faces were cut from their neighbours, and MSDM2
    // saw a distortion where the surface is the same.
    const Surface a = Surface::from_mesh(original), b = Surface::from_mesh(mesh);
    CHECK(msdm2(a, b, true).value == 0.0);
    CHECK(msdm::msdm(a, b).value == 0.0);
  }
  SUBCASE("a majority turned: the whole sphere takes their orientation") {
    std::vector<char> turn(nf, 0);
    std::size_t turned = 0;
    for (std::size_t f = 0; f < nf; ++f) turned += (turn[f] = rng() % 10 != 0);
    const std::string path = test::temp_path("io_turn_majority.off");
    write_file(path, off_with_turned_faces(original, turn));
    LoadReport report;
    const Mesh mesh = load_mesh(path, &report);
    CHECK(report.turned_faces == nf - turned);
    CHECK(report.split_vertices == 0);
    REQUIRE(mesh.n_faces() == nf);
    std::size_t reversed = 0;
    for (std::size_t f = 0; f < nf; ++f) {
      auto c = corners(original, int(f));
      std::swap(c[1], c[2]);
      reversed += corners(mesh, int(f)) == c;
    }
    CHECK(reversed == nf);
  }
  SUBCASE("a Moebius band cannot be oriented: left as written, its conflicting edges split") {
    // 12 quads around a twisted band, each as two triangles written the way
    // of their neighbours but for quads 3 and 7; the last quad closes the
    // band with the twist.
    const int n = 12;
    const double pi = std::acos(-1.0);
    std::vector<Mesh::Point> points;
    for (int i = 0; i < n; ++i) {
      const double u = 2 * pi * i / n;
      for (const double w : {-0.3, 0.3})
        points.emplace_back((1 + w * std::cos(u / 2)) * std::cos(u), (1 + w * std::cos(u / 2)) * std::sin(u),
                            w * std::sin(u / 2));
    }
    std::vector<std::array<int, 3>> faces;
    for (int i = 0; i < n; ++i) {
      const int a = 2 * i, b = 2 * i + 1;
      const int c = i + 1 < n ? 2 * (i + 1) : 1, d = i + 1 < n ? 2 * (i + 1) + 1 : 0;  // the twist swaps the sides
      if (i == 3 || i == 7) {
        faces.push_back({a, d, b});
        faces.push_back({a, c, d});
      } else {
        faces.push_back({a, b, d});
        faces.push_back({a, d, c});
      }
    }
    std::ostringstream text;
    text.precision(17);
    text << "OFF\n" << points.size() << " " << faces.size() << " 0\n";
    for (const auto& p : points) text << p[0] << " " << p[1] << " " << p[2] << "\n";
    for (const auto& f : faces) text << "3 " << f[0] << " " << f[1] << " " << f[2] << "\n";
    const std::string path = test::temp_path("io_turn_moebius.off");
    write_file(path, text.str());
    LoadReport report;
    const Mesh mesh = load_mesh(path, &report);
    CHECK(report.turned_faces == 0);
    CHECK(report.split_vertices > 0);
    REQUIRE(mesh.n_faces() == faces.size());
    for (std::size_t f = 0; f < faces.size(); ++f) {  // every face as the file has it
      CAPTURE(f);
      CHECK(face_at(mesh, int(f), {points[faces[f][0]], points[faces[f][1]], points[faces[f][2]]}));
    }
  }
}

TEST_CASE("vertices duplicated at a seam: counted and noted, and joined with LoadOptions::weld") {
  // A square of two triangles whose shared edge's ends are written twice, the
  // second triangle on the copies (4 and 5).
  const std::string path = test::temp_path("io_seam.off");
  write_file(path, "OFF\n6 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 0\n1 1 0\n3 0 1 2\n3 4 5 3\n");
  LoadReport report;
  const Mesh cut = load_mesh(path, &report);
  CHECK(report.duplicate_positions == 2);
  CHECK(report.seam_vertices == 2);
  CHECK(report.welded_vertices == 0);
  std::size_t boundary = 0;
  for (auto e : cut.edges()) boundary += cut.is_boundary(e);
  CHECK(boundary == 6);  // two separate triangles
  auto notes = report.notes();
  REQUIRE(notes.size() == 1);
  CHECK(notes[0].find("2 vertices at the position of an earlier vertex (kept); 2 of them are on edges that other faces "
                      "write on other vertices") == 0);
  CHECK(notes[0].find("--weld") != std::string::npos);

  LoadOptions weld;
  weld.weld = true;
  const Mesh joined = load_mesh(path, &report, weld);
  CHECK(report.welded_vertices == 2);
  CHECK(report.seam_vertices == 0);
  CHECK(report.isolated_vertices == 0);  // the welded ones are not counted as isolated ones of the file
  REQUIRE(joined.n_vertices() == 6);
  CHECK(joined.is_isolated(Mesh::VertexHandle(4)));
  CHECK(joined.is_isolated(Mesh::VertexHandle(5)));
  CHECK(corners(joined, 1) == std::array<int, 3>{0, 2, 3});
  boundary = 0;
  for (auto e : joined.edges()) boundary += joined.is_boundary(e);
  CHECK(boundary == 4);  // one square
  notes = report.notes();
  REQUIRE(notes.size() == 1);
  CHECK(notes[0] == "welded 2 vertices onto an earlier vertex across their seams (kept in the vertex list, without faces)");
  // drop_welded: the copies leave the vertex list. With a vertex after them
  // (6, isolated in the file), which moves up to 4 and stays isolated.
  write_file(path, "OFF\n7 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 0\n1 1 0\n5 5 5\n3 0 1 2\n3 4 5 3\n");
  weld.drop_welded = true;
  const Mesh dropped = load_mesh(path, &report, weld);
  CHECK(report.welded_vertices == 2);
  CHECK(report.welded_copies_removed);
  CHECK(report.isolated_vertices == 1);
  REQUIRE(dropped.n_vertices() == 5);
  CHECK(corners(dropped, 0) == std::array<int, 3>{0, 1, 2});
  CHECK(corners(dropped, 1) == std::array<int, 3>{0, 2, 3});
  CHECK(dropped.point(Mesh::VertexHandle(3)) == Mesh::Point(0, 1, 0));
  CHECK(dropped.point(Mesh::VertexHandle(4)) == Mesh::Point(5, 5, 5));
  CHECK(dropped.is_isolated(Mesh::VertexHandle(4)));
  notes = report.notes();
  CHECK(std::count(notes.begin(), notes.end(),
                   "welded 2 vertices onto an earlier vertex across their seams (removed from the vertex list)") == 1);
  weld.drop_welded = false;

  // Duplicates on no seam are not joined: an isolated copy, and a pinch (two
  // triangles touching at one point, written on two vertices there).
  write_file(path, "OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 0\n3 0 1 2\n");
  load_mesh(path, &report);
  CHECK(report.duplicate_positions == 1);
  CHECK(report.seam_vertices == 0);
  write_file(path, "OFF\n6 2 0\n0 0 0\n1 0 0\n0 1 0\n0 0 0\n-1 0 0\n0 -1 0\n3 0 1 2\n3 3 4 5\n");
  const Mesh pinch = load_mesh(path, &report, weld);
  CHECK(report.duplicate_positions == 1);
  CHECK(report.welded_vertices == 0);
  CHECK(report.split_vertices == 0);
  CHECK(corners(pinch, 1) == std::array<int, 3>{3, 4, 5});
  notes = report.notes();
  REQUIRE(notes.size() == 1);
  CHECK(notes[0] == "1 vertex at the position of an earlier vertex (kept)");
}

TEST_CASE("a triangle soup welded is the mesh it was cut from, to MSDM2 and MSDM") {
  // Every face on its own three vertices, as some exporters write: without
  // welding, every edge is a boundary and MSDM2 sees a strong distortion
  // where the surface is the same.
  const Mesh mesh = test::add_noise(test::make_sphere(1.0, 3), 0.01, 9);
  const std::string path = test::temp_path("io_soup.obj");
  test::write_soup_obj(mesh, path);
  LoadReport report;
  const Surface original = Surface::from_mesh(mesh);
  const Surface cut = Surface::from_mesh(load_mesh(path, &report));
  CHECK(report.seam_vertices == 3 * mesh.n_faces() - mesh.n_vertices());
  CHECK(msdm2(original, cut, true).value > 0.3);
  LoadOptions weld;
  weld.weld = true;
  const Surface joined = Surface::from_mesh(load_mesh(path, &report, weld));
  CHECK(report.welded_vertices == 3 * mesh.n_faces() - mesh.n_vertices());
  CHECK(report.split_vertices == 0);
  const double value = msdm2(original, joined, true).value;
  CHECK(value >= 0.0);
  CHECK(value < 1e-12);
}

TEST_CASE("notes: one line per non-zero count") {
  LoadReport r;
  r.file_vertices = 10;
  r.file_faces = 12;
  CHECK(r.notes().empty());
  r.triangulated_polygons = 1;
  r.dropped_faces = 2;
  r.split_vertices = 3;
  r.isolated_vertices = 4;
  r.duplicate_positions = 5;
  r.degenerate_triangles = 6;
  const auto notes = r.notes();
  REQUIRE(notes.size() == 6);
  for (std::size_t i = 0; i < notes.size(); ++i) {
    CHECK(!notes[i].empty());
    CHECK(notes[i].find('\n') == std::string::npos);
    CHECK(notes[i].find(std::to_string(i + 1)) != std::string::npos);
  }
  CHECK(notes[0] == "triangulated 1 polygon into triangles");
}

// ---------------------------------------------------------------- refusals

TEST_CASE("NaN and infinite coordinates are refused, naming the vertex") {
  const std::string dir = fresh_dir("io_nonfinite");
  std::vector<std::pair<std::string, std::string>> files = {
      {"nan.off", "OFF\n3 1 0\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n"},
      {"inf.off", "OFF\n3 1 0\n0 0 0\n1 0 1e999\n0 1 0\n3 0 1 2\n"},
      {"ninf.off", "OFF\n3 1 0\n0 0 0\n1 0 -inf\n0 1 0\n3 0 1 2\n"},
      {"nan.obj", "v 0 0 0\nv 1 0 NaN\nv 0 1 0\nf 1 2 3\n"},
      {"inf.obj", "v 0 0 0\nv 1 0 1e400\nv 0 1 0\nf 1 2 3\n"},
      {"nan.ply", ply_ascii_header(3, 1) + "0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n"},
  };
  std::string binary = ply_binary_header(3, 1);
  const double coords[9] = {0, 0, 0, 1, 0, std::numeric_limits<double>::quiet_NaN(), 0, 1, 0};
  for (double c : coords) binary += raw(c);
  binary += '\3' + raw(std::int32_t(0)) + raw(std::int32_t(1)) + raw(std::int32_t(2));
  files.push_back({"nan_binary.ply", binary});
  std::string inf_binary = ply_binary_header(3, 1, "float");
  const float fcoords[9] = {0, 0, 0, 1, 0, std::numeric_limits<float>::infinity(), 0, 1, 0};
  for (float c : fcoords) inf_binary += raw(c);
  inf_binary += '\3' + raw(std::int32_t(0)) + raw(std::int32_t(1)) + raw(std::int32_t(2));
  files.push_back({"inf_binary.ply", inf_binary});
  files.push_back({"nan.stl", stl_binary({{0, 0, 0, 1, 0, std::numeric_limits<float>::quiet_NaN(), 0, 1, 0}})});

  for (const auto& [name, bytes] : files) {
    CAPTURE(name);
    const std::string path = dir + "/" + name;
    write_file(path, bytes);
    const std::string what = load_error(path);
    CHECK(what.find("non-finite") != std::string::npos);
    if (name != "nan.stl") CHECK(what.find("vertex 1") != std::string::npos);  // STL vertices are merged
  }
}

TEST_CASE("coordinates beyond what double-precision metrics hold are refused, naming the file") {
  const std::string dir = fresh_dir("io_range");
  const std::vector<std::pair<std::string, std::string>> files = {
      {"huge.off", "OFF\n3 1 0\n0 0 0\n1e61 0 0\n0 1 0\n3 0 1 2\n"},
      {"tiny.obj", "v 0 0 0\nv 1e-61 0 0\nv 0 1e-61 0\nf 1 2 3\n"},
  };
  for (const auto& [name, bytes] : files) {
    CAPTURE(name);
    const std::string path = dir + "/" + name;
    write_file(path, bytes);
    const std::string what = load_error(path);
    CHECK(what.find(path) != std::string::npos);
    CHECK(what.find(name == "huge.off" ? "too large" : "too small") != std::string::npos);
  }
  // At the edges of the range, loading succeeds.
  write_file(dir + "/edge.off", "OFF\n3 1 0\n0 0 0\n1e60 0 0\n0 1e60 0\n3 0 1 2\n");
  CHECK(load_mesh(dir + "/edge.off").n_faces() == 1);
  write_file(dir + "/small.obj", "v 0 0 0\nv 1e-60 0 0\nv 0 1e-60 0\nf 1 2 3\n");
  CHECK(load_mesh(dir + "/small.obj").n_faces() == 1);
}

TEST_CASE("empty files, missing paths, folders and unknown extensions are refused") {
  const std::string dir = fresh_dir("io_refusals");
  for (const char* ext : {".off", ".obj", ".ply", ".stl"}) {
    write_file(dir + "/empty" + ext, "");
    CHECK(load_error(dir + "/empty" + ext).find("empty") != std::string::npos);
    write_file(dir + "/blank" + ext, "  \n\n ");
    load_error(dir + "/blank" + ext);
    CHECK(load_error(dir + "/missing" + ext).find("no such file") != std::string::npos);
    fs::create_directories(dir + "/folder" + ext);
    load_error(dir + "/folder" + ext);
  }
  write_file(dir + "/mesh.xyz", tetra_off);
  CHECK(load_error(dir + "/mesh.xyz").find("extension") != std::string::npos);
  write_file(dir + "/noext", tetra_off);
  load_error(dir + "/noext");
  if (::geteuid() != 0) {  // root reads anything
    write_file(dir + "/locked.off", tetra_off);
    fs::permissions(dir + "/locked.off", fs::perms::none);
    load_error(dir + "/locked.off");
    fs::permissions(dir + "/locked.off", fs::perms::owner_all);
  }
}

TEST_CASE("no vertices or no faces are refused") {
  const std::string dir = fresh_dir("io_nothing");
  const std::vector<std::pair<std::string, std::string>> files = {
      {"novert.off", "OFF\n0 0 0\n"},
      {"noface.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n"},
      {"noface.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"},
      {"novert.obj", "# nothing\n"},
      {"noface.ply", ply_ascii_header(3, 0) + "0 0 0\n1 0 0\n0 1 0\n"},
      {"novert.ply", ply_ascii_header(0, 0)},
      {"empty_solid.stl", "solid x\nendsolid x\n"},
  };
  for (const auto& [name, bytes] : files) {
    CAPTURE(name);
    write_file(dir + "/" + name, bytes);
    const std::string what = load_error(dir + "/" + name);
    CHECK((what.find("no vertices") != std::string::npos || what.find("no faces") != std::string::npos));
  }
}

TEST_CASE("bad counts in an OFF header are named") {
  const std::string dir = fresh_dir("io_off_counts");
  // file, contents, what the message must name
  const std::vector<std::array<std::string, 3>> files = {
      {"negative.off", "OFF\n-3 1 0\n", "bad vertex count '-3'"},
      {"signed.off", "OFF\n+3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "bad vertex count '+3'"},
      {"fraction.off", "OFF\n3.5 1 0\n", "bad vertex count '3.5'"},
      {"huge.off", "OFF\n99999999999999999999 1 0\n", "bad vertex count '99999999999999999999'"},
      {"face.off", "OFF\n3 -1 0\n", "bad face count '-1'"},
      {"word.off", "OFF\nthree 1 0\n", "'three'"},
  };
  for (const auto& [name, bytes, named] : files) {
    CAPTURE(name);
    write_file(dir + "/" + name, bytes);
    const std::string what = load_error(dir + "/" + name);
    CAPTURE(what);
    CHECK(what.find(named) != std::string::npos);
  }
}

TEST_CASE("out-of-range and malformed face indices are refused") {
  const std::string dir = fresh_dir("io_indices");
  std::string binary = ply_binary_header(3, 1);
  for (int i = 0; i < 9; ++i) binary += raw(double(i % 3 == 0));
  binary += '\3' + raw(std::int32_t(0)) + raw(std::int32_t(1)) + raw(std::int32_t(7));
  std::string negative = ply_binary_header(3, 1);
  for (int i = 0; i < 9; ++i) negative += raw(double(i % 3 == 0));
  negative += '\3' + raw(std::int32_t(0)) + raw(std::int32_t(-1)) + raw(std::int32_t(2));
  const std::vector<std::pair<std::string, std::string>> files = {
      {"oor.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"},
      {"neg.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n"},
      {"frac.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 1.5\n"},
      {"two.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n"},
      {"oor.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"},  // CGAL 5.5 accepts this one
      {"zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"},
      {"neg.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n"},
      {"two.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n"},
      {"word.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n"},
      {"oor.ply", ply_ascii_header(3, 1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"},
      {"oor_binary.ply", binary},
      {"neg_binary.ply", negative},
  };
  for (const auto& [name, bytes] : files) {
    CAPTURE(name);
    write_file(dir + "/" + name, bytes);
    const std::string what = load_error(dir + "/" + name);
    CHECK(what.find("face 0") != std::string::npos);
  }
}

TEST_CASE("truncated files are refused") {
  const std::string dir = fresh_dir("io_truncated");
  std::string v100 = "OFF\n100 98 0\n", faces;
  for (int i = 0; i < 50; ++i) v100 += std::to_string(i) + " " + std::to_string(i % 2) + " 0\n";
  std::vector<std::pair<std::string, std::string>> files = {{"half_vertices.off", v100}};
  std::string full = "OFF\n100 98 0\n";
  for (int i = 0; i < 100; ++i) full += std::to_string(i) + " " + std::to_string(i % 2) + " 0\n";
  for (int i = 0; i < 98; ++i)
    faces += "3 " + std::to_string(i) + " " + std::to_string(i + 1) + " " + std::to_string(i + 2) + "\n";
  files.push_back({"half_faces.off", full + faces.substr(0, faces.size() / 2)});
  files.push_back({"cut_face.off", full + faces.substr(0, faces.size() - 5)});
  files.push_back({"extra_faces.off", "OFF\n100 50 0\n" + full.substr(full.find('\n', 4) + 1) + faces});
  files.push_back({"no_counts.off", "OFF\n"});
  files.push_back({"cut_header.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"});
  files.push_back({"cut_ascii.ply", ply_ascii_header(3, 1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1"});
  files.push_back({"extra_ascii.ply", ply_ascii_header(3, 1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n"});
  std::string binary = ply_binary_header(3, 1);
  for (int i = 0; i < 9; ++i) binary += raw(double(i % 3 == 0));
  binary += '\3' + raw(std::int32_t(0)) + raw(std::int32_t(1)) + raw(std::int32_t(2));
  files.push_back({"cut_binary.ply", binary.substr(0, binary.size() - 1)});
  files.push_back({"cut_vertices_binary.ply", binary.substr(0, binary.size() - 30)});
  const std::string stl = stl_binary({{0, 0, 0, 1, 0, 0, 0, 1, 0}, {0, 0, 0, 0, 1, 0, 0, 0, 1}});
  files.push_back({"cut.stl", stl.substr(0, stl.size() - 10)});
  files.push_back({"cut_ascii.stl", "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"});
  files.push_back({"cut_line.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0\n"});

  for (const auto& [name, bytes] : files) {
    CAPTURE(name);
    write_file(dir + "/" + name, bytes);
    load_error(dir + "/" + name);
  }
  CHECK(load_error(dir + "/half_vertices.off").find("truncated") != std::string::npos);
  CHECK(load_error(dir + "/half_faces.off").find("truncated") != std::string::npos);
  CHECK(load_error(dir + "/cut_binary.ply").find("truncated") != std::string::npos);
}

TEST_CASE("every cut of a file is refused or still a complete mesh; nothing crashes") {
  const Mesh small = test::make_sphere(1.0, 0);
  const std::string dir = fresh_dir("io_cuts");
  // Binary files written by hand and by save_quality_ply.
  save_quality_ply(dir + "/full_q.ply", small, std::vector<double>(small.n_vertices(), 0.5), 0.0, 1.0);
  std::vector<std::array<float, 9>> triangles;
  for (int f = 0; f < int(small.n_faces()); ++f) {
    std::array<float, 9> t;
    const auto c = corners(small, f);
    for (int k = 0; k < 3; ++k)
      for (int d = 0; d < 3; ++d) t[3 * k + d] = float(small.point(Mesh::VertexHandle(c[k]))[d]);
    triangles.push_back(t);
  }
  write_file(dir + "/full_b.stl", stl_binary(triangles));
  for (const char* ext : {".off", ".ply", ".obj", ".stl"}) save_mesh(dir + "/full" + std::string(ext), small);

  for (const std::string name : {"full.off", "full.ply", "full.obj", "full.stl", "full_q.ply", "full_b.stl"}) {
    CAPTURE(name);
    const std::string text = read_file(dir + "/" + name);
    REQUIRE(!text.empty());
    REQUIRE(load_mesh(dir + "/" + name).n_faces() == small.n_faces());
    const bool binary = name == "full_q.ply" || name == "full_b.stl";
    // In a text file a cut inside the last face line can leave a shorter
    // but valid number (or remove just the final newline): no format can
    // tell. Cutting earlier must be refused (OBJ has no counts: only no crash).
    std::size_t must_refuse_below = text.size();
    if (!binary) {
      const std::size_t last_line = text.rfind('\n', text.size() - 2) + 1;
      must_refuse_below = name == "full.stl" ? text.rfind("endsolid") + 8 : last_line;
    }
    const std::string cut = dir + "/cut_" + name;
    int refused = 0, loaded_early = 0;
    for (std::size_t n = 0; n < text.size(); ++n) {
      write_file(cut, text.substr(0, n));
      const bool loaded = loads_or_refuses(cut);
      refused += !loaded;
      if (loaded && n < must_refuse_below && name != "full.obj") ++loaded_early;
    }
    CHECK(loaded_early == 0);
    CHECK(refused > 0);
  }
}

TEST_CASE("garbage bytes never crash and are refused with one line") {
  const std::string dir = fresh_dir("io_garbage");
  std::mt19937 rng(12345);
  auto random_bytes = [&](std::size_t n) {
    std::string s(n, '\0');
    for (auto& c : s) c = static_cast<char>(rng() & 0xff);
    return s;
  };
  auto random_text = [&](std::size_t n) {
    const char alphabet[] = "0123456789 .-+e\n#vfOFFplyx/";
    std::string s(n, ' ');
    for (auto& c : s) c = alphabet[rng() % (sizeof alphabet - 1)];
    return s;
  };
  const std::vector<std::string> prefixes = {
      "",
      "OFF\n",
      "OFF\n3 1 0\n",
      "OFF BINARY\n",
      "ply\nformat ascii 1.0\n",
      ply_binary_header(3, 1),
      ply_binary_header(3, 1, "float", "int int"),
      ply_ascii_header(3, 1, "float"),
      "solid x\n",
      std::string(80, ' ') + le32(2),
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nf ",
  };
  int files = 0;
  for (const char* ext : {".off", ".obj", ".ply", ".stl"}) {
    for (const auto& prefix : prefixes) {
      for (int round = 0; round < 12; ++round) {
        const std::size_t n = rng() % 3000;
        const std::string body = round % 2 ? random_bytes(n) : random_text(n);
        const std::string path = dir + "/g" + std::to_string(files++) + ext;
        write_file(path, prefix + body);
        loads_or_refuses(path);
      }
    }
  }
  // Corrupt counts that would make a naive reader allocate gigabytes.
  const std::vector<std::pair<std::string, std::string>> big = {
      {"huge_counts.off", "OFF\n2000000000 2000000000 0\n0 0 0\n"},
      {"huge_face.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n1000000000 0 1 2\n"},
      {"huge_face_e.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n1e15 0 1 2\n"},
      {"huge_vertices.ply", ply_ascii_header(4000000000u, 1) + "0 0 0\n"},
      {"huge_list_ascii.ply",
       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
       "element face 1\nproperty list int int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n2000000000 0 1 2\n"},
      {"huge_list_binary.ply",
       ply_binary_header(1, 1, "double", "uint int") + raw(0.0) + raw(0.0) + raw(0.0) + le32(2000000000u) + le32(0)},
      {"huge_element.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
       "property float z\nelement nothing 4000000000\nend_header\n"},
      {"early_property.ply", "ply\nformat ascii 1.0\nproperty float x\nelement vertex 1\nend_header\n0\n"},
      {"halfedge.ply",
       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
       "element face 1\nproperty list uchar int vertex_indices\n"
       "element halfedge 1\nproperty int source\nproperty int target\nend_header\n"
       "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n0 1\n"},
      {"huge_binary.stl", std::string(80, ' ') + le32(4000000000u) + random_bytes(100)},
  };
  for (const auto& [name, bytes] : big) {
    CAPTURE(name);
    write_file(dir + "/" + name, bytes);
    load_error(dir + "/" + name);
  }
}

// ---------------------------------------------------------------- writing

TEST_CASE("heat_color follows blue, cyan, green, yellow, red") {
  using C = std::array<unsigned char, 3>;
  CHECK(heat_color(0.0, 0.0, 1.0) == C{0, 0, 255});
  CHECK(heat_color(0.25, 0.0, 1.0) == C{0, 255, 255});
  CHECK(heat_color(0.5, 0.0, 1.0) == C{0, 255, 0});
  CHECK(heat_color(0.75, 0.0, 1.0) == C{255, 255, 0});
  CHECK(heat_color(1.0, 0.0, 1.0) == C{255, 0, 0});
  CHECK(heat_color(0.125, 0.0, 1.0) == C{0, 128, 255});
  CHECK(heat_color(0.875, 0.0, 1.0) == C{255, 128, 0});
  CHECK(heat_color(5.0, 2.0, 6.0) == C{255, 255, 0});
  CHECK(heat_color(-3.0, 0.0, 1.0) == C{0, 0, 255});
  CHECK(heat_color(7.0, 0.0, 1.0) == C{255, 0, 0});
  CHECK(heat_color(std::nan(""), 0.0, 1.0) == C{0, 0, 255});
  CHECK(heat_color(1.0, 1.0, 1.0) == C{0, 0, 255});
  CHECK(heat_color(2.0, 1.0, 1.0) == C{255, 0, 0});
}

TEST_CASE("save_quality_ply: binary little-endian, double coordinates, colour and quality") {
  const Mesh mesh = unfloatable_sphere();
  std::vector<double> values(mesh.n_vertices());
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = 0.1 * double(i) / 3.0;
  const double lo = 0.0, hi = values.back();
  const std::string dir = fresh_dir("io_quality");
  const std::string path = dir + "/q.ply";
  save_quality_ply(path, mesh, values, lo, hi);
  CHECK(listing(dir) == std::set<std::string>{"q.ply"});

  const std::string bytes = read_file(path);
  const std::size_t end = bytes.find("end_header\n");
  REQUIRE(end != std::string::npos);
  const std::string header = bytes.substr(0, end);
  CHECK(header.find("format binary_little_endian 1.0\n") != std::string::npos);
  CHECK(header.find("element vertex " + std::to_string(mesh.n_vertices()) + "\n") != std::string::npos);
  CHECK(header.find("property double x\nproperty double y\nproperty double z\n") != std::string::npos);
  CHECK(header.find("property uchar red\nproperty uchar green\nproperty uchar blue\n") != std::string::npos);
  CHECK(header.find("property double quality\n") != std::string::npos);
  CHECK(header.find("element face " + std::to_string(mesh.n_faces()) + "\nproperty list uchar int vertex_indices\n") !=
        std::string::npos);
  const std::size_t body = end + 11;
  REQUIRE(bytes.size() == body + mesh.n_vertices() * (3 * 8 + 3 + 8) + mesh.n_faces() * (1 + 3 * 4));
  bool same = true;
  for (std::size_t v = 0; v < mesh.n_vertices(); ++v) {
    const char* record = bytes.data() + body + v * 35;
    double xyz[3], quality;
    std::memcpy(xyz, record, 24);
    std::memcpy(&quality, record + 27, 8);
    const auto colour = heat_color(values[v], lo, hi);
    const auto p = mesh.point(Mesh::VertexHandle(int(v)));
    same = same && xyz[0] == p[0] && xyz[1] == p[1] && xyz[2] == p[2] && quality == values[v];
    for (int k = 0; k < 3; ++k) same = same && static_cast<unsigned char>(record[24 + k]) == colour[k];
  }
  CHECK(same);

  // load_mesh reads it back exactly.
  const Mesh back = load_mesh(path);
  REQUIRE(back.n_vertices() == mesh.n_vertices());
  REQUIRE(back.n_faces() == mesh.n_faces());
  bool coordinates = true, faces = true;
  for (auto v : mesh.vertices()) coordinates = coordinates && back.point(Mesh::VertexHandle(v.idx())) == mesh.point(v);
  for (int f = 0; f < int(mesh.n_faces()); ++f) faces = faces && corners(back, f) == corners(mesh, f);
  CHECK(coordinates);
  CHECK(faces);

  // A value count that does not match the vertices writes nothing.
  values.pop_back();
  CHECK_THROWS_AS(save_quality_ply(dir + "/bad.ply", mesh, values, lo, hi), Error);
  CHECK(listing(dir) == std::set<std::string>{"q.ply"});
}

TEST_CASE("save_values: one exact value per line") {
  const std::vector<double> values = {0.1, 1.0 / 3.0, -2.5e300, 4.9e-324, 0.0, 12345678.901234567, -0.0};
  const std::string dir = fresh_dir("io_values");
  const std::string path = dir + "/v.txt";
  save_values(path, values);
  CHECK(listing(dir) == std::set<std::string>{"v.txt"});
  std::ifstream in(path);
  std::string line;
  std::vector<double> back;
  while (std::getline(in, line)) back.push_back(std::strtod(line.c_str(), nullptr));
  REQUIRE(back.size() == values.size());
  for (std::size_t i = 0; i < values.size(); ++i) CHECK(back[i] == values[i]);
  CHECK(read_file(path).substr(0, 20) == "0.10000000000000001\n");
}

TEST_CASE("writes are atomic: no temporary file is left, failures leave nothing") {
  const Mesh mesh = test::make_sphere(1.0, 1);
  const std::string dir = fresh_dir("io_atomic");
  for (const char* name : {"a.off", "a.obj", "a.ply", "a.stl"}) save_mesh(dir + "/" + name, mesh);
  CHECK(listing(dir) == std::set<std::string>{"a.off", "a.obj", "a.ply", "a.stl"});

  // Writing over an existing file replaces it whole.
  write_file(dir + "/a.off", "old");
  save_mesh(dir + "/a.off", mesh);
  CHECK(load_mesh(dir + "/a.off").n_faces() == mesh.n_faces());

  // The rename fails (the target is a non-empty folder): the temporary file goes.
  fs::create_directories(dir + "/busy.off/inside");
  CHECK_THROWS_AS(save_mesh(dir + "/busy.off", mesh), Error);
  CHECK_THROWS_AS(save_values(dir + "/busy.off", {1.0}), Error);
  CHECK_THROWS_AS(save_quality_ply(dir + "/busy.off", mesh, std::vector<double>(mesh.n_vertices()), 0, 1), Error);
  CHECK(listing(dir) == std::set<std::string>{"a.off", "a.obj", "a.ply", "a.stl", "busy.off"});
  CHECK(listing(dir + "/busy.off") == std::set<std::string>{"inside"});

  // Missing folder, unknown extension: an error naming the path, nothing written.
  try {
    save_mesh(dir + "/missing/x.off", mesh);
    FAIL_CHECK("no error");
  } catch (const Error& e) {
    const std::string what = e.what();
    CHECK(what.find(dir + "/missing/x.off") != std::string::npos);
    CHECK(what.find('\n') == std::string::npos);
  }
  CHECK_THROWS_AS(save_mesh(dir + "/x.xyz", mesh), Error);
  CHECK(!fs::exists(dir + "/missing"));
  CHECK(listing(dir).size() == 5);
}

TEST_CASE("STL output: a mesh that would read back as another is refused, a renumbering is written and read back") {
  const std::string dir = fresh_dir("io_stl_back");
  // Two triangles of a square, with coordinates that float cannot hold.
  auto square = [](std::vector<std::array<int, 3>> faces, int extra) {
    Mesh m;
    const double c[5][2] = {{0.1, 0.2}, {1.3, 0.2}, {1.3, 1.7}, {0.1, 1.7}, {5.0, 5.0}};
    for (int i = 0; i < 4 + extra; ++i) m.add_vertex(Mesh::Point(c[i][0], c[i][1], 0.3));
    for (const auto& f : faces)
      m.add_face(Mesh::VertexHandle(f[0]), Mesh::VertexHandle(f[1]), Mesh::VertexHandle(f[2]));
    return m;
  };
  // In face order: nothing changes, and the file reads back as the mesh, bit for bit.
  const Mesh plain = square({{0, 1, 2}, {0, 2, 3}}, 0);
  StlReadBack b = stl_read_back(plain);
  CHECK(b.isolated == 0);
  CHECK(b.merged == 0);
  CHECK(!b.renumbered);
  CHECK(b.losses().empty());
  save_mesh(dir + "/plain.stl", plain);
  const Mesh back = load_mesh(dir + "/plain.stl");
  REQUIRE(back.n_vertices() == 4);
  for (auto v : plain.vertices()) CHECK(back.point(v) == plain.point(v));
  CHECK(back.n_faces() == 2);

  // Renumbered (vertex 2 comes first in the faces): written; it reads back in
  // the order of first appearance, the same triangles.
  const Mesh turned = square({{2, 3, 0}, {2, 0, 1}}, 0);
  b = stl_read_back(turned);
  CHECK(b.renumbered);
  CHECK(b.losses().empty());
  save_mesh(dir + "/turned.stl", turned);
  const Mesh tb = load_mesh(dir + "/turned.stl");
  REQUIRE(tb.n_vertices() == 4);
  const int order[4] = {2, 3, 0, 1};
  for (int i = 0; i < 4; ++i) CHECK(tb.point(Mesh::VertexHandle(i)) == turned.point(Mesh::VertexHandle(order[i])));

  // An isolated vertex would be lost; a vertex at another's position would
  // merge: refused with the file's name, nothing written.
  const Mesh lone = square({{0, 1, 2}, {0, 2, 3}}, 1);
  CHECK(stl_read_back(lone).isolated == 1);
  CHECK(stl_read_back(lone).losses() == "1 isolated vertex would be lost");
  Mesh twin = plain;
  twin.set_point(Mesh::VertexHandle(3), twin.point(Mesh::VertexHandle(1)));
  CHECK(stl_read_back(twin).merged == 1);
  Mesh both = lone;
  both.set_point(Mesh::VertexHandle(3), both.point(Mesh::VertexHandle(1)));
  CHECK(stl_read_back(both).losses() ==
        "1 isolated vertex would be lost, and 1 vertex at the position of another would merge with it");
  for (const Mesh* m : std::vector<const Mesh*>{&lone, &twin}) {
    try {
      save_mesh(dir + "/lossy.stl", *m);
      FAIL_CHECK("no error");
    } catch (const Error& e) {
      const std::string what = e.what();
      CHECK(what.find(dir + "/lossy.stl: STL keeps no vertex list") != std::string::npos);
      CHECK(what.find("write .off, .ply or .obj") != std::string::npos);
    }
  }
  CHECK(listing(dir) == std::set<std::string>{"plain.stl", "turned.stl"});
  // The other formats keep both.
  save_mesh(dir + "/lone.off", lone);
  CHECK(load_mesh(dir + "/lone.off").n_vertices() == 5);
}

TEST_CASE("ensure_not_input refuses to write over an input") {
  const std::string dir = fresh_dir("io_not_input");
  const std::string input = dir + "/in.off";
  write_file(input, tetra_off);
  CHECK_THROWS_AS(ensure_not_input(input, {input}), Error);
  CHECK_THROWS_AS(ensure_not_input(dir + "/../" + fs::path(dir).filename().string() + "/./in.off", {input}), Error);
  fs::create_hard_link(input, dir + "/link.off");
  CHECK_THROWS_AS(ensure_not_input(dir + "/link.off", {dir + "/other.off", input}), Error);
  fs::create_symlink(input, dir + "/sym.off");
  CHECK_THROWS_AS(ensure_not_input(dir + "/sym.off", {input}), Error);
  // Neither exists yet: same spelling after normalisation.
  CHECK_THROWS_AS(ensure_not_input(dir + "/new.off", {dir + "/sub/../new.off"}), Error);
  CHECK_NOTHROW(ensure_not_input(dir + "/out.off", {input}));
  CHECK_NOTHROW(ensure_not_input(dir + "/out.off", {}));
  write_file(dir + "/copy.off", tetra_off);
  CHECK_NOTHROW(ensure_not_input(dir + "/copy.off", {input}));
  try {
    ensure_not_input(input, {input});
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find(input) != std::string::npos);
  }
}

// ---------------------------------------------------------------- real meshes

TEST_CASE("the MEPP2 meshes of ../shared/data load with the documented counts") {
  if (!test::require_shared("mesh IO on ../shared/data/mepp2")) return;
  struct Expected {
    std::string file;
    std::size_t vertices, faces;
  };
  const Expected expected[] = {{"mepp2/cow.off", 2904, 5804},
                               {"mepp2/cow_simp.off", 148, 292},
                               {"mepp2/bimba_original.off", 8857, 17710},
                               {"mepp2/bimba_deformed.obj", 8857, 17710},
                               {"mepp2/armadillo.obj", 40002, 80000}};
  for (const auto& e : expected) {
    CAPTURE(e.file);
    LoadReport report;
    const Mesh mesh = load_mesh(test::shared_data(e.file), &report);
    CHECK(report.file_vertices == e.vertices);
    CHECK(report.file_faces == e.faces);
    CHECK(mesh.n_vertices() == e.vertices + report.split_vertices);
    CHECK(mesh.n_faces() == e.faces);
    CHECK(report.triangulated_polygons == 0);
    CHECK(report.dropped_faces == 0);
    for (const auto& n : report.notes()) MESSAGE(e.file << ": " << n);
  }
  LoadReport cow;
  load_mesh(test::shared_data("mepp2/cow.off"), &cow);
  CHECK(cow.duplicate_positions == 1);  // README: "holds one duplicated vertex position"
  LoadReport simplified;
  const Mesh armadillo = load_mesh(test::shared_data("mepp2/armadillo_simplified.obj"), &simplified);
  CHECK(simplified.file_vertices == 583);
  CHECK(armadillo.n_faces() > 0);
}

TEST_CASE("radix_sort is a stable sort by key, for any key width") {
  std::mt19937_64 rng(17);
  for (const int bits : {1, 5, 11, 12, 22, 30, 34, 49, 64}) {
    for (const std::size_t n : {std::size_t(0), std::size_t(1), std::size_t(2), std::size_t(1000), std::size_t(20000)}) {
      // (key, position): many equal keys where the width is small.
      std::vector<std::pair<std::uint64_t, std::size_t>> items(n);
      const std::uint64_t mask = bits == 64 ? ~std::uint64_t(0) : (std::uint64_t(1) << bits) - 1;
      for (std::size_t i = 0; i < n; ++i) items[i] = {rng() & mask, i};
      auto expected = items;
      std::stable_sort(expected.begin(), expected.end(),
                       [](const auto& x, const auto& y) { return x.first < y.first; });
      radix_sort(items, bits, [](const auto& x) { return x.first; });
      CHECK(items == expected);
    }
  }
  CHECK(bits_for(0) == 1);
  CHECK(bits_for(1) == 1);
  CHECK(bits_for(2) == 2);
  CHECK(bits_for(255) == 8);
  CHECK(bits_for(256) == 9);
  CHECK(bits_for(~std::uint64_t(0)) == 64);
}

TEST_CASE("OFF vertex indices: plain digits, decimals and signs read as CGAL reads them") {
  const std::string dir = test::temp_path("off_indices");
  std::filesystem::create_directories(dir);
  const std::string head = "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n";
  const std::string plain = dir + "/plain.off";
  write_file(plain, head + "3 0 1 2\n3 1 3 2\n");
  // The same indices as decimals, with a sign or leading zeros, and a count
  // past 15 digits: all through the number reader, all the same faces.
  const std::string spelled = dir + "/spelled.off";
  write_file(spelled, head + "3.0 0 1.0 002\n3 +1 0000000000000003 2e0\n");
  const Mesh a = load_mesh(plain), b = load_mesh(spelled);
  REQUIRE(a.n_faces() == 2);
  REQUIRE(b.n_faces() == 2);
  for (int f = 0; f < 2; ++f) {
    std::vector<int> fa, fb;
    for (auto v : a.fv_range(Mesh::FaceHandle(f))) fa.push_back(v.idx());
    for (auto v : b.fv_range(Mesh::FaceHandle(f))) fb.push_back(v.idx());
    CHECK(fa == fb);
  }
  write_file(dir + "/fraction.off", head + "3 0 1.5 2\n3 1 3 2\n");
  CHECK(load_error(dir + "/fraction.off").find("'1.5' is not a vertex index") != std::string::npos);
  write_file(dir + "/beyond.off", head + "3 0 1 4\n3 1 3 2\n");
  CHECK(load_error(dir + "/beyond.off").find("refers to vertex 4, but the file has 4 vertices") != std::string::npos);
  write_file(dir + "/negative.off", head + "3 0 -1 2\n3 1 3 2\n");
  CHECK(load_error(dir + "/negative.off").find("'-1' is not a vertex index") != std::string::npos);
}
