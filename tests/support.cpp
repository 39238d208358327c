#include "support.h"

#include "algorithms/primitives.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <sys/wait.h>
#include <vector>

namespace msdm::test {

namespace fs = std::filesystem;

std::string shared_data(const std::string& relative) {
  fs::path root(MSDM_SHARED_DATA);
  if (!fs::is_directory(root)) return "";
  return (root / relative).string();
}

bool require_shared(const char* what) {
  if (fs::is_directory(MSDM_SHARED_DATA)) return true;
  std::cout << "SKIPPED: " << what << " needs ../shared/data (" << MSDM_SHARED_DATA
            << " is absent)" << std::endl;
  return false;
}

std::string temp_path(const std::string& name) {
  fs::create_directories(MSDM_TEST_TMP);
  return (fs::path(MSDM_TEST_TMP) / name).string();
}

Mesh make_sphere(double radius, int levels) { return make_icosphere(radius, levels); }

Mesh make_cylinder(double radius, double height, int around, int along) {
  Mesh mesh;
  std::vector<Mesh::VertexHandle> vh;
  for (int j = 0; j <= along; ++j)
    for (int i = 0; i < around; ++i) {
      double a = 2.0 * M_PI * i / around;
      vh.push_back(mesh.add_vertex(Mesh::Point(radius * std::cos(a), radius * std::sin(a), height * j / along)));
    }
  auto id = [&](int i, int j) { return vh[j * around + (i % around)]; };
  for (int j = 0; j < along; ++j)
    for (int i = 0; i < around; ++i) {
      mesh.add_face(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      mesh.add_face(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  return mesh;
}

Mesh make_plane(double size, int n) {
  Mesh mesh;
  std::vector<Mesh::VertexHandle> vh;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) vh.push_back(mesh.add_vertex(Mesh::Point(size * i / n, size * j / n, 0.0)));
  auto id = [&](int i, int j) { return vh[j * (n + 1) + i]; };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      mesh.add_face(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      mesh.add_face(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  return mesh;
}

Mesh make_patch(const std::function<Mesh::Point(double, double)>& map, double extent, double spacing,
                double jitter, unsigned seed) {
  const int n = int(std::ceil(extent / spacing)) + 2;
  const double h = spacing * std::sqrt(3.0) / 2.0;
  const int rows = int(std::ceil(extent / h)) + 2;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-jitter * spacing, jitter * spacing);
  Mesh mesh;
  std::map<std::pair<int, int>, Mesh::VertexHandle> id;
  auto uv = [&](int i, int j) { return std::pair<double, double>((i + 0.5 * (j & 1)) * spacing, j * h); };
  // Centre first so that it is vertex 0, unjittered.
  id[{0, 0}] = mesh.add_vertex(map(0.0, 0.0));
  for (int j = -rows; j <= rows; ++j)
    for (int i = -n; i <= n; ++i) {
      if (i == 0 && j == 0) continue;
      auto [x, y] = uv(i, j);
      if (std::hypot(x, y) > extent) continue;
      id[{i, j}] = mesh.add_vertex(map(x + u(rng), y + u(rng)));
    }
  auto get = [&](int i, int j, Mesh::VertexHandle& v) {
    auto it = id.find({i, j});
    if (it == id.end()) return false;
    v = it->second;
    return true;
  };
  for (int j = -rows; j < rows; ++j)
    for (int i = -n; i < n; ++i) {
      // Row j+1 is shifted by half a spacing when j is even.
      Mesh::VertexHandle a, b, c, d;
      const int s = (j & 1) ? 1 : 0;
      if (get(i, j, a) && get(i + 1, j, b) && get(i + s, j + 1, c)) mesh.add_face(a, b, c);
      if (get(i + 1, j, a) && get(i + s + 1, j + 1, b) && get(i + s, j + 1, d)) mesh.add_face(a, b, d);
    }
  return mesh;
}

void write_soup_obj(const Mesh& mesh, const std::string& path) {
  std::ofstream out(path);
  out.precision(17);
  for (auto f : mesh.faces())
    for (auto v : mesh.fv_range(f)) out << "v " << mesh.point(v)[0] << " " << mesh.point(v)[1] << " " << mesh.point(v)[2] << "\n";
  for (std::size_t f = 0; f < mesh.n_faces(); ++f) out << "f " << 3 * f + 1 << " " << 3 * f + 2 << " " << 3 * f + 3 << "\n";
}

void append_moved(Mesh& mesh, const Mesh& part, const Mesh::Point& shift) {
  std::vector<Mesh::VertexHandle> vh;
  for (auto v : part.vertices()) vh.push_back(mesh.add_vertex(part.point(v) + shift));
  for (auto f : part.faces()) {
    std::vector<Mesh::VertexHandle> corners;
    for (auto v : part.fv_range(f)) corners.push_back(vh[v.idx()]);
    mesh.add_face(corners);
  }
}

Mesh add_noise(const Mesh& mesh, double amplitude, unsigned seed) {
  Mesh out = mesh;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-amplitude, amplitude);
  for (auto v : out.vertices()) {
    auto p = out.point(v);
    for (int k = 0; k < 3; ++k) p[k] += u(rng);
    out.set_point(v, p);
  }
  return out;
}

Mesh pile_vertices(const Mesh& mesh, int every) {
  Mesh out = mesh;
  const Mesh::Point apex = out.point(Mesh::VertexHandle(0));
  for (int v = every; v < int(out.n_vertices()); v += every) out.set_point(Mesh::VertexHandle(v), apex);
  return out;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int run_tool(const std::string& args, std::string* out, std::string* err) {
  static int counter = 0;
  std::string o = temp_path("tool_out_" + std::to_string(::getpid()) + "_" + std::to_string(counter));
  std::string e = temp_path("tool_err_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  std::string cmd = std::string("\"") + MSDM_TOOL + "\" " + args + " >\"" + o + "\" 2>\"" + e + "\" </dev/null";
  int status = std::system(cmd.c_str());
  if (out) *out = slurp(o);
  if (err) *err = slurp(e);
  fs::remove(o);
  fs::remove(e);
  if (status == -1 || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

}  // namespace msdm::test
