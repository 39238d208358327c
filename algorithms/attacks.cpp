#include "algorithms/attacks.h"

#include "algorithms/decimate.h"
#include "algorithms/distortions.h"
#include "algorithms/quantize.h"
#include "algorithms/watermark.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

namespace msdm {

Similarity random_similarity(std::uint64_t seed, double extent) {
  SplitMix64 rng(seed);
  auto normal = [&] {
    // Box-Muller; 1 - uniform() is in (0, 1].
    const double u = 1.0 - rng.uniform(), v = rng.uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * M_PI * v);
  };
  double q[4];
  double n2 = 0.0;
  do {
    n2 = 0.0;
    for (double& c : q) {
      c = normal();
      n2 += c * c;
    }
  } while (n2 < 1e-12);
  const double inv = 1.0 / std::sqrt(n2);
  const double w = q[0] * inv, x = q[1] * inv, y = q[2] * inv, z = q[3] * inv;
  Similarity s;
  const double r[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                          {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                          {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) s.rotation[i][j] = r[i][j];
  s.scale = std::exp(std::log(0.5) + rng.uniform() * (std::log(2.0) - std::log(0.5)));
  for (int c = 0; c < 3; ++c) s.translation[c] = (2.0 * rng.uniform() - 1.0) * extent;
  return s;
}

void apply_similarity(Mesh& mesh, const Similarity& s) {
  for (auto v : mesh.vertices()) {
    const Mesh::Point p = mesh.point(v);
    Mesh::Point q;
    for (int i = 0; i < 3; ++i)
      q[i] = s.scale * (s.rotation[i][0] * p[0] + s.rotation[i][1] * p[1] + s.rotation[i][2] * p[2]) +
             s.translation[i];
    mesh.set_point(v, q);
  }
}

Mesh reorder_vertices(const Mesh& mesh, std::uint64_t seed, std::vector<int>* permutation) {
  SplitMix64 rng(seed);
  const std::size_t n = mesh.n_vertices();
  std::vector<int> order(n);  // new index -> old index
  std::iota(order.begin(), order.end(), 0);
  for (std::size_t i = n; i > 1; --i) std::swap(order[i - 1], order[rng.below(i)]);
  std::vector<int> new_of_old(n);
  for (std::size_t i = 0; i < n; ++i) new_of_old[order[i]] = int(i);
  std::vector<int> faces(mesh.n_faces());
  std::iota(faces.begin(), faces.end(), 0);
  for (std::size_t i = faces.size(); i > 1; --i) std::swap(faces[i - 1], faces[rng.below(i)]);

  Mesh out;
  out.reserve(n, mesh.n_edges(), mesh.n_faces());
  for (std::size_t i = 0; i < n; ++i) out.add_vertex(mesh.point(mesh.vertex_handle(unsigned(order[i]))));
  std::vector<Mesh::VertexHandle> fv;
  for (int f : faces) {
    fv.clear();
    for (auto v : mesh.fv_range(mesh.face_handle(unsigned(f)))) fv.push_back(out.vertex_handle(unsigned(new_of_old[v.idx()])));
    // Starting the face at another corner keeps its orientation.
    std::rotate(fv.begin(), fv.begin() + rng.below(fv.size()), fv.end());
    if (!out.add_face(fv).is_valid())
      throw Error("reordering: OpenMesh refused face " + std::to_string(f) + " in the new order");
  }
  if (permutation) *permutation = order;
  return out;
}

namespace {
double diagonal_of(const Mesh& m) {
  Mesh::Point lo = m.point(*m.vertices_begin()), hi = lo;
  for (auto v : m.vertices()) {
    lo.minimize(m.point(v));
    hi.maximize(m.point(v));
  }
  return (hi - lo).norm();
}
}  // namespace

Mesh decimate_quadric_step(const Mesh& mesh, std::size_t target_vertices) {
  Mesh c = mesh;
  decimate_quadric(c, target_vertices);
  return c;
}

std::vector<Attack> standard_attacks(std::uint64_t seed, SimplifyStep simplify_step) {
  if (!simplify_step) simplify_step = decimate_quadric_step;
  std::vector<Attack> list;
  for (double a : {0.001, 0.003, 0.005})
    list.push_back({"noise", a, true, true, [a, seed](const Mesh& m) {
                      Mesh c = m;
                      add_uniform_noise(c, a, seed);
                      return c;
                    }});
  for (int it : {10, 30, 50})
    list.push_back({"smoothing", double(it), true, true, [it](const Mesh& m) {
                      Mesh c = m;
                      taubin_smooth(c, it);
                      return c;
                    }});
  for (int q = 8; q <= 12; ++q)
    list.push_back({"quantization", double(q), true, true, [q](const Mesh& m) {
                      Mesh c = m;
                      quantize_positions(c, q);
                      return c;
                    }});
  for (double f : {0.5, 0.25})
    list.push_back({"simplification", f, true, false, [f, simplify_step](const Mesh& m) {
                      return simplify_step(m, std::size_t(std::llround(f * double(m.n_vertices()))));
                    }});
  {
    Attack a{"similarity", 0.0, true, true, nullptr};
    a.apply = [seed](const Mesh& m) {
      Mesh c = m;
      apply_similarity(c, random_similarity(seed, diagonal_of(m)));
      return c;
    };
    // The parameter reported is the scale factor of the transform.
    a.parameter = random_similarity(seed, 1.0).scale;
    list.push_back(std::move(a));
  }
  list.push_back({"reordering", 0.0, false, false, [seed](const Mesh& m) { return reorder_vertices(m, seed); }});
  return list;
}

}  // namespace msdm
