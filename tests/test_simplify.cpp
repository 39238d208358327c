// Perceptually bounded decimation: the control loop, the OpenMesh Decimater
// modules and the `msdm simplify` command-line contract (issue 3).
#include "control/decimater_modules.h"
#include "control/simplify.h"
#include "metric/baselines.h"
#include "metric/engine.h"
#include "metric/mesh_io.h"
#include "metric/msdm2.h"
#include "support.h"

#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <set>

using namespace msdm;
using nlohmann::json;

namespace {

/// A bumpy sphere: curvature varies over the surface, so collapses differ in cost.
Mesh bumpy_sphere(int levels) {
  Mesh m = test::make_sphere(1.0, levels);
  for (auto v : m.vertices()) {
    auto& p = m.point(v);
    const double bump = 1.0 + 0.08 * std::sin(5 * p[0]) * std::sin(4 * p[1] + 1) * std::cos(3 * p[2]);
    p *= bump;
  }
  return m;
}

double from_scratch(const Mesh& reference, const Mesh& mesh) {
  return msdm2_direction(Surface::from_mesh(reference), Surface::from_mesh(mesh)).value;
}

}  // namespace

TEST_CASE("simplify: the budget holds, the reported score is re-measured, a larger budget removes more") {
  const Mesh reference = bumpy_sphere(3);  // 642 vertices
  std::size_t previous = reference.n_vertices() + 1;
  for (double budget : {0.05, 0.15, 0.3}) {
    for (CollapseOrder order : {CollapseOrder::perceptual, CollapseOrder::quadric}) {
      Mesh mesh = reference;
      SimplifyOptions opt;
      opt.max_msdm2 = budget;
      opt.order = order;
      const SimplifyResult res = simplify(reference, mesh, opt);
      INFO("budget " << budget << (order == CollapseOrder::quadric ? " quadric" : " perceptual"));
      CHECK(res.value <= budget);
      CHECK(res.value == from_scratch(reference, mesh));
      CHECK(std::fabs(res.tracked_value - res.value) <= 1e-12);  // the engine followed every collapse
      CHECK(res.vertices_out == mesh.n_vertices());
      CHECK(res.vertices_in - res.vertices_out == res.collapses);
      CHECK(res.refused_by_budget > 0);  // the budget, not the topology, stopped it
      if (order == CollapseOrder::perceptual) {
        CHECK(res.vertices_out < previous);
        previous = res.vertices_out;
      }
    }
  }
}

TEST_CASE("simplify: a symmetric budget holds in both orders and is stricter than the one-direction budget") {
  const Mesh reference = bumpy_sphere(3);
  for (CollapseOrder order : {CollapseOrder::perceptual, CollapseOrder::quadric}) {
    INFO((order == CollapseOrder::quadric ? "quadric" : "perceptual"));
    Mesh mesh = reference;
    SimplifyOptions opt;
    opt.max_msdm2 = 0.15;
    opt.order = order;
    opt.symmetric = true;
    const SimplifyResult res = simplify(reference, mesh, opt);
    const Msdm2Result full = msdm2(Surface::from_mesh(reference), Surface::from_mesh(mesh), true);
    CHECK(res.value == full.value);  // re-measured symmetric score
    CHECK(res.value <= 0.15);
    CHECK(std::fabs(res.tracked_value - res.value) <= 1e-12);  // the engine followed both directions
    CHECK(res.refused_by_budget > 0);
    CHECK(res.collapses > 0);
    // The two directions differ, and each one is a real share of the budget.
    CHECK(full.forward.value != full.backward.value);
    CHECK(full.backward.value > 0.0);
  }
}

TEST_CASE("simplify: an MSDM budget (projection mode) holds in both orders, re-measured by msdm()") {
  const Mesh reference = bumpy_sphere(3);
  std::size_t previous = reference.n_vertices() + 1;
  for (double budget : {0.1, 0.3}) {
    for (CollapseOrder order : {CollapseOrder::perceptual, CollapseOrder::quadric}) {
      INFO("budget " << budget << (order == CollapseOrder::quadric ? " quadric" : " perceptual"));
      Mesh mesh = reference;
      SimplifyOptions opt;
      opt.metric = EngineMetric::msdm;
      opt.max_msdm = budget;
      opt.order = order;
      const SimplifyResult res = simplify(reference, mesh, opt);
      MsdmOptions mo;
      mo.project = true;
      CHECK(res.value == msdm::msdm(Surface::from_mesh(reference), Surface::from_mesh(mesh), mo).value);
      CHECK(res.value <= budget);
      // The tracked score equals msdm() of the working state (tests/test_engine);
      // the rebuilt mesh's halfedge order can move it where eq. 11 has exact
      // nearest-neighbour ties (this sphere is symmetric), by little.
      CHECK(std::fabs(res.tracked_value - res.value) <= 0.01 * budget);
      CHECK(res.runs <= 2);
      CHECK(res.refused_by_budget > 0);
      if (order == CollapseOrder::perceptual) {
        CHECK(res.vertices_out < previous);  // a larger budget removes more
        previous = res.vertices_out;
      }
    }
  }
  SimplifyOptions mixed;
  mixed.metric = EngineMetric::msdm;
  mixed.max_msdm2 = 0.1;
  Mesh mesh = reference;
  CHECK_THROWS_AS(simplify(reference, mesh, mixed), Error);
}

TEST_CASE("msdm simplify --max-msdm and --max-mos (seed curve): JSON, and compare on the written file agrees") {
  const std::string in = test::temp_path("simplify_msdm_in.off");
  const std::string out = test::temp_path("simplify_msdm_out.off");
  save_mesh(in, bumpy_sphere(3));
  std::string o, e;
  REQUIRE(test::run_tool("simplify \"" + in + "\" \"" + out + "\" --max-msdm 0.2 --json", &o, &e) == 0);
  const json j = json::parse(o);
  CHECK(j["metric"] == "msdm");
  CHECK(j["budget"] == 0.2);
  CHECK(j["value"].get<double>() <= 0.2);
  CHECK(j["vertices"]["output"].get<int>() < 642);
  std::string c;
  REQUIRE(test::run_tool("compare \"" + in + "\" \"" + out + "\" --metric msdm --project --json", &c) == 0);
  CHECK(json::parse(c)["value"].get<double>() == j["value"].get<double>());
  // An opinion-score budget through the seed's curve (eq. 17) is an MSDM budget.
  REQUIRE(test::run_tool("simplify \"" + in + "\" \"" + out + "\" --max-mos 0.3 --json", &o, &e) == 0);
  const json m = json::parse(o);
  CHECK(m["metric"] == "msdm");
  CHECK(m["max_mos"] == 0.3);
  CHECK(std::fabs(m["budget"].get<double>() - psychometric_inverse(0.3)) <= 1e-12);
  CHECK(m["mos"].get<double>() <= 0.3 + 1e-12);
  CHECK(std::fabs(m["mos"].get<double>() - psychometric(m["value"].get<double>())) <= 1e-15);
}

TEST_CASE("simplify: 1 and 2 threads give the same mesh and score; on 2 a coarse mesh's what-ifs share two engines") {
  const Mesh reference = bumpy_sphere(3);  // 642 vertices: what-ifs far below a thread team's size
  struct Case {
    const char* name;
    SimplifyOptions opt;
    int engines_on_two;  // expected on 2 threads
  };
  std::vector<Case> cases;
  {
    SimplifyOptions o;
    o.target_vertices = 160;
    cases.push_back({"MSDM2 to a count", o, 2});
    o.geometry_cap = 0.5;
    cases.push_back({"MSDM2 to a count, capped", o, 2});
  }
  {
    SimplifyOptions o;
    o.max_msdm2 = 0.2;
    cases.push_back({"MSDM2 budget", o, 2});
    o.symmetric = true;
    cases.push_back({"symmetric MSDM2 budget (one engine: its directions run side by side)", o, 1});
  }
  {
    SimplifyOptions o;
    o.metric = EngineMetric::msdm;
    o.max_msdm = 0.3;
    cases.push_back({"MSDM budget", o, 2});
  }
  for (Case& c : cases) {
    INFO(c.name);
    Mesh one = reference, two = reference;
    c.opt.msdm2.threads = c.opt.msdm.threads = 1;
    const SimplifyResult r1 = simplify(reference, one, c.opt);
    c.opt.msdm2.threads = c.opt.msdm.threads = 2;
    const SimplifyResult r2 = simplify(reference, two, c.opt);
    CHECK(r1.engines == 1);
    CHECK(r2.engines == c.engines_on_two);
    CHECK(r1.collapses > 100);
    CHECK(r2.collapses == r1.collapses);
    CHECK(r2.value == r1.value);
    CHECK(r2.tracked_value == r1.tracked_value);
    REQUIRE(two.n_vertices() == one.n_vertices());
    REQUIRE(two.n_faces() == one.n_faces());
    bool same = true;
    for (auto v : one.vertices()) same = same && one.point(v) == two.point(v);
    for (auto f : one.faces()) {
      auto a = one.fv_begin(f), b = two.fv_begin(Mesh::FaceHandle(f.idx()));
      for (int k = 0; k < 3; ++k, ++a, ++b) same = same && a->idx() == b->idx();
    }
    CHECK(same);
  }
}

TEST_CASE("simplify: perceptual order keeps fewer vertices than quadric order at the same budget") {
  const Mesh reference = bumpy_sphere(3);
  Mesh a = reference, b = reference;
  SimplifyOptions opt;
  opt.max_msdm2 = 0.2;
  opt.order = CollapseOrder::perceptual;
  const SimplifyResult p = simplify(reference, a, opt);
  opt.order = CollapseOrder::quadric;
  const SimplifyResult q = simplify(reference, b, opt);
  MESSAGE("budget 0.2: perceptual " << p.vertices_out << " vertices, quadric " << q.vertices_out);
  CHECK(p.vertices_out <= q.vertices_out);
}

TEST_CASE("simplify: progress is reported while the collapses are ranked, from 0 to every vertex") {
  // In perceptual order each vertex's candidate is a what-if of the engine:
  // the silent phase before the first collapse. The callbacks are the only
  // way a caller (the command-line tool, on a terminal) can show it.
  const Mesh reference = bumpy_sphere(2);  // 162 vertices
  std::vector<std::pair<std::size_t, std::size_t>> calls;
  Mesh mesh = reference;
  SimplifyOptions opt;
  opt.target_vertices = 100;
  opt.ranking_progress = [&](std::size_t ranked, std::size_t total) { calls.emplace_back(ranked, total); };
  const SimplifyResult res = simplify(reference, mesh, opt);
  CHECK(res.vertices_out == 100);
  REQUIRE(calls.size() >= 2);
  CHECK(calls.front() == std::make_pair(std::size_t(0), reference.n_vertices()));
  CHECK(calls.back() == std::make_pair(reference.n_vertices(), reference.n_vertices()));
  for (std::size_t i = 1; i < calls.size(); ++i) {
    CHECK(calls[i].first >= calls[i - 1].first);
    CHECK(calls[i].second == reference.n_vertices());
  }
}

TEST_CASE("simplify: a target count is reached; boundaries stay, no normal flips, manifold output") {
  // A bumpy open patch (height field): its boundary must stay where it is and
  // no face may turn upside down.
  Mesh reference = test::make_plane(2.0, 24);
  for (auto v : reference.vertices()) {
    auto& p = reference.point(v);
    p[2] = 0.1 * std::sin(3 * p[0]) * std::cos(2 * p[1]);
  }
  std::vector<Mesh::Point> boundary;
  for (auto v : reference.vertices())
    if (reference.is_boundary(v)) boundary.push_back(reference.point(v));
  for (CollapseOrder order : {CollapseOrder::perceptual, CollapseOrder::quadric}) {
    Mesh mesh = reference;
    SimplifyOptions opt;
    opt.order = order;
    opt.target_vertices = 200;
    const SimplifyResult res = simplify(reference, mesh, opt);
    CHECK(res.vertices_out == 200);
    CHECK(res.value == from_scratch(reference, mesh));
    std::size_t kept = 0;
    for (auto v : mesh.vertices())
      if (mesh.is_boundary(v))
        for (const auto& p : boundary) kept += mesh.point(v) == p;
    CHECK(kept == boundary.size());
    for (auto f : mesh.faces()) {
      auto fv = mesh.fv_begin(f);
      const auto a = mesh.point(*fv), b = mesh.point(*++fv), c = mesh.point(*++fv);
      const auto n = (b - a) % (c - a);
      CHECK(n[2] >= -1e-12 * n.norm());  // none turned upside down
    }
    for (auto e : mesh.edges()) CHECK(!(mesh.is_boundary(e) && !mesh.is_boundary(mesh.halfedge_handle(e, 0)) &&
                                        !mesh.is_boundary(mesh.halfedge_handle(e, 1))));
    for (auto v : mesh.vertices()) CHECK(mesh.is_manifold(v));
  }
}

TEST_CASE("simplify: quadrics are area-weighted, so their errors scale as the fourth power of the size") {
  // A face's plane quadric weighted by its area (Garland-Heckbert) gives
  // area * distance^2: scaling the mesh by 2 multiplies every error by 16
  // exactly (powers of two round exactly) and leaves the order unchanged;
  // unweighted quadrics would give 4.
  const Mesh reference = bumpy_sphere(3);
  Mesh doubled = reference;
  for (auto v : doubled.vertices()) doubled.point(v) *= 2.0;
  SimplifyOptions opt;
  opt.order = CollapseOrder::quadric;
  opt.target_vertices = 200;
  Mesh a = reference, b = doubled;
  const SimplifyResult ra = simplify(reference, a, opt);
  const SimplifyResult rb = simplify(doubled, b, opt);
  REQUIRE(ra.max_quadric_error > 0.0);
  CHECK(rb.max_quadric_error == 16.0 * ra.max_quadric_error);
  REQUIRE(a.n_vertices() == b.n_vertices());
  bool same = true;
  for (auto v : a.vertices()) same = same && b.point(v) == 2.0 * a.point(v);
  CHECK(same);
}

TEST_CASE("simplify: a closed component stops at a tetrahedron, never two faces on the same three vertices") {
  // OpenMesh's is_collapse_ok allows collapsing an edge of a tetrahedron
  // (every one of its 12 halfedges); the collapse leaves two faces on the same
  // three vertices, back to back. A sphere with a tetrahedron and an
  // octahedron beside it, simplified as far as it goes.
  Mesh reference = bumpy_sphere(2);
  auto add = [&reference](std::vector<Mesh::Point> pts, const std::vector<std::array<int, 3>>& faces) {
    std::vector<Mesh::VertexHandle> v;
    for (const auto& p : pts) v.push_back(reference.add_vertex(p));
    for (const auto& f : faces) REQUIRE(reference.add_face(v[f[0]], v[f[1]], v[f[2]]).is_valid());
  };
  add({{3, 0, 0}, {3.3, 0, 0}, {3, 0.3, 0}, {3, 0, 0.3}}, {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}});
  add({{0, 3.3, 0}, {0, 2.7, 0}, {0.3, 3, 0}, {-0.3, 3, 0}, {0, 3, 0.3}, {0, 3, -0.3}},
      {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}});
  for (CollapseOrder order : {CollapseOrder::perceptual, CollapseOrder::quadric}) {
    CAPTURE(int(order));
    Mesh mesh = reference;
    SimplifyOptions opt;
    opt.order = order;
    opt.target_vertices = 3;  // below what any closed surface can keep
    simplify(reference, mesh, opt);
    // Three closed components, each at least a tetrahedron, none two-faced.
    std::set<std::array<int, 3>> seen;
    std::size_t twice = 0, faces = 0;
    for (auto f : mesh.faces()) {
      std::array<int, 3> c{};
      int k = 0;
      for (auto v : mesh.fv_range(f)) c[k++] = v.idx();
      std::sort(c.begin(), c.end());
      twice += !seen.insert(c).second;
      ++faces;
    }
    CHECK(twice == 0);
    std::size_t vertices = 0;
    for (auto v : mesh.vertices()) vertices += !mesh.is_isolated(v);
    CHECK(vertices == 12);  // three tetrahedra: nothing closed goes below 4 vertices
    CHECK(faces == 12);
    for (auto e : mesh.edges()) CHECK(!mesh.is_boundary(e));
  }
}

TEST_CASE("simplify: the geometry cap bounds every collapse's quadric error and keeps the shape closer") {
  const Mesh reference = bumpy_sphere(3);  // 642 vertices
  SimplifyOptions opt;
  opt.target_vertices = 120;
  opt.relax_sweeps = 0;  // the collapses' own trade-off (relaxation lowers both after it)
  auto run = [&](CollapseOrder order, double cap, Mesh* out) {
    SimplifyOptions o = opt;
    o.order = order;
    o.geometry_cap = cap;
    *out = reference;
    return simplify(reference, *out, o);
  };
  Mesh plain, quadric, capped, loose;
  const SimplifyResult p = run(CollapseOrder::perceptual, 0.0, &plain);
  const SimplifyResult q = run(CollapseOrder::quadric, 0.0, &quadric);
  const SimplifyResult c = run(CollapseOrder::perceptual, 0.5, &capped);
  const SimplifyResult l = run(CollapseOrder::perceptual, 1e12, &loose);
  CHECK(p.start_cap == 0.0);
  CHECK(p.final_cap == 0.0);
  CHECK(q.max_quadric_error > 0.0);
  // The cap's unit is the largest quadric error of quadric-order decimation
  // to the same count; the cap only grows, and bounds every collapse made.
  CHECK(c.start_cap == 0.5 * q.max_quadric_error);
  CHECK(c.final_cap >= c.start_cap);
  CHECK((c.cap_raises == 0) == (c.final_cap == c.start_cap));
  CHECK(c.max_quadric_error <= c.final_cap);
  CHECK(c.vertices_out == 120);
  CHECK(c.value == from_scratch(reference, capped));
  // Without the cap, the perceptual order makes collapses far beyond it.
  CHECK(p.max_quadric_error > c.final_cap);
  // A cap that never binds changes nothing.
  CHECK(l.cap_raises == 0);
  CHECK(l.value == p.value);
  REQUIRE(loose.n_vertices() == plain.n_vertices());
  bool same = true;
  for (auto v : plain.vertices()) same = same && plain.point(v) == loose.point(v);
  CHECK(same);
  // The point of it: nearer the input's shape than the uncapped order, for a
  // higher (worse) score.
  const Surface r = Surface::from_mesh(reference);
  const double h_plain = hausdorff(r, Surface::from_mesh(plain)).symmetric.rms;
  const double h_capped = hausdorff(r, Surface::from_mesh(capped)).symmetric.rms;
  MESSAGE("120 vertices: MSDM2 " << p.value << " -> " << c.value << " with the cap; Hausdorff RMS " << h_plain
                                 << " -> " << h_capped);
  CHECK(h_capped < h_plain);
  CHECK(c.value >= p.value);

  // Unset, the factor is kDefaultGeometryCap with a count and the perceptual
  // order (the same mesh as set so), else none; 0 is none.
  SimplifyOptions unset = opt;
  CHECK(geometry_cap_factor(unset) == kDefaultGeometryCap);
  Mesh by_default = reference, by_hand;
  const SimplifyResult u = simplify(reference, by_default, unset);
  const SimplifyResult h = run(CollapseOrder::perceptual, kDefaultGeometryCap, &by_hand);
  CHECK(u.start_cap == h.start_cap);
  CHECK(u.start_cap > 0.0);
  CHECK(u.value == h.value);
  REQUIRE(by_default.n_vertices() == by_hand.n_vertices());
  bool identical = true;
  for (auto v : by_hand.vertices()) identical = identical && by_hand.point(v) == by_default.point(v);
  CHECK(identical);
  unset.order = CollapseOrder::quadric;
  CHECK(geometry_cap_factor(unset) == 0.0);
  unset.order = CollapseOrder::perceptual;
  unset.target_vertices = 0;
  unset.max_msdm2 = 0.3;
  CHECK(geometry_cap_factor(unset) == 0.0);
  unset.geometry_cap = 0.0;
  unset.target_vertices = 120;
  unset.max_msdm2 = 0.0;
  CHECK(geometry_cap_factor(unset) == 0.0);

  // Refused: no target count, the quadric order, a negative factor.
  SimplifyOptions bad;
  bad.geometry_cap = 0.5;
  bad.max_msdm2 = 0.3;
  Mesh m = reference;
  CHECK_THROWS_AS(simplify(reference, m, bad), Error);
  bad.max_msdm2 = 0.0;
  bad.target_vertices = 100;
  bad.order = CollapseOrder::quadric;
  CHECK_THROWS_AS(simplify(reference, m, bad), Error);
  bad.order = CollapseOrder::perceptual;
  bad.geometry_cap = -1.0;
  CHECK_THROWS_AS(simplify(reference, m, bad), Error);
}

TEST_CASE("simplify: relaxation moves kept vertices toward the input, never raises the score, keeps the rest") {
  const Mesh reference = bumpy_sphere(3);  // 642 vertices
  auto run = [&](int sweeps, SimplifyOptions o, Mesh* out) {
    o.relax_sweeps = sweeps;
    *out = reference;
    return simplify(reference, *out, o);
  };
  SimplifyOptions count;
  count.target_vertices = 160;
  Mesh still, relaxed;
  const SimplifyResult s = run(0, count, &still);
  std::vector<std::pair<std::size_t, std::size_t>> calls;
  SimplifyOptions watched = count;
  watched.relax_progress = [&](std::size_t visited, std::size_t total) { calls.emplace_back(visited, total); };
  const SimplifyResult r = run(2, watched, &relaxed);
  CHECK(s.relax_sweeps == 0);
  CHECK(s.relax_tried == 0);
  CHECK(r.relax_sweeps >= 1);
  CHECK(r.relax_tried > 0);
  CHECK(r.relax_moved > 0);
  CHECK(r.relax_moved <= r.relax_tried);
  REQUIRE(!calls.empty());
  CHECK(calls.back().first == calls.back().second);
  // The same collapses first, bit for bit: relaxation starts from the
  // unrelaxed run's state and only lowers it.
  CHECK(r.collapses == s.collapses);
  CHECK(r.relax_from == s.tracked_value);
  CHECK(r.tracked_value < r.relax_from);
  CHECK(r.value == from_scratch(reference, relaxed));
  CHECK(std::fabs(r.tracked_value - r.value) <= 1e-12);  // the engine followed every move
  CHECK(r.value < s.value);
  // Only positions changed: the same faces; moved vertices stay within their
  // ring, faces keep their side, the bounding box is the input's.
  REQUIRE(relaxed.n_vertices() == still.n_vertices());
  REQUIRE(relaxed.n_faces() == still.n_faces());
  std::size_t moved = 0;
  for (auto v : still.vertices()) {
    const auto a = still.point(v), b = relaxed.point(v);
    if (a == b) continue;
    ++moved;
    double longest = 0.0;
    for (auto w : still.vv_range(v)) longest = std::max(longest, (still.point(w) - a).norm());
    CHECK((b - a).norm() <= 2.0 * longest);  // two sweeps, each at most the ring's longest edge
  }
  CHECK(moved > 0);
  for (auto f : still.faces()) {
    auto a = still.fv_begin(f), b = relaxed.fv_begin(Mesh::FaceHandle(f.idx()));
    Mesh::Point p[3], q[3];
    for (int k = 0; k < 3; ++k, ++a, ++b) {
      REQUIRE(a->idx() == b->idx());
      p[k] = still.point(*a);
      q[k] = relaxed.point(*b);
    }
    CHECK((((p[1] - p[0]) % (p[2] - p[0])) | ((q[1] - q[0]) % (q[2] - q[0]))) > 0.0);
  }
  const BoundingBox box = Surface::from_mesh(reference).bbox, after = Surface::from_mesh(relaxed).bbox;
  CHECK(after.min == box.min);
  CHECK(after.max == box.max);
  // The point of it: the survivors sit nearer the input's surface.
  const Surface rs = Surface::from_mesh(reference);
  const double h_still = hausdorff(rs, Surface::from_mesh(still)).symmetric.rms;
  const double h_relaxed = hausdorff(rs, Surface::from_mesh(relaxed)).symmetric.rms;
  MESSAGE("160 vertices: MSDM2 " << s.value << " -> " << r.value << " relaxed (" << r.relax_moved << " of "
                                 << r.relax_tried << " tries kept); Hausdorff RMS " << h_still << " -> " << h_relaxed);
  CHECK(h_relaxed < h_still);

  // A budget stays met; quadric order to a count follows no metric and is
  // not relaxed; a negative count of sweeps is refused.
  // With a budget, the lower score admits more collapses: rounds of
  // collapses and relaxation keep fewer vertices within the same budget.
  SimplifyOptions budget;
  budget.max_msdm2 = 0.2;
  Mesh m;
  const SimplifyResult b0 = run(0, budget, &m);
  const SimplifyResult b = run(2, budget, &m);
  CHECK(r.relax_rounds == 1);  // to a count: one relaxation at the end
  CHECK(b.relax_rounds >= 1);
  CHECK(b.relax_tried > 0);
  CHECK(b.value <= 0.2);
  CHECK(b.value == from_scratch(reference, m));
  CHECK(std::fabs(b.tracked_value - b.value) <= 1e-12);
  MESSAGE("budget 0.2: " << b0.vertices_out << " vertices unrelaxed, " << b.vertices_out << " in "
                         << b.relax_rounds << " rounds of relaxation");
  // Here the first relaxation admits enough collapses for a second round
  // (a round of fewer than 1 in 200 of the vertices left ends them).
  CHECK(b.relax_rounds > 1);
  CHECK(b.vertices_out < b0.vertices_out);
  SimplifyOptions quadric = count;
  quadric.order = CollapseOrder::quadric;
  CHECK(run(2, quadric, &m).relax_sweeps == 0);
  CHECK_THROWS_AS(run(-1, count, &m), Error);
}

TEST_CASE("simplify: relaxation keeps boundary vertices and those on the bounding box where they are") {
  Mesh reference = test::make_plane(2.0, 24);
  for (auto v : reference.vertices()) {
    auto& p = reference.point(v);
    p[2] = 0.1 * std::sin(3 * p[0]) * std::cos(2 * p[1]);
  }
  SimplifyOptions o;
  o.target_vertices = 200;
  o.relax_sweeps = 0;
  Mesh still = reference, relaxed = reference;
  simplify(reference, still, o);
  o.relax_sweeps = 3;
  const SimplifyResult r = simplify(reference, relaxed, o);
  CHECK(r.relax_moved > 0);
  const BoundingBox box = Surface::from_mesh(reference).bbox;
  std::size_t fixed = 0;
  for (auto v : still.vertices()) {
    const auto p = still.point(v);
    if (still.is_boundary(v) || box.on_face(Vec3(p[0], p[1], p[2]))) {
      ++fixed;
      CHECK(relaxed.point(v) == p);
    }
  }
  CHECK(fixed > 0);
}

TEST_CASE("decimater modules: combined with OpenMesh's quadric and normal-flipping modules, the engine stays exact") {
  const Mesh reference = bumpy_sphere(3);
  SUBCASE("binary budget module") {
    Mesh mesh = reference;
    mesh.request_face_normals();
    mesh.update_face_normals();
    Msdm2Engine engine(reference, mesh);
    OpenMesh::Decimater::DecimaterT<Mesh> decimater(mesh);
    OpenMesh::Decimater::ModQuadricT<Mesh>::Handle quadric;
    OpenMesh::Decimater::ModNormalFlippingT<Mesh>::Handle flipping;
    ModMsdm2BudgetT<Mesh>::Handle budget;
    decimater.add(quadric);
    decimater.add(flipping);
    decimater.add(budget);
    decimater.module(quadric).unset_max_err();
    decimater.module(budget).set_engine(&engine, 0.15);
    REQUIRE(decimater.initialize());
    const std::size_t collapses = decimater.decimate_to(50);
    CHECK(collapses > 100);
    CHECK(decimater.module(budget).vetoed() > 0);
    CHECK(std::fabs(engine.value() - from_scratch(reference, mesh)) <= 1e-12);
    // OpenMesh evaluates a veto when the candidate is queued: the value may
    // pass the budget by what stale vetoes let through (documented); the
    // control loop simplify() is what guarantees it.
    MESSAGE("binary module: " << collapses << " collapses, MSDM2 " << engine.value() << " (budget 0.15)");
    CHECK(engine.value() < 0.3);
  }
  SUBCASE("float cost module as the priority") {
    Mesh mesh = reference;
    mesh.request_face_normals();
    mesh.update_face_normals();
    Msdm2Engine engine(reference, mesh);
    OpenMesh::Decimater::DecimaterT<Mesh> decimater(mesh);
    OpenMesh::Decimater::ModNormalFlippingT<Mesh>::Handle flipping;
    ModMsdm2CostT<Mesh>::Handle cost;
    decimater.add(flipping);
    decimater.add(cost);
    decimater.module(cost).set_engine(&engine);
    REQUIRE(decimater.initialize());
    const std::size_t collapses = decimater.decimate_to(300);
    CHECK(collapses == reference.n_vertices() - 300);
    CHECK(std::fabs(engine.value() - from_scratch(reference, mesh)) <= 1e-12);
  }
}

TEST_CASE("msdm simplify: JSON contract, and compare on the written file gives the reported value") {
  const std::string in = test::temp_path("simplify_in.off");
  const std::string out = test::temp_path("simplify_out.ply");
  save_mesh(in, bumpy_sphere(3));
  std::string o, e;
  REQUIRE(test::run_tool("simplify \"" + in + "\" \"" + out + "\" --max-msdm2 0.2 --json", &o, &e) == 0);
  const json j = json::parse(o);
  CHECK(j["input"] == in);
  CHECK(j["output"] == out);
  CHECK(j["metric"] == "msdm2");
  CHECK(j["budget"] == 0.2);
  CHECK(j["value"].get<double>() <= 0.2);
  CHECK(j["vertices"]["input"] == 642);
  CHECK(j["vertices"]["output"].get<int>() < 642);
  CHECK(j["faces"]["input"] == 1280);
  CHECK(j["collapses"] == 642 - j["vertices"]["output"].get<int>());
  CHECK(j["seconds"].get<double>() >= 0.0);
  std::string c;
  REQUIRE(test::run_tool("compare \"" + in + "\" \"" + out + "\" --json", &c) == 0);
  CHECK(json::parse(c)["value"].get<double>() == j["value"].get<double>());
  // Relaxation by default (2 sweeps); --relax 0 leaves it out.
  CHECK(j["relax"]["sweeps"].get<int>() >= 1);
  CHECK(j["relax"]["rounds"].get<int>() >= 1);
  CHECK(j["relax"]["moved"].get<int>() <= j["relax"]["tried"].get<int>());
  CHECK(j["relax"]["tracked_after"].get<double>() <= j["relax"]["tracked_before"].get<double>());
  REQUIRE(test::run_tool("simplify \"" + in + "\" \"" + out + "\" --max-msdm2 0.2 --relax 0 --json", &o, &e) == 0);
  CHECK(!json::parse(o).contains("relax"));
  CHECK(json::parse(o)["vertices"]["output"].get<int>() >= j["vertices"]["output"].get<int>());

  REQUIRE(test::run_tool("simplify \"" + in + "\" \"" + out + "\" --max-msdm2 0.2 --symmetric --json", &o, &e) == 0);
  const json s = json::parse(o);
  CHECK(s["metric"] == "msdm2_symmetric");
  CHECK(s["value"].get<double>() <= 0.2);
  REQUIRE(test::run_tool("compare \"" + in + "\" \"" + out + "\" --symmetric --json", &c) == 0);
  CHECK(json::parse(c)["value"].get<double>() == s["value"].get<double>());

  REQUIRE(test::run_tool("simplify \"" + in + "\" \"" + out + "\" --target-ratio 0.5 --order quadric --json", &o) == 0);
  CHECK(json::parse(o)["vertices"]["output"] == 321);
  CHECK(json::parse(o)["budget"].is_null());

  REQUIRE(test::run_tool("simplify \"" + in + "\" \"" + out + "\" --target-vertices 200 --geometry-cap 0.5 --json", &o) ==
          0);
  const json g = json::parse(o);
  CHECK(g["vertices"]["output"] == 200);
  CHECK(g["geometry_cap"]["factor"] == 0.5);
  CHECK(g["geometry_cap"]["max_quadric_error"].get<double>() <= g["geometry_cap"]["final"].get<double>());
  CHECK(g["geometry_cap"]["start"].get<double>() > 0.0);
  REQUIRE(test::run_tool("compare \"" + in + "\" \"" + out + "\" --json", &c) == 0);
  CHECK(json::parse(c)["value"].get<double>() == g["value"].get<double>());

  // A count without --geometry-cap takes the default factor: the same file as
  // --geometry-cap 0.7; --geometry-cap 0 turns it off, and a budget has none.
  const std::string explicit_out = test::temp_path("simplify_cap07.off"), default_out = test::temp_path("simplify_capdef.off");
  REQUIRE(test::run_tool("simplify \"" + in + "\" \"" + explicit_out + "\" --target-vertices 200 --geometry-cap 0.7", &o) ==
          0);
  REQUIRE(test::run_tool("simplify \"" + in + "\" \"" + default_out + "\" --target-vertices 200 --json", &o) == 0);
  const json d = json::parse(o);
  CHECK(d["geometry_cap"]["factor"] == kDefaultGeometryCap);
  CHECK(d["geometry_cap"]["start"].get<double>() > 0.0);
  CHECK(test::slurp(default_out) == test::slurp(explicit_out));
  REQUIRE(test::run_tool("simplify \"" + in + "\" \"" + out + "\" --target-vertices 200 --geometry-cap 0 --json", &o) == 0);
  CHECK(!json::parse(o).contains("geometry_cap"));
  CHECK(json::parse(o)["vertices"]["output"] == 200);
  CHECK(!j.contains("geometry_cap"));
}

TEST_CASE("msdm simplify to STL: the value reported is the written file's, bit for bit; isolated vertices are refused") {
  // STL renumbers the vertices in the order they first appear in the faces;
  // simplify numbers its result so, and measures that.
  const std::string in = test::temp_path("simplify_stl_in.off"), out = test::temp_path("simplify_stl_out.stl");
  save_mesh(in, bumpy_sphere(3));
  std::string o, e, c;
  for (const char* args : {" --max-msdm2 0.2 --json", " --target-ratio 0.3 --order quadric --json"}) {
    REQUIRE(test::run_tool("simplify \"" + in + "\" \"" + out + "\"" + args, &o, &e) == 0);
    const json j = json::parse(o);
    REQUIRE(test::run_tool("compare \"" + in + "\" \"" + out + "\" --json", &c) == 0);
    CHECK(json::parse(c)["value"].get<double>() == j["value"].get<double>());
    CHECK(json::parse(c)["vertices"]["test"] == j["vertices"]["output"]);
  }
  // An input with an isolated vertex (simplify keeps it; STL cannot): refused
  // before any work, nothing written.
  Mesh lone = bumpy_sphere(3);
  lone.add_vertex(Mesh::Point(0.0, 0.0, 0.0));
  const std::string lone_in = test::temp_path("simplify_stl_lone.off"), lone_out = test::temp_path("simplify_lone.stl");
  save_mesh(lone_in, lone);
  std::filesystem::remove(lone_out);
  CHECK(test::run_tool("simplify \"" + lone_in + "\" \"" + lone_out + "\" --target-ratio 0.5", &o, &e) == 1);
  CHECK(e.find("1 isolated vertex, which simplify keeps, would be lost") != std::string::npos);
  CHECK(!std::filesystem::exists(lone_out));
}

TEST_CASE("msdm simplify: a target it cannot reach, or that removes nothing, gets a note with the count written") {
  const std::string in = test::temp_path("simplify_target_in.off"), out = test::temp_path("simplify_target_out.off");
  save_mesh(in, bumpy_sphere(2));  // 162 vertices
  std::string o, e;
  REQUIRE(test::run_tool("simplify \"" + in + "\" \"" + out + "\" --target-vertices 1 --order quadric --json", &o,
                         &e) == 0);
  const int left = json::parse(o)["vertices"]["output"].get<int>();
  CHECK(left >= 4);  // a closed surface stops at a tetrahedron at the least
  CHECK(int(load_mesh(out).n_vertices()) == left);
  CHECK(e.find("stopped at " + std::to_string(left) + " vertices, above the target of 1") != std::string::npos);
  REQUIRE(test::run_tool("simplify \"" + in + "\" \"" + out + "\" --target-vertices 500 --order quadric --json", &o,
                         &e) == 0);
  CHECK(json::parse(o)["collapses"] == 0);
  CHECK(e.find("the target of 500 vertices is not below the input's 162: nothing removed") != std::string::npos);
  REQUIRE(test::run_tool("simplify \"" + in + "\" \"" + out + "\" --target-vertices 100 --order quadric --json", &o,
                         &e) == 0);
  CHECK(json::parse(o)["vertices"]["output"] == 100);
  CHECK(e.find("target") == std::string::npos);
}

TEST_CASE("msdm simplify: usage errors exit 2, refused requests exit 1 with one line, inputs never overwritten") {
  const std::string in = test::temp_path("simplify_bad.off");
  save_mesh(in, test::make_sphere(1.0, 2));
  std::string o, e;
  CHECK(test::run_tool("simplify \"" + in + "\" out.off", &o, &e) == 2);  // no budget or target
  CHECK(test::run_tool("simplify \"" + in + "\" out.off --max-msdm2 0.1 --target-vertices 5", &o, &e) == 2);
  CHECK(test::run_tool("simplify \"" + in + "\" out.off --max-mos 0.3 --metric msdm2", &o, &e) == 2);
  CHECK(e.find("--calibration") != std::string::npos);
  CHECK(test::run_tool("simplify \"" + in + "\" out.off --max-msdm 0.1 --symmetric", &o, &e) == 2);
  CHECK(test::run_tool("simplify \"" + in + "\" out.off --max-msdm 0.1 --metric msdm", &o, &e) == 2);
  CHECK(test::run_tool("simplify \"" + in + "\" out.off --max-msdm2 0", &o, &e) == 2);
  CHECK(test::run_tool("simplify \"" + in + "\" \"" + in + "\" --target-ratio 0.5", &o, &e) == 1);
  CHECK(load_mesh(in).n_vertices() == 162);
  CHECK(test::run_tool("simplify missing.off out.off --target-ratio 0.5", &o, &e) == 1);
  CHECK(test::run_tool("simplify \"" + in + "\" out.off --target-ratio 1.5", &o, &e) == 2);
  CHECK(test::run_tool("simplify \"" + in + "\" out.off --max-msdm2 0.2 --geometry-cap 0.5", &o, &e) == 2);
  CHECK(e.find("--geometry-cap") != std::string::npos);
  CHECK(test::run_tool("simplify \"" + in + "\" out.off --target-ratio 0.5 --order quadric --geometry-cap 0.5", &o,
                       &e) == 2);
  CHECK(test::run_tool("simplify \"" + in + "\" out.off --target-ratio 0.5 --geometry-cap -1", &o, &e) == 2);
  CHECK(test::run_tool("simplify \"" + in + "\" out.off --target-ratio 0.5 --relax -1", &o, &e) == 2);
}

TEST_CASE("msdm simplify: a budget below the input's own score is refused, nothing written") {
  // A lone triangle lying on one face of a sphere, listed first: the sphere's
  // vertices there project onto it (lowest face index wins a tie, SPEC), and
  // its flat curvature differs from the sphere's, so the mesh does not score
  // 0 against itself (what the Stanford dragon's split non-manifold
  // triangles do, at a larger scale).
  const Mesh sphere = test::make_sphere(1.0, 3);
  Mesh m;
  const auto f0 = *sphere.faces().begin();
  std::vector<Mesh::VertexHandle> lone;
  for (auto v : sphere.fv_range(f0)) lone.push_back(m.add_vertex(sphere.point(v)));
  m.add_face(lone);
  std::vector<Mesh::VertexHandle> map;
  for (auto v : sphere.vertices()) map.push_back(m.add_vertex(sphere.point(v)));
  for (auto f : sphere.faces()) {
    std::vector<Mesh::VertexHandle> t;
    for (auto v : sphere.fv_range(f)) t.push_back(map[v.idx()]);
    m.add_face(t);
  }
  const double self = from_scratch(m, m);
  REQUIRE(self > 1e-3);
  const std::string in = test::temp_path("simplify_self.off");
  const std::string out = test::temp_path("simplify_self_out.off");
  save_mesh(in, m);
  std::filesystem::remove(out);
  std::string o, e;
  CHECK(test::run_tool("simplify \"" + in + "\" \"" + out + "\" --max-msdm2 " + std::to_string(self / 2), &o, &e) == 1);
  CHECK(e.find("against itself") != std::string::npos);
  CHECK(!std::filesystem::exists(out));
}
