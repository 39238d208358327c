// The incremental engine equals a from-scratch evaluation after every kind of
// edit (issue: "Exactness"), and its what-if leaves the state untouched.
#include "metric/engine.h"
#include "metric/mesh_io.h"
#include "metric/msdm.h"
#include "metric/msdm2.h"
#include "metric/tracker_support.h"
#include "support.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <random>

using namespace msdm;

namespace {

/// From-scratch MSDM2 of the working mesh's current state (deleted elements
/// are left out by Surface::from_mesh), in the directions the engine follows:
/// `forward` iterates the working mesh, `backward` the reference.
struct Scratch {
  Msdm2Direction forward, backward;
  double value = 0.0;
};

Scratch scratch(const Mesh& reference, const Mesh& working, const Msdm2Options& opt,
                Msdm2Sides sides = Msdm2Sides::forward) {
  const Surface r = Surface::from_mesh(reference), d = Surface::from_mesh(working);
  Scratch out;
  if (sides != Msdm2Sides::backward) out.forward = msdm2_direction(r, d, opt);
  if (sides != Msdm2Sides::forward) out.backward = msdm2_direction(d, r, opt);
  out.value = sides == Msdm2Sides::forward    ? out.forward.value
              : sides == Msdm2Sides::backward ? out.backward.value
                                              : msdm2(r, d, true, opt).value;
  return out;
}

double worst_difference(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double worst = 0.0;
  for (std::size_t v = 0; v < a.size(); ++v) worst = std::max(worst, std::fabs(a[v] - b[v]));
  return worst;
}

/// MSDM in projection mode of the working mesh's current state, from scratch.
MsdmResult scratch_msdm(const Mesh& reference, const Mesh& working, MsdmOptions opt) {
  opt.project = true;
  return msdm::msdm(Surface::from_mesh(reference), Surface::from_mesh(working), opt);
}

void check_equal_msdm(const Msdm2Engine& engine, const MsdmResult& full, const char* when) {
  INFO(when);
  const MsdmResult& e = engine.msdm_result();
  CHECK(std::fabs(engine.value() - full.value) <= 1e-12);
  CHECK(std::fabs(e.moment_L - full.moment_L) <= 1e-12);
  CHECK(std::fabs(e.moment_C - full.moment_C) <= 1e-12);
  CHECK(std::fabs(e.moment_S - full.moment_S) <= 1e-12);
  CHECK(e.windows == full.windows);
  CHECK(e.samples == full.samples);
  CHECK(worst_difference(e.local, full.local) <= 1e-12);
}

void check_equal(const Msdm2Engine& engine, const Scratch& full, const char* when) {
  INFO(when);
  CHECK(std::fabs(engine.value() - full.value) <= 1e-12);
  CHECK(engine.samples() == full.forward.samples + full.backward.samples);
  if (engine.sides() != Msdm2Sides::backward) {
    CHECK(std::fabs(engine.score().forward - full.forward.value) <= 1e-12);
    CHECK(worst_difference(engine.local(), full.forward.local) <= 1e-12);
  }
  if (engine.sides() != Msdm2Sides::forward) {
    CHECK(std::fabs(engine.score().backward - full.backward.value) <= 1e-12);
    CHECK(worst_difference(engine.backward_local(), full.backward.local) <= 1e-12);
  }
}

/// A random halfedge whose collapse OpenMesh allows, or an invalid handle.
Mesh::HalfedgeHandle random_collapse(Mesh& mesh, std::mt19937& rng) {
  std::uniform_int_distribution<int> pick(0, int(mesh.n_halfedges()) - 1);
  for (int attempt = 0; attempt < 200; ++attempt) {
    const Mesh::HalfedgeHandle h(pick(rng));
    if (mesh.status(mesh.edge_handle(h)).deleted()) continue;
    if (mesh.is_collapse_ok(h)) return h;
  }
  return Mesh::HalfedgeHandle();
}

/// Moves 1 to 4 vertices of a neighbourhood by up to `amplitude` per coordinate.
std::vector<int> random_move(Mesh& mesh, std::mt19937& rng, double amplitude) {
  std::uniform_int_distribution<int> pick(0, int(mesh.n_vertices()) - 1);
  std::uniform_real_distribution<double> offset(-amplitude, amplitude);
  std::vector<int> moved;
  Mesh::VertexHandle v(pick(rng));
  while (mesh.status(v).deleted()) v = Mesh::VertexHandle(pick(rng));
  moved.push_back(v.idx());
  int extra = int(rng() % 4);
  for (auto q : mesh.vv_range(v))
    if (extra-- > 0) moved.push_back(q.idx());
  for (int m : moved) {
    auto& p = mesh.point(Mesh::VertexHandle(m));
    p += Mesh::Point(offset(rng), offset(rng), offset(rng));
  }
  return moved;
}

/// Everything an engine reports, to compare states bit for bit.
struct EngineState {
  Msdm2Score score;
  std::size_t samples = 0;
  std::vector<double> local, backward_local, msdm_local;
  double moments[3] = {0, 0, 0};
  /// Bit for bit (a direction the engine does not follow reads NaN).
  bool operator==(const EngineState& o) const {
    auto same = [](double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; };
    return same(score.value, o.score.value) && same(score.pooled_sum, o.score.pooled_sum) &&
           score.counted == o.score.counted && same(score.forward, o.score.forward) &&
           same(score.backward, o.score.backward) && samples == o.samples && local == o.local &&
           backward_local == o.backward_local && msdm_local == o.msdm_local && same(moments[0], o.moments[0]) &&
           same(moments[1], o.moments[1]) && same(moments[2], o.moments[2]);
  }
};

EngineState state_of(const Msdm2Engine& e) {
  EngineState s;
  s.score = e.score();
  s.samples = e.samples();
  if (e.metric() == EngineMetric::msdm) {
    s.msdm_local = e.msdm_result().local;
    s.moments[0] = e.msdm_result().moment_L;
    s.moments[1] = e.msdm_result().moment_C;
    s.moments[2] = e.msdm_result().moment_S;
    return s;
  }
  if (e.sides() != Msdm2Sides::backward) s.local = e.local();
  if (e.sides() != Msdm2Sides::forward) s.backward_local = e.backward_local();
  return s;
}

/// 1,000+ random edits (collapses and moves, mixed), compared with a
/// from-scratch evaluation after every batch; every 10th collapse is first
/// asked as a what-if, which must predict the committed score and leave the
/// state as it was; three in 10 are made as trials kept (try_collapse,
/// keep_collapse: the trial's score is the committed one, bit for bit), two
/// in 10 as trials undone first (undo_collapse, the state as it was, bit for
/// bit), then made. Of the moves, a third are made as trials and kept
/// (try_moved, keep_moved) and a third as trials undone (undo_moved after
/// the vertices are put back), which must leave the state as it was, bit
/// for bit. Returns the windows an edit walked, on average.
double random_edits(const Mesh& reference, Mesh working, int edits, int batch, double amplitude, unsigned seed,
                  Msdm2Sides sides = Msdm2Sides::forward, bool use_msdm = false) {
  Msdm2Options opt;
  opt.threads = 2;
  MsdmOptions msdm_opt;
  msdm_opt.threads = 2;
  std::unique_ptr<Msdm2Engine> owner = use_msdm ? std::make_unique<Msdm2Engine>(reference, working, msdm_opt)
                                                : std::make_unique<Msdm2Engine>(reference, working, opt, sides);
  Msdm2Engine& engine = *owner;
  auto check = [&](const char* when) {
    if (use_msdm) check_equal_msdm(engine, scratch_msdm(reference, working, msdm_opt), when);
    else check_equal(engine, scratch(reference, working, opt, sides), when);
  };
  check("initial state");
  std::mt19937 rng(seed), trial_rng(seed + 1);
  int collapses = 0, moves = 0, what_ifs = 0, kept = 0, undone = 0, kept_collapses = 0, undone_collapses = 0;
  double walked = 0.0;
  for (int e = 1; e <= edits; ++e) {
    if (rng() % 3 != 0) {
      const Mesh::HalfedgeHandle h = random_collapse(working, rng);
      if (!h.is_valid()) continue;
      const int slot = collapses % 10;
      if (slot >= 1 && slot <= 3) {
        const Msdm2Score tried = engine.try_collapse(h);
        engine.keep_collapse();
        walked += double(engine.walked());
        CHECK(tried.value == engine.value());
        CHECK(tried.pooled_sum == engine.score().pooled_sum);
        ++kept_collapses;
      } else if (slot >= 4 && slot <= 5) {
        const EngineState before = state_of(engine);
        engine.try_collapse(h);
        engine.undo_collapse();
        CHECK(state_of(engine) == before);
        engine.collapse(h);
        walked += double(engine.walked());
        ++undone_collapses;
      } else if (slot == 0) {
        const Msdm2Score before = engine.score();
        const Msdm2Score predicted = engine.score_after_collapse(h);
        const Msdm2Score after_trial = engine.score();
        CHECK(after_trial.value == before.value);  // untouched, bit for bit
        CHECK(after_trial.pooled_sum == before.pooled_sum);
        if (sides != Msdm2Sides::forward && !use_msdm) CHECK(after_trial.backward == before.backward);
        engine.collapse(h);
        walked += double(engine.walked());
        CHECK(std::fabs(predicted.value - engine.value()) <= 1e-12);
        CHECK(predicted.counted == engine.score().counted);
        ++what_ifs;
      } else {
        engine.collapse(h);
        walked += double(engine.walked());
      }
      ++collapses;
    } else {
      const int kind = int(trial_rng() % 3);  // 0 moved(), 1 a trial kept, 2 a trial undone
      const std::vector<Mesh::Point> old_points(working.points(), working.points() + working.n_vertices());
      const EngineState before = kind == 2 ? state_of(engine) : EngineState{};
      const std::vector<int> moved = random_move(working, rng, amplitude);
      if (kind == 0) {
        engine.moved(moved);
      } else {
        engine.try_moved(moved);
        if (kind == 1) {
          engine.keep_moved();
          ++kept;
        } else {
          for (int v : moved) working.set_point(Mesh::VertexHandle(v), old_points[std::size_t(v)]);
          engine.undo_moved();
          CHECK(state_of(engine) == before);
          ++undone;
        }
      }
      walked += double(engine.walked());
      ++moves;
    }
    if (e % batch == 0) check("after a batch of edits");
  }
  check("final state");
  MESSAGE("edits: " << collapses << " collapses (" << what_ifs << " what-ifs, " << kept_collapses
                    << " trials kept, " << undone_collapses << " undone), " << moves << " moves (" << kept
                    << " trials kept, " << undone << " undone)");
  CHECK(kept > 0);
  CHECK(undone > 0);
  CHECK(kept_collapses > 0);
  CHECK(undone_collapses > 0);
  CHECK(collapses + moves >= edits * 9 / 10);
  return walked / std::max(1, collapses + moves);
}

/// A plane whose vertices (every third row and column, inside) lose two
/// opposite faces of their six: each is then met by two fans of faces, with
/// two boundary gaps.
Mesh pinched_plane() {
  const Mesh plane = test::make_plane(1.0, 16);
  std::vector<char> drop(plane.n_faces(), 0);
  int pinched = 0;
  for (auto v : plane.vertices()) {
    if (plane.is_boundary(v) || v.idx() % 3 != 0 || (v.idx() / 17) % 3 != 1) continue;
    std::vector<int> faces;
    for (auto f : plane.vf_range(v)) faces.push_back(f.idx());
    if (faces.size() != 6) continue;
    bool free = true;
    for (int f : faces) free = free && !drop[std::size_t(f)];
    if (!free) continue;
    drop[std::size_t(faces[0])] = drop[std::size_t(faces[3])] = 1;
    ++pinched;
  }
  REQUIRE(pinched >= 10);
  Mesh out;
  for (auto v : plane.vertices()) out.add_vertex(plane.point(v));
  for (auto f : plane.faces()) {
    if (drop[std::size_t(f.idx())]) continue;
    std::vector<Mesh::VertexHandle> corners;
    for (auto v : plane.fv_range(f)) corners.push_back(Mesh::VertexHandle(v.idx()));
    REQUIRE(out.add_face(corners).is_valid());
  }
  int two_gaps = 0;
  for (auto v : out.vertices()) {
    int gaps = 0;
    for (auto h : out.voh_range(v)) gaps += out.is_boundary(h);
    two_gaps += gaps >= 2;
  }
  REQUIRE(two_gaps >= 10);
  return out;
}

/// Random legal collapses of `mesh`, each first predicted by collapsed_ring()
/// for its to-vertex and every neighbour of its from-vertex, then made, and
/// the prediction compared with append_ring() on the collapsed mesh: the same
/// targets in the same order and the same betas, bit for bit. Returns the
/// collapses made; `multi_fan` counts the predicted rings of vertices met by
/// several fans of faces (more than one outgoing halfedge without a face).
int check_collapsed_rings(Mesh mesh, int collapses, unsigned seed, int* multi_fan = nullptr) {
  std::vector<Vec3> points;
  for (auto v : mesh.vertices()) points.push_back(Vec3(mesh.point(v)[0], mesh.point(v)[1], mesh.point(v)[2]));
  std::mt19937 rng(seed);
  int made = 0, mismatched = 0, fans = 0;
  for (int c = 0; c < collapses; ++c) {
    const Mesh::HalfedgeHandle h = random_collapse(mesh, rng);
    if (!h.is_valid()) break;
    const Mesh::VertexHandle v0 = mesh.from_vertex_handle(h), v1 = mesh.to_vertex_handle(h);
    std::vector<Mesh::VertexHandle> affected{v1};
    for (auto q : mesh.vv_range(v0))
      if (q != v1) affected.push_back(q);
    std::vector<std::vector<int>> targets(affected.size());
    std::vector<std::vector<double>> betas(affected.size());
    for (std::size_t i = 0; i < affected.size(); ++i) collapsed_ring(mesh, h, affected[i], points, targets[i], betas[i]);
    mesh.collapse(h);
    ++made;
    for (std::size_t i = 0; i < affected.size(); ++i) {
      std::vector<int> t;
      std::vector<double> b;
      append_ring(mesh, affected[i], points, t, b);
      int gaps = 0;
      for (auto x : mesh.voh_range(affected[i])) gaps += mesh.is_boundary(x);
      fans += gaps > 1;
      if (!(t == targets[i] && b == betas[i])) ++mismatched;
    }
  }
  CHECK(mismatched == 0);
  if (multi_fan) *multi_fan = fans;
  return made;
}

}  // namespace

TEST_CASE("engine: a what-if's rings are the rings OpenMesh's collapse leaves, in its order") {
  // The order matters: windows are walked in ring order, and SPEC's tie
  // rules (MSDM's nearest neighbours, eq. 11) go by the walk's order.
  CHECK(check_collapsed_rings(test::make_sphere(1.0, 3), 500, 3) == 500);
  CHECK(check_collapsed_rings(test::make_plane(1.0, 20), 300, 5) == 300);  // boundaries
  CHECK(check_collapsed_rings(test::make_cylinder(0.3, 1.0, 24, 12), 200, 7) == 200);  // two boundary loops
  if (test::require_shared("rings after collapses on the cow"))
    CHECK(check_collapsed_rings(load_mesh(test::shared_data("mepp2/cow.off")), 2000, 9) == 2000);
  // Vertices where two fans of faces meet (two boundary gaps; OpenMesh keeps
  // them, and raw scans such as the Stanford dragon have them): the ring goes
  // on past each gap the way the collapsed mesh's links go, at the to-vertex
  // and the corners too, whose first halfedge and links the collapse resets.
  int multi_fan = 0;
  CHECK(check_collapsed_rings(pinched_plane(), 300, 11, &multi_fan) >= 100);
  MESSAGE(multi_fan << " of the rings checked were of vertices met by several fans");
  CHECK(multi_fan > 50);
}

TEST_CASE("engine: a fresh engine equals the one-shot evaluation") {
  const Mesh reference = test::make_sphere(1.0, 3);
  Mesh working = test::add_noise(reference, 0.01, 3);
  Msdm2Options opt;
  Msdm2Engine engine(reference, working, opt);
  check_equal(engine, scratch(reference, working, opt), "fresh");
  CHECK(engine.value() > 0.0);
}

TEST_CASE("engine: zero self-distance; a moved vertex makes it positive, moving it back restores it bit for bit") {
  const Mesh reference = test::make_sphere(1.0, 3);
  Mesh working = reference;
  Msdm2Engine engine(reference, working);
  const double zero = engine.value();  // rounding of the projections only
  CHECK(zero <= 1e-15);
  const Mesh::VertexHandle v(10);
  const Mesh::Point p = working.point(v);
  working.point(v) = p * 1.01;
  engine.moved({10});
  CHECK(engine.value() > 0.0);
  CHECK(engine.value() > 1e-6);
  working.point(v) = p;
  engine.moved({10});
  CHECK(engine.value() == zero);
}

namespace {

/// An engine of kind 0 (MSDM2 forward), 1 (symmetric) or 2 (MSDM) over `working`.
std::unique_ptr<Msdm2Engine> engine_of_kind(int kind, const Mesh& reference, Mesh& working) {
  if (kind == 2) return std::make_unique<Msdm2Engine>(reference, working, MsdmOptions{});
  const Msdm2Sides sides = kind == 0 ? Msdm2Sides::forward : Msdm2Sides::symmetric;
  return std::make_unique<Msdm2Engine>(reference, working, Msdm2Options{}, sides);
}

}  // namespace

TEST_CASE("engine: a trial move undone equals the move made back, bit for bit; misuse is refused") {
  const Mesh reference = test::make_sphere(1.0, 3);
  for (int kind = 0; kind < 3; ++kind) {
    INFO("engine " << kind << " (forward, symmetric, MSDM)");
    Mesh a = reference, b = reference;
    const std::unique_ptr<Msdm2Engine> ea = engine_of_kind(kind, reference, a), eb = engine_of_kind(kind, reference, b);
    // Both meshes lose the same vertex first, so the states are not trivial.
    std::mt19937 rng(7);
    const Mesh::HalfedgeHandle h = random_collapse(a, rng);
    REQUIRE(h.is_valid());
    ea->collapse(h);
    eb->collapse(h);
    const EngineState start = state_of(*ea);
    const std::vector<int> moved{20, 21};
    std::vector<Mesh::Point> old;
    for (int v : moved) old.push_back(a.point(Mesh::VertexHandle(v)));
    auto displace = [&](Mesh& m, bool back) {
      for (std::size_t i = 0; i < moved.size(); ++i)
        m.set_point(Mesh::VertexHandle(moved[i]), back ? old[i] : old[i] * 1.02);
    };
    displace(a, false);
    displace(b, false);
    ea->try_moved(moved);
    eb->moved(moved);
    CHECK(state_of(*ea) == state_of(*eb));  // the trial's state is moved()'s
    CHECK(ea->value() > start.score.value);
    CHECK_THROWS_AS(ea->moved(moved), Error);      // a trial is open
    CHECK_THROWS_AS(ea->try_moved(moved), Error);  // only one at a time
    CHECK_THROWS_AS(ea->undo_moved(), Error);      // the vertices are not back yet
    {
      std::mt19937 other(11);
      const Mesh::HalfedgeHandle c = random_collapse(a, other);
      REQUIRE(c.is_valid());
      CHECK_THROWS_AS(ea->score_after_collapse(c), Error);  // nor a collapse, asked or made
      CHECK_THROWS_AS(ea->collapse(c), Error);
    }
    displace(a, true);
    displace(b, true);
    ea->undo_moved();
    eb->moved(moved);
    CHECK(state_of(*ea) == start);
    CHECK(state_of(*eb) == start);
    CHECK_THROWS_AS(ea->undo_moved(), Error);  // no trial open
    CHECK_THROWS_AS(ea->keep_moved(), Error);
    // And both go on alike.
    const Mesh::HalfedgeHandle g = random_collapse(a, rng);
    REQUIRE(g.is_valid());
    ea->collapse(g);
    eb->collapse(g);
    CHECK(state_of(*ea) == state_of(*eb));
  }
}

TEST_CASE("engine: a trial collapse kept equals the collapse made, bit for bit; undone, the state before; misuse is refused") {
  const Mesh reference = test::make_sphere(1.0, 3);
  for (int kind = 0; kind < 3; ++kind) {
    INFO("engine " << kind << " (forward, symmetric, MSDM)");
    Mesh a = test::add_noise(reference, 0.002, 3), b = a;
    const std::unique_ptr<Msdm2Engine> ea = engine_of_kind(kind, reference, a), eb = engine_of_kind(kind, reference, b);
    std::mt19937 rng(13);
    for (int round = 0; round < 20; ++round) {
      const Mesh::HalfedgeHandle h = random_collapse(a, rng);
      REQUIRE(h.is_valid());
      const EngineState before = state_of(*ea);
      const Mesh::VertexHandle v0 = a.from_vertex_handle(h);
      const Msdm2Score tried = ea->try_collapse(h);
      CHECK(!a.status(v0).deleted());  // the mesh waits for keep_collapse
      CHECK_THROWS_AS(ea->try_collapse(h), Error);  // one at a time
      CHECK_THROWS_AS(ea->score_after_collapse(h), Error);
      CHECK_THROWS_AS(ea->collapse(h), Error);
      CHECK_THROWS_AS(ea->moved({0}), Error);
      CHECK_THROWS_AS(ea->try_moved({0}), Error);
      CHECK_THROWS_AS(ea->after_collapse(), Error);
      if (round % 2 == 0) {
        ea->undo_collapse();
        CHECK(state_of(*ea) == before);
        ea->collapse(h);
      } else {
        ea->keep_collapse();
        CHECK(tried.value == ea->value());
      }
      eb->collapse(h);
      CHECK(state_of(*ea) == state_of(*eb));
      CHECK(a.status(v0).deleted());
      CHECK_THROWS_AS(ea->keep_collapse(), Error);  // none open
      CHECK_THROWS_AS(ea->undo_collapse(), Error);
    }
  }
}

TEST_CASE("engine: 1,200 random edits on a generated mesh equal from-scratch evaluations") {
  const Mesh reference = test::make_sphere(1.0, 4);  // 2,562 vertices
  random_edits(reference, test::add_noise(reference, 0.003, 5), 1200, 100, 0.004, 11);
}

TEST_CASE("engine: 1,000 random edits on a real mesh equal from-scratch evaluations") {
  if (!test::require_shared("engine exactness on the cow mesh")) return;
  const Mesh reference = load_mesh(test::shared_data("mepp2/cow.off"));
  // Start from the reference itself (as decimation does), edits then move it away.
  random_edits(reference, reference, 1000, 100, 0.002, 7);
}

TEST_CASE("engine: vertices piled at one point: exact, and an edit walks the windows it reaches along the surface") {
  // A writer that left a quarter of the vertices at one point: each keeps its
  // ring, so its faces are spikes to the rest of the surface, and the piled
  // vertices are within any radius of one another without being joined. An
  // edit beside one of them must not recompute the pile's curvatures and
  // windows, nor, through them, the windows of their neighbours all over the
  // surface: 2,138 windows per edit when every recomputed curvature counted
  // as changed, 649 with the unchanged ones left out, 48 once the crowded
  // radius queries follow the surface (SurfaceReach); the sphere itself 45.
  const Mesh sphere = test::make_sphere(1.0, 4);  // 2,562 vertices
  const Mesh piled = test::pile_vertices(sphere, 4);
  const int pile = 1 + (int(sphere.n_vertices()) - 1) / 4;
  const double sound = random_edits(sphere, sphere, 300, 50, 0.004, 29);
  const double walked = random_edits(piled, piled, 300, 50, 0.004, 29);
  MESSAGE("windows walked per edit: " << sound << " on the sphere, " << walked << " with a pile of " << pile);
  CHECK(walked < 1.5 * sound);
  // The other trackers' crowded queries (R's windows and D's curvature
  // regions backward, MSDM's curvature regions), exact against scratch.
  random_edits(piled, piled, 200, 50, 0.004, 31, Msdm2Sides::symmetric);
  random_edits(piled, test::add_noise(piled, 0.003, 7), 200, 50, 0.004, 37, Msdm2Sides::backward);
  random_edits(piled, piled, 200, 50, 0.004, 41, Msdm2Sides::forward, true);  // MSDM
}

TEST_CASE("engine: updates large enough to run as a thread team equal from-scratch evaluations") {
  // A finely tessellated thin tube: windows of ~100 samples at the largest
  // scale, so one edit's windows hold more than kParallelSamples samples and
  // are recomputed by a team of threads (the other tests' updates stay on one
  // thread).
  const Mesh reference = test::add_noise(test::make_cylinder(0.05, 1.0, 64, 400), 0.0003, 3);
  random_edits(reference, reference, 150, 50, 0.001, 19, Msdm2Sides::symmetric);
  random_edits(reference, reference, 150, 50, 0.001, 23, Msdm2Sides::forward, true);  // MSDM
}

TEST_CASE("engine: a collapse that shrinks the bounding box recomputes everything, exactly") {
  const Mesh reference = test::make_sphere(1.0, 3);
  Mesh working = reference;
  Msdm2Engine engine(reference, working);
  // The vertex of largest x defines the box; collapse it into a neighbour.
  Mesh::VertexHandle top(0);
  for (auto v : working.vertices())
    if (working.point(v)[0] > working.point(top)[0]) top = v;
  Mesh::HalfedgeHandle h = *working.voh_range(top).begin();
  REQUIRE(working.is_collapse_ok(h));
  const Msdm2Score predicted = engine.score_after_collapse(h);
  engine.collapse(h);
  const Scratch full = scratch(reference, working, {});
  check_equal(engine, full, "after the box shrank");
  CHECK(std::fabs(predicted.value - full.value) <= 1e-12);
  CHECK(full.value > 0.0);
}

TEST_CASE("engine: a what-if that changes the bounding box, rolled back, leaves later local edits exact") {
  const Mesh reference = test::make_sphere(1.0, 3);
  Mesh working = test::add_noise(reference, 0.003, 7);
  Msdm2Engine engine(reference, working, {}, Msdm2Sides::symmetric);
  // The vertex that bounds the box's longest side: collapsing it shrinks
  // maxdim, so every radius changes.
  Mesh::Point lo = working.point(Mesh::VertexHandle(0)), hi = lo;
  for (auto v : working.vertices()) lo.minimize(working.point(v)), hi.maximize(working.point(v));
  const Mesh::Point extent = hi - lo;
  const int axis = extent[0] >= extent[1] && extent[0] >= extent[2] ? 0 : extent[1] >= extent[2] ? 1 : 2;
  Mesh::VertexHandle top(0);
  for (auto v : working.vertices())
    if (working.point(v)[axis] > working.point(top)[axis]) top = v;
  const Mesh::HalfedgeHandle h = *working.voh_range(top).begin();
  REQUIRE(working.is_collapse_ok(h));
  const Msdm2Score before = engine.score();
  engine.score_after_collapse(h);  // maxdim shrinks in the trial: everything recomputed, then rolled back
  CHECK(engine.score().value == before.value);
  // Edits well inside the box: local updates, with the radii of the restored box.
  Mesh::VertexHandle middle(0);
  for (auto v : working.vertices())
    if (working.point(v).max_abs() < 0.7) middle = v;  // far from every side of the box
  const Msdm2Score restored = engine.score();
  working.point(middle) *= 1.01;
  engine.moved({middle.idx()});
  CHECK(engine.score().value != restored.value);
  check_equal(engine, scratch(reference, working, {}, Msdm2Sides::symmetric), "a move after the trial");
  const Mesh::HalfedgeHandle g = *working.voh_range(middle).begin();
  REQUIRE(working.is_collapse_ok(g));
  engine.collapse(g);
  check_equal(engine, scratch(reference, working, {}, Msdm2Sides::symmetric), "a collapse after the trial");
}

TEST_CASE("engine: backward direction (reference -> working), 1,200 random edits on a generated mesh") {
  const Mesh reference = test::make_sphere(1.0, 4);
  random_edits(reference, test::add_noise(reference, 0.003, 5), 1200, 100, 0.004, 13, Msdm2Sides::backward);
}

TEST_CASE("engine: symmetric MSDM2, 1,000 random edits on a real mesh equal from-scratch evaluations") {
  if (!test::require_shared("symmetric engine exactness on the cow mesh")) return;
  const Mesh reference = load_mesh(test::shared_data("mepp2/cow.off"));
  random_edits(reference, reference, 1000, 100, 0.002, 17, Msdm2Sides::symmetric);
}

TEST_CASE("engine: symmetric, the same state bit for bit on 1 and 2 threads through 300 random edits") {
  // With 2 threads the two directions update concurrently, each on a thread
  // of its own; with 1, one after the other. Nothing may depend on which.
  const Mesh reference = test::make_sphere(1.0, 3);
  Mesh working1 = reference, working2 = reference;
  Msdm2Options one, two;
  one.threads = 1;
  two.threads = 2;
  Msdm2Engine engine1(reference, working1, one, Msdm2Sides::symmetric);
  Msdm2Engine engine2(reference, working2, two, Msdm2Sides::symmetric);
  std::mt19937 rng1(5), rng2(5);
  int collapses = 0, moves = 0;
  for (int e = 0; e < 300; ++e) {
    if (e % 3 != 0) {
      const Mesh::HalfedgeHandle h1 = random_collapse(working1, rng1), h2 = random_collapse(working2, rng2);
      REQUIRE(h1 == h2);
      if (!h1.is_valid()) continue;
      if (e % 10 == 1) CHECK(engine1.score_after_collapse(h1).value == engine2.score_after_collapse(h2).value);
      engine1.collapse(h1);
      engine2.collapse(h2);
      ++collapses;
    } else {
      const std::vector<int> m1 = random_move(working1, rng1, 0.002), m2 = random_move(working2, rng2, 0.002);
      REQUIRE(m1 == m2);
      engine1.moved(m1);
      engine2.moved(m2);
      ++moves;
    }
    const Msdm2Score s1 = engine1.score(), s2 = engine2.score();
    REQUIRE(s1.forward == s2.forward);
    REQUIRE(s1.backward == s2.backward);
    REQUIRE(s1.pooled_sum == s2.pooled_sum);
  }
  CHECK(engine1.local() == engine2.local());
  CHECK(engine1.backward_local() == engine2.backward_local());
  CHECK(engine1.samples() == engine2.samples());
  CHECK(engine1.value() > 0.0);
  MESSAGE("edits: " << collapses << " collapses, " << moves << " moves");
  CHECK(collapses + moves >= 250);
}

TEST_CASE("engine: symmetric, zero self-distance and a moved vertex seen by both directions") {
  const Mesh reference = test::make_sphere(1.0, 3);
  Mesh working = reference;
  Msdm2Engine engine(reference, working, {}, Msdm2Sides::symmetric);
  CHECK(engine.score().forward <= 1e-15);
  CHECK(engine.score().backward <= 1e-15);
  const Mesh::VertexHandle v(10);
  working.point(v) *= 1.02;
  engine.moved({10});
  CHECK(engine.score().forward > 1e-6);
  CHECK(engine.score().backward > 1e-6);
  CHECK(engine.value() == 0.5 * (engine.score().forward + engine.score().backward));
  check_equal(engine, scratch(reference, working, {}, Msdm2Sides::symmetric), "moved");
}

TEST_CASE("engine: a move that grows the bounding box changes the backward search constants, exactly") {
  const Mesh reference = test::make_sphere(1.0, 3);
  Mesh working = reference;
  Msdm2Engine engine(reference, working, {}, Msdm2Sides::symmetric);
  Mesh::VertexHandle top(0);
  for (auto v : working.vertices())
    if (working.point(v)[0] > working.point(top)[0]) top = v;
  working.point(top)[0] += 0.05;
  const Msdm2Score before = engine.score();
  engine.moved({top.idx()});
  check_equal(engine, scratch(reference, working, {}, Msdm2Sides::symmetric), "box grown");
  CHECK(engine.score().backward > before.backward);
  // A what-if that shrinks the box back leaves everything as it was.
  Mesh::HalfedgeHandle h = *working.voh_range(top).begin();
  REQUIRE(working.is_collapse_ok(h));
  const Msdm2Score now = engine.score();
  const Msdm2Score predicted = engine.score_after_collapse(h);
  CHECK(engine.score().value == now.value);
  CHECK(engine.score().backward == now.backward);
  engine.collapse(h);
  check_equal(engine, scratch(reference, working, {}, Msdm2Sides::symmetric), "after the collapse");
  CHECK(std::fabs(predicted.value - engine.value()) <= 1e-12);
}

TEST_CASE("engine: MSDM in projection mode, 1,200 random edits on a generated mesh equal from-scratch msdm()") {
  const Mesh reference = test::make_sphere(1.0, 4);
  random_edits(reference, test::add_noise(reference, 0.003, 5), 1200, 100, 0.004, 19, Msdm2Sides::forward, true);
}

TEST_CASE("engine: MSDM in projection mode, 1,000 random edits on a real mesh equal from-scratch msdm()") {
  if (!test::require_shared("MSDM engine exactness on the cow mesh")) return;
  const Mesh reference = load_mesh(test::shared_data("mepp2/cow.off"));
  random_edits(reference, reference, 1000, 100, 0.002, 23, Msdm2Sides::forward, true);
}

TEST_CASE("engine: MSDM's reference-window cache (none, small and evicting, default) gives the same state bit for bit") {
  // The same edits (collapses each first asked as a what-if, and moves) with
  // no window kept, with room for a few dozen windows (fewer than an update
  // reads: slots replaced and windows not kept), and with the default room;
  // plain and Gaussian windows (weights stored). The cache holds the
  // reference's windows only, so every state must be the same to the bit,
  // and equal a from-scratch msdm().
  const Mesh reference = test::make_sphere(1.0, 4);
  const Mesh start = test::add_noise(reference, 0.003, 7);
  for (bool gaussian : {false, true}) {
    std::vector<std::vector<double>> locals;
    std::vector<double> values;
    for (std::size_t room : {std::size_t(0), std::size_t(2000), MsdmOptions{}.window_cache_points}) {
      INFO("gaussian " << gaussian << ", room " << room);
      MsdmOptions opt;
      opt.threads = 2;
      opt.gaussian = gaussian;
      opt.window_cache_points = room;
      Mesh working = start;
      Msdm2Engine engine(reference, working, opt);
      std::mt19937 rng(31);
      for (int e = 0; e < 150; ++e) {
        if (e % 4 == 3) {
          engine.moved(random_move(working, rng, 0.004));
          continue;
        }
        const Mesh::HalfedgeHandle h = random_collapse(working, rng);
        REQUIRE(h.is_valid());
        const double predicted = engine.score_after_collapse(h).value;
        engine.collapse(h);
        CHECK(predicted == engine.value());
      }
      check_equal_msdm(engine, scratch_msdm(reference, working, opt), "after the edits");
      locals.push_back(engine.msdm_result().local);
      values.push_back(engine.value());
    }
    CHECK(values[1] == values[0]);
    CHECK(values[2] == values[0]);
    CHECK(locals[1] == locals[0]);
    CHECK(locals[2] == locals[0]);
  }
}

TEST_CASE("engine: MSDM, zero self-distance; a moved vertex raises it; moving it back restores it") {
  const Mesh reference = test::make_sphere(1.0, 3);
  Mesh working = reference;
  Msdm2Engine engine(reference, working, MsdmOptions{});
  CHECK(engine.metric() == EngineMetric::msdm);
  const double zero = engine.value();  // each window against its own copy, up to projection rounding
  CHECK(zero <= 1e-15);
  CHECK(zero == scratch_msdm(reference, working, {}).value);
  const Mesh::Point p = working.point(Mesh::VertexHandle(10));
  working.point(Mesh::VertexHandle(10)) = p * 1.02;
  engine.moved({10});
  CHECK(engine.value() > 1e-4);
  working.point(Mesh::VertexHandle(10)) = p;
  engine.moved({10});
  CHECK(engine.value() == zero);
}

TEST_CASE("radius queries from many centres at once give the vertices of the queries centre by centre") {
  // SurfaceReach::add_near_all answers the centres an edit reached in one
  // pass over the grid's cells (with two distance shortcuts), or centre by
  // centre where crowded; it must list exactly the vertices that add_near()
  // of every centre lists: the trackers' windows and regions to recompute.
  const Mesh sphere = test::add_noise(test::make_sphere(1.0, 4), 0.002, 5);  // 2,562 vertices
  const Mesh piled = test::pile_vertices(sphere, 4);
  std::mt19937 rng(43);
  int union_cases = 0, crowded_cases = 0, cases = 0;
  for (const Mesh* mesh : {&sphere, &piled}) {
    const Surface s = Surface::from_mesh(*mesh);
    for (double cell : {0.02, 0.05, 0.15}) {
      SurfaceGrid grid;
      grid.build(s, cell);
      SurfaceReach one_by_one, together;
      UniqueList u1, u2;
      std::vector<int> expected, got, centres;
      for (int trial = 0; trial < 60; ++trial) {
        // A cluster of centres: vertices within `spread` of a random one (as
        // an edit's changed vertices and their rings), sometimes with a far
        // one (scattered centres).
        const int seed = std::uniform_int_distribution<int>(0, int(s.vertex_count()) - 1)(rng);
        const double spread = std::uniform_real_distribution<double>(0.0, 2.0 * cell)(rng);
        const double radius = cell * std::uniform_real_distribution<double>(0.3, 2.5)(rng);
        centres.clear();
        for (int v = 0; v < int(s.vertex_count()); ++v)
          if ((s.points[v] - s.points[seed]).norm() <= spread) centres.push_back(v);
        if (trial % 5 == 0) centres.push_back(std::uniform_int_distribution<int>(0, int(s.vertex_count()) - 1)(rng));
        BoxBuilder box;
        for (int v : centres) box.add(s.points[v]);
        (grid.grid().candidates(box.box.min, box.box.max, radius) <= kCrowdedQuery ? union_cases : crowded_cases)++;
        u1.start(s.vertex_count(), expected);
        for (int v : centres) one_by_one.add_near(grid.grid(), s, v, radius, u1);
        u2.start(s.vertex_count(), got);
        together.add_near_all(grid.grid(), s, centres, radius, u2);
        std::sort(expected.begin(), expected.end());
        std::sort(got.begin(), got.end());
        CHECK(got == expected);
        // The grid's own union walk, from positions that are not its
        // vertices (MSDM's window centres are projections): the vertices of
        // for_each_near() of each.
        std::vector<Vec3> queries;
        std::uniform_real_distribution<double> jitter(-0.5 * cell, 0.5 * cell);
        for (int v : centres) queries.push_back(s.points[v] + Vec3(jitter(rng), jitter(rng), jitter(rng)));
        BoxBuilder qbox;
        std::size_t own = 0;
        for (const Vec3& q : queries) {
          qbox.add(q);
          own += grid.grid().candidates(q, radius);
        }
        u1.start(s.vertex_count(), expected);
        for (const Vec3& q : queries) u1.add_near(grid.grid(), q, radius, s.points);
        u2.start(s.vertex_count(), got);
        grid.grid().for_each_near_any(
            queries.size(), [&](std::size_t i) -> const Vec3& { return queries[i]; }, qbox.box, radius, own, s.points,
            [&](int q) { u2.add(q); });
        std::sort(expected.begin(), expected.end());
        std::sort(got.begin(), got.end());
        CHECK(got == expected);
        ++cases;
      }
    }
  }
  MESSAGE(cases << " queries: " << union_cases << " answered as one union, " << crowded_cases
                << " with more than kCrowdedQuery vertices around them");
  CHECK(union_cases > 20);
  CHECK(crowded_cases > 20);
}
