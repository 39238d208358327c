// The `msdm compare` command-line contract (issue: command-line contract).
#include "metric/mesh_io.h"
#include "metric/surface.h"
#include "support.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <vector>

using namespace msdm;
using nlohmann::json;

namespace {
struct Files {
  std::string ref, same, coarse;
  Files() {
    ref = test::temp_path("cli_ref.off");
    same = test::temp_path("cli_noisy.ply");
    coarse = test::temp_path("cli_coarse.obj");
    save_mesh(ref, test::make_sphere(1.0, 3));
    save_mesh(same, test::add_noise(test::make_sphere(1.0, 3), 0.01, 5));
    save_mesh(coarse, test::make_sphere(1.0, 2));
  }
};
const Files& files() {
  static Files f;
  return f;
}
std::size_t lines_of(const std::string& s) { return std::count(s.begin(), s.end(), '\n'); }
}  // namespace

TEST_CASE("compare --json prints exactly one object with the contract's fields") {
  std::string out, err;
  REQUIRE(test::run_tool("compare \"" + files().ref + "\" \"" + files().same + "\" --json", &out, &err) == 0);
  CHECK(lines_of(out) == 1);
  const json j = json::parse(out);
  CHECK(j["reference"] == files().ref);
  CHECK(j["test"] == files().same);
  CHECK(j["metric"] == "msdm2");
  CHECK(j["value"].get<double>() > 0.0);
  CHECK(j["vertices"]["reference"] == 642);
  CHECK(j["vertices"]["test"] == 642);
  CHECK(j["seconds"].get<double>() >= 0.0);
  CHECK(j["load_seconds"].get<double>() > 0.0);  // reading two files takes time
  // MSDM2's steps: four, each measured, together within `seconds`.
  const json& p = j["msdm2_phases"];
  REQUIRE(p.is_object());
  CHECK(p.size() == 4);
  double steps = 0.0;
  for (const char* step : {"index", "projection", "curvature", "windows"}) {
    INFO(step);
    CHECK(p[step].get<double>() > 0.0);
    steps += p[step].get<double>();
  }
  CHECK(steps <= j["seconds"].get<double>());
}

TEST_CASE("--json with a path that is not UTF-8: the object is printed, its other bytes as U+FFFD") {
  // JSON strings hold Unicode only: nlohmann's dump threw, and the command
  // failed after its work ("[json.exception.type_error.316] invalid UTF-8
  // byte"), distort after writing its files.
  const std::string dir = test::temp_path("cli_latin1");
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string latin1 = dir + "/caf\xe9.off";  // "café" in Latin-1
  std::filesystem::copy_file(files().ref, latin1);
  std::string out, err;
  REQUIRE(test::run_tool("compare \"" + files().ref + "\" \"" + latin1 + "\" --json", &out, &err) == 0);
  const json j = json::parse(out);
  CHECK(j["test"] == dir + "/caf\xef\xbf\xbd.off");
  CHECK(j["value"].get<double>() == 0.0);
  REQUIRE(test::run_tool("distort \"" + latin1 + "\" \"" + dir + "/out\" --noise 0.001 --json", &out, &err) == 0);
  CHECK(json::parse(out)["versions"][0]["test"] == "caf\xef\xbf\xbd_noise_all_0.0010.off");
  CHECK(std::filesystem::exists(dir + "/out/caf\xe9_noise_all_0.0010.off"));
}

TEST_CASE("compare --metric all lists values and what was skipped") {
  std::string out;
  REQUIRE(test::run_tool("compare \"" + files().ref + "\" \"" + files().same + "\" --metric all --json", &out) == 0);
  json j = json::parse(out);
  for (const char* k : {"msdm", "msdm2", "hausdorff_max", "hausdorff_mean", "hausdorff_rms", "gld"})
    CHECK(j["values"].contains(k));
  CHECK(j["skipped"].empty());
  CHECK(j["value"] == j["values"]["msdm2"]);

  REQUIRE(test::run_tool("compare \"" + files().ref + "\" \"" + files().coarse + "\" --metric all --json", &out) == 0);
  j = json::parse(out);
  CHECK(j["values"].contains("msdm2"));
  CHECK(!j["values"].contains("msdm"));
  CHECK(!j["values"].contains("gld"));
  CHECK(j["skipped"].contains("msdm"));
  CHECK(j["skipped"].contains("gld"));
}

TEST_CASE("the value printed equals the library's, and single metrics agree with --metric all") {
  std::string one, all;
  REQUIRE(test::run_tool("compare \"" + files().ref + "\" \"" + files().same + "\" --metric msdm --json", &one) == 0);
  REQUIRE(test::run_tool("compare \"" + files().ref + "\" \"" + files().same + "\" --metric all --json", &all) == 0);
  CHECK(json::parse(one)["value"] == json::parse(all)["values"]["msdm"]);
}

TEST_CASE("MSDM on different connectivity exits 1 naming MSDM2 and --project") {
  std::string out, err;
  CHECK(test::run_tool("compare \"" + files().ref + "\" \"" + files().coarse + "\" --metric msdm", &out, &err) == 1);
  CHECK(lines_of(err) == 1);
  CHECK(err.find("MSDM2") != std::string::npos);
  CHECK(err.find("--project") != std::string::npos);
  CHECK(test::run_tool("compare \"" + files().ref + "\" \"" + files().coarse + "\" --metric msdm --project") == 0);
}

TEST_CASE("MSDM on quads whose triangulation follows a moved corner says why the faces differ") {
  // Two quads; in TEST the second corner of the first moved inside, so that
  // quad's fan from its first corner would fold and it is cut at its ears:
  // the files have the same faces, the meshes do not.
  const std::string ref = test::temp_path("cli_quads_ref.obj"), moved = test::temp_path("cli_quads_test.obj");
  const std::string faces = "f 1 2 3 4\nf 2 5 6 3\n";
  std::ofstream(ref) << "v 0 0 0\nv 2 0 0\nv 2 2 0\nv 0 2 0\nv 4 0 0.5\nv 4 2 0.5\n" << faces;
  std::ofstream(moved) << "v 0 0 0\nv 1.2 1.5 0\nv 2 2 0\nv 0 2 0\nv 4 0 0.5\nv 4 2 0.5\n" << faces;
  std::string out, err;
  CHECK(test::run_tool("compare \"" + ref + "\" \"" + moved + "\" --metric msdm", &out, &err) == 1);
  CHECK(err.find("different faces; 1 concave polygon was cut at its ears, which follows the positions") !=
        std::string::npos);
  CHECK(test::run_tool("compare \"" + ref + "\" \"" + moved + "\" --metric msdm --project") == 0);
}

TEST_CASE("MSDM on the same triangles written from another corner or facing the other way says so") {
  const std::string ref = test::temp_path("cli_turn_ref.obj"), turned = test::temp_path("cli_turn_test.obj"),
                    other = test::temp_path("cli_turn_other.obj");
  const std::string v = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0.2\n";
  std::ofstream(ref) << v << "f 1 2 3\nf 1 3 4\n";
  std::ofstream(turned) << v << "f 2 1 3\nf 4 3 1\n";  // both flipped, the first also rotated
  std::ofstream(other) << v << "f 1 2 4\nf 2 3 4\n";   // the other diagonal
  std::string out, err;
  CHECK(test::run_tool("compare \"" + ref + "\" \"" + turned + "\" --metric msdm", &out, &err) == 1);
  CHECK(err.find("different faces; 2 are the same triangles written from another corner or facing the other way") !=
        std::string::npos);
  CHECK(test::run_tool("compare \"" + ref + "\" \"" + other + "\" --metric msdm", &out, &err) == 1);
  CHECK(err.find("4 vertices each, different faces)") != std::string::npos);
}

TEST_CASE("exit codes: 2 for usage errors, 1 for bad input") {
  std::string err;
  CHECK(test::run_tool("compare", nullptr, &err) == 2);
  CHECK(test::run_tool("compare a.off", nullptr, &err) == 2);
  CHECK(test::run_tool("compare \"" + files().ref + "\" \"" + files().same + "\" --metric nope") == 2);
  CHECK(test::run_tool("compare \"" + files().ref + "\" \"" + files().same + "\" --weights 1,2") == 2);
  CHECK(test::run_tool("compare \"" + files().ref + "\" \"" + files().same + "\" --scales 0") == 2);
  CHECK(test::run_tool("frobnicate", nullptr, &err) == 2);
  CHECK(err == "msdm: usage: unknown command 'frobnicate' (commands: compare, simplify, distort, calibrate, quantize, "
               "watermark)\n");
  CHECK(test::run_tool("watermark frob", nullptr, &err) == 2);
  CHECK(err.find("unknown command 'watermark frob' (watermark commands: embed, detect, attack)") != std::string::npos);
  // CLI11's own parse errors: one line in the tool's form, naming the
  // command whose --help lists the options (CLI11 writes two lines, without
  // the tool's name).
  CHECK(test::run_tool("compare a.off", nullptr, &err) == 2);
  CHECK(err == "msdm: usage: TEST is required (msdm compare --help lists the options)\n");
  CHECK(test::run_tool("quantize a.off b.off --bits 0.4", nullptr, &err) == 2);
  CHECK(err == "msdm: usage: --bits: Value 0.4 not in range 1 to 30 (msdm quantize --help lists the options)\n");
  CHECK(test::run_tool("watermark detect a.off --key k --key j --bits 4", nullptr, &err) == 2);
  CHECK(lines_of(err) == 1);
  CHECK(err.find("msdm: usage: --key: ") == 0);
  CHECK(err.find("(msdm watermark detect --help lists the options)") != std::string::npos);
  std::string out;
  CHECK(test::run_tool("compare --help", &out, &err) == 0);
  CHECK(out.find("Usage:") != std::string::npos);
  CHECK(test::run_tool("compare /nonexistent/a.off \"" + files().same + "\"", nullptr, &err) == 1);
  CHECK(lines_of(err) == 1);
  CHECK(err.find("/nonexistent/a.off") != std::string::npos);
  const std::string empty = test::temp_path("cli_empty.off");
  std::ofstream(empty).close();
  CHECK(test::run_tool("compare \"" + empty + "\" \"" + files().same + "\"", nullptr, &err) == 1);
  CHECK(lines_of(err) == 1);
}

TEST_CASE("an error is one line even when a name or a field holds a line break") {
  // Linux allows any byte but '/' and NUL in a file name, and a quoted CSV
  // field may hold line breaks: both went into the message as they were.
  std::string err;
  CHECK(test::run_tool("compare \"/nonexistent/a\nb\r.off\" \"" + files().same + "\"", nullptr, &err) == 1);
  CHECK(lines_of(err) == 1);
  CHECK(err.find("/nonexistent/a\\nb\\r.off") != std::string::npos);
  const std::string scores = test::temp_path("cli_multiline_scores.csv");
  std::ofstream(scores) << "reference,test,mos\n\"a\nb.off\",c.off,0.5\n\"a\nb.off\",d.off,0.7\n";
  CHECK(test::run_tool("calibrate \"" + scores + "\" --no-cache", nullptr, &err) == 1);
  CHECK(lines_of(err) == 1);
  CHECK(err.find(".csv:2: ") != std::string::npos);
  CHECK(err.find("/a\\nb.off: cannot open") != std::string::npos);  // resolved against the CSV's folder
}

TEST_CASE("numbers that are not finite, or negative for an unsigned option, are refused as usage errors, naming the option") {
  // CLI11 reads "nan" and "inf" as numbers; NAN is also the budgets' "not
  // given", so "--max-msdm2 nan" used to be reported as a missing budget, and
  // "--weights nan,..." printed MSDM nan with exit code 0.
  const std::string ref = "\"" + files().ref + "\"", same = "\"" + files().same + "\"";
  const std::string out = "\"" + test::temp_path("cli_nonfinite.off") + "\"";
  struct Case {
    std::string args, names;
  };
  const std::vector<Case> cases = {
      {"compare " + ref + " " + same + " --metric msdm --weights nan,0.4,0.2", "--weights"},
      {"compare " + ref + " " + same + " --metric msdm --weights inf,0.4,0.2", "--weights"},
      {"compare " + ref + " " + same + " --metric msdm --weights 0.4x,0.4,0.2", "--weights"},
      {"compare " + ref + " " + same + " --map " + out + " --map-range 0,inf", "--map-range"},
      {"simplify " + ref + " " + out + " --max-msdm2 nan", "--max-msdm2"},
      {"simplify " + ref + " " + out + " --max-msdm inf", "--max-msdm"},
      {"simplify " + ref + " " + out + " --target-ratio nan", "--target-ratio"},
      {"simplify " + ref + " " + out + " --target-vertices 100 --geometry-cap nan", "--geometry-cap"},
      {"simplify " + ref + " " + out + " --target-vertices 100 --geometry-cap inf", "--geometry-cap"},
      {"simplify " + ref + " " + out + " --target-vertices 0", "--target-vertices"},
      {"quantize " + ref + " " + out + " --max-mos nan", "--max-mos"},
      {"watermark embed " + ref + " " + out + " --key k --payload 0101 --strength nan", "--strength"},
      {"distort " + ref + " " + test::temp_path("cli_nonfinite_dir") + " --noise inf", "--noise"},
      {"calibrate scores.csv --loss-scale nan", "--loss-scale"},
      {"calibrate scores.csv --scale inf", "--scale"},
      // Unsigned options: CLI11 wraps "-1" around (watermark detect reported
      // "18446744073709551615 bits need at least 18446744073709551611 vertices").
      {"watermark detect " + ref + " --key k --bits -1", "--bits"},
      {"distort " + ref + " " + test::temp_path("cli_nonfinite_dir") + " --noise 0.001 --seed -1", "--seed"},
      {"quantize " + ref + " " + out + " --bits 10 --adaptive --leaf-vertices -1", "--leaf-vertices"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.args);
    std::string err;
    CHECK(test::run_tool(c.args, nullptr, &err) == 2);
    CHECK(err.find(c.names) != std::string::npos);
    const bool says_rule = err.find("finite") != std::string::npos || err.find("positive") != std::string::npos ||
                           err.find("negative") != std::string::npos;
    CHECK(says_rule);
  }
  CHECK(!std::filesystem::exists(test::temp_path("cli_nonfinite.off")));
}

TEST_CASE("an output that could not be written is refused before any work") {
  // simplify used to decimate the whole mesh first and fail at the write
  // (minutes on a large mesh); now every command checks its outputs up front.
  const std::string ref = "\"" + files().ref + "\"", same = "\"" + files().same + "\"";
  const std::string missing_dir = test::temp_path("cli_no_such_folder") + "/out.off";
  std::filesystem::remove_all(test::temp_path("cli_no_such_folder"));
  const std::string folder = test::temp_path("cli_a_folder.off");
  std::filesystem::create_directories(folder);
  struct Case {
    std::string args, says;
  };
  const std::vector<Case> cases = {
      {"simplify " + ref + " \"" + missing_dir + "\" --target-ratio 0.5", "does not exist"},
      {"simplify " + ref + " out.xyz --target-ratio 0.5", "unknown extension '.xyz'"},
      {"simplify " + ref + " \"" + folder + "\" --target-ratio 0.5", "is a folder"},
      {"quantize " + ref + " \"" + missing_dir + "\" --bits 10", "does not exist"},
      {"watermark embed " + ref + " \"" + missing_dir + "\" --key k --payload 0101 --strength 0.1", "does not exist"},
      {"compare " + ref + " " + same + " --map \"" + missing_dir + "\"", "does not exist"},
      {"compare " + ref + " " + same + " --local \"" + folder + "\"", "is a folder"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.args);
    std::string out, err;
    CHECK(test::run_tool(c.args + " --json", &out, &err) == 1);
    CHECK(err.find(c.says) != std::string::npos);
    CHECK(out.empty());
  }
  CHECK(!std::filesystem::exists(test::temp_path("cli_no_such_folder")));
}

TEST_CASE("--map and --local write per-vertex values; inputs are never overwritten") {
  const std::string map = test::temp_path("cli_map.ply"), local = test::temp_path("cli_local.txt");
  std::filesystem::remove(map);
  std::filesystem::remove(local);
  REQUIRE(test::run_tool("compare \"" + files().ref + "\" \"" + files().same + "\" --map \"" + map + "\" --local \"" +
                         local + "\"") == 0);
  const Mesh m = load_mesh(map);
  CHECK(m.n_vertices() == 642);
  std::ifstream in(local);
  std::size_t n = 0;
  for (double v; in >> v; ++n) CHECK((v >= 0.0 && v <= 1.0));
  CHECK(n == 642);
  const auto before = std::filesystem::file_size(files().same);
  std::string err;
  CHECK(test::run_tool("compare \"" + files().ref + "\" \"" + files().same + "\" --map \"" + files().same + "\"",
                       nullptr, &err) == 1);
  CHECK(std::filesystem::file_size(files().same) == before);

  // --map and --local naming one file (spelled differently, not there yet):
  // the text file used to replace the PLY.
  const std::string one = test::temp_path("cli_one_output.ply");
  std::filesystem::remove(one);
  const std::string dotted = (std::filesystem::path(one).parent_path() / "." / "cli_one_output.ply").string();
  CHECK(test::run_tool("compare \"" + files().ref + "\" \"" + files().same + "\" --map \"" + one + "\" --local \"" +
                           dotted + "\"",
                       nullptr, &err) == 2);
  CHECK(err.find("--map and --local name the same file") != std::string::npos);
  CHECK(!std::filesystem::exists(one));
}

TEST_CASE("a test mesh out of the reference's frame or units gets a note; aligned pairs do not") {
  // The library's rule on boxes: apart, or largest sides more than 10 times apart.
  BoundingBox r{Vec3(0, 0, 0), Vec3(2, 1, 1)};
  CHECK(frame_mismatch(r, r).empty());
  CHECK(frame_mismatch(r, BoundingBox{Vec3(0.5, 0.2, 0.2), Vec3(1, 0.5, 0.5)}).empty());  // inside, 4 times smaller
  CHECK(frame_mismatch(r, BoundingBox{Vec3(2, 0, 0), Vec3(3, 1, 1)}).empty());            // touching
  CHECK(frame_mismatch(r, BoundingBox{Vec3(-1, -1, -1), Vec3(19, 1, 1)}).empty());        // 10 times: not more
  const std::string apart = frame_mismatch(r, BoundingBox{Vec3(2 + 1e-3, 0, 0), Vec3(3, 1, 1)});
  CHECK(apart.find("does not overlap") != std::string::npos);
  CHECK(frame_mismatch(r, BoundingBox{Vec3(0, 0, 0), Vec3(0.1, 0.1, 0.1)}).find("20 times smaller") !=
        std::string::npos);
  CHECK(frame_mismatch(r, BoundingBox{Vec3(-20, 0, 0), Vec3(20.1, 1, 1)}).find("times larger") != std::string::npos);

  // From the command line: the noisy sphere shifted by 5 radii, and scaled
  // by 1000 (millimetres against metres); exit 0 with the note on stderr.
  auto transformed = [](double scale, double shift) {
    Mesh m = test::add_noise(test::make_sphere(1.0, 3), 0.01, 5);
    for (auto v : m.vertices()) m.set_point(v, m.point(v) * scale + Mesh::Point(shift, 0, 0));
    return m;
  };
  const std::string shifted = test::temp_path("cli_shifted.off"), scaled = test::temp_path("cli_mm.off");
  save_mesh(shifted, transformed(1.0, 5.0));
  save_mesh(scaled, transformed(1000.0, 0.0));
  std::string out, err;
  REQUIRE(test::run_tool("compare \"" + files().ref + "\" \"" + shifted + "\"", &out, &err) == 0);
  {
    // The figure printed: the gap along x (the boxes overlap in y and z)
    // over the reference's diagonal.
    const BoundingBox rb = bounding_box(load_mesh(files().ref)), tb = bounding_box(load_mesh(shifted));
    const std::string key = "does not overlap the reference's (they are ";
    const auto at = err.find(key);
    REQUIRE(at != std::string::npos);
    const double printed = std::stod(err.substr(at + key.size()));
    CHECK(printed == doctest::Approx((tb.min.x() - rb.max.x()) / rb.diagonal()).epsilon(2e-3));
    CHECK(printed > 0.8);
  }
  CHECK(err.find("one frame and one unit") != std::string::npos);
  REQUIRE(test::run_tool("compare \"" + files().ref + "\" \"" + scaled + "\" --json", &out, &err) == 0);
  CHECK(err.find("(1e+03 times larger)") != std::string::npos);
  CHECK(json::parse(out)["value"].get<double>() >= 0.0);
  REQUIRE(test::run_tool("compare \"" + files().ref + "\" \"" + files().same + "\"", &out, &err) == 0);
  CHECK(err.find("frame") == std::string::npos);
  REQUIRE(test::run_tool("compare \"" + files().ref + "\" \"" + files().coarse + "\"", &out, &err) == 0);
  CHECK(err.find("frame") == std::string::npos);
}

TEST_CASE("--weld joins a triangle soup's seams; without it the note names them") {
  const Mesh mesh = test::add_noise(test::make_sphere(1.0, 2), 0.02, 3);  // norms that vary, for the watermark
  const std::string ref = test::temp_path("cli_weld_ref.off"), soup = test::temp_path("cli_weld_soup.obj");
  save_mesh(ref, mesh);
  test::write_soup_obj(mesh, soup);
  std::string out, err;
  REQUIRE(test::run_tool("compare \"" + ref + "\" \"" + soup + "\" --json", &out, &err) == 0);
  const double cut = json::parse(out)["value"].get<double>();
  CHECK(cut > 0.3);
  CHECK(err.find("are on edges that other faces write on other vertices at the same positions: seams") != std::string::npos);
  REQUIRE(test::run_tool("compare \"" + ref + "\" \"" + soup + "\" --weld --json", &out, &err) == 0);
  CHECK(json::parse(out)["value"].get<double>() < 1e-12);
  CHECK(err.find("welded " + std::to_string(3 * mesh.n_faces() - mesh.n_vertices()) + " vertices") != std::string::npos);
  CHECK(err.find("(kept in the vertex list, without faces)") != std::string::npos);  // only simplify removes them
  // The other commands take it too. Without it the soup's curvature is 0
  // everywhere (every edge a boundary), so any mark scored MSDM2 0 against it.
  const std::string marked = test::temp_path("cli_weld_marked.obj");
  REQUIRE(test::run_tool("watermark embed \"" + soup + "\" \"" + marked +
                             "\" --key k --payload 1011 --strength 0.2 --metric msdm2 --json",
                         &out) == 0);
  CHECK(json::parse(out)["value"].get<double>() == 0.0);
  REQUIRE(test::run_tool("watermark embed \"" + soup + "\" \"" + marked +
                             "\" --key k --payload 1011 --strength 0.2 --metric msdm2 --weld --json",
                         &out) == 0);
  CHECK(json::parse(out)["value"].get<double>() > 0.05);
  // simplify: its output is a new mesh, so the joined copies are left out of
  // it (they were kept as faceless vertices: the cow's soup simplified to 10 %
  // gave 290 vertices with faces and 14,508 without). The welded soup is then
  // the mesh, and makes as many collapses.
  const std::string a = test::temp_path("cli_weld_a.off"), b = test::temp_path("cli_weld_b.off");
  REQUIRE(test::run_tool("simplify \"" + ref + "\" \"" + a + "\" --target-ratio 0.5 --order quadric --json", &out) == 0);
  const json from_mesh = json::parse(out);
  REQUIRE(test::run_tool("simplify \"" + soup + "\" \"" + b + "\" --target-ratio 0.5 --order quadric --weld --json", &out,
                         &err) == 0);
  const json from_soup = json::parse(out);
  CHECK(err.find("(removed from the vertex list)") != std::string::npos);
  CHECK(from_soup["vertices"]["input"] == from_mesh["vertices"]["input"]);
  CHECK(from_soup["collapses"] == from_mesh["collapses"]);
  CHECK(from_soup["vertices"]["output"] == from_mesh["vertices"]["output"]);
  const Mesh simplified = load_mesh(b);
  CHECK(simplified.n_vertices() == from_soup["vertices"]["output"].get<std::size_t>());
  for (auto v : simplified.vertices()) CHECK(!simplified.is_isolated(v));
  // The reported value is the written file's, as compare --weld gives it.
  REQUIRE(test::run_tool("compare \"" + soup + "\" \"" + b + "\" --weld --json", &out) == 0);
  CHECK(json::parse(out)["value"] == from_soup["value"]);
  // With no faceless copy left, an STL output can hold it.
  const std::string stl = test::temp_path("cli_weld.stl");
  REQUIRE(test::run_tool("simplify \"" + soup + "\" \"" + stl + "\" --target-ratio 0.5 --order quadric --weld --json",
                         &out) == 0);
  CHECK(load_mesh(stl).n_vertices() == json::parse(out)["vertices"]["output"].get<std::size_t>());
}

TEST_CASE("the tool's huge-page hint (examples/msdm/allocation.cpp) changes no output") {
  // A pair large enough for blocks of 2 MiB and more (the file's text, the
  // mesh's halfedges), which take the hinted path; MSDM_HUGE_PAGES=0 turns it off.
  const std::string ref = test::temp_path("cli_hp_ref.off"), noisy = test::temp_path("cli_hp_noisy.off");
  save_mesh(ref, test::make_sphere(1.0, 6));
  save_mesh(noisy, test::add_noise(test::make_sphere(1.0, 6), 0.002, 9));
  REQUIRE(std::filesystem::file_size(ref) > (std::uintmax_t(2) << 20));
  std::string on, off;
  REQUIRE(test::run_tool("compare \"" + ref + "\" \"" + noisy + "\" --metric all --json", &on) == 0);
  REQUIRE(::setenv("MSDM_HUGE_PAGES", "0", 1) == 0);
  const int status = test::run_tool("compare \"" + ref + "\" \"" + noisy + "\" --metric all --json", &off);
  ::unsetenv("MSDM_HUGE_PAGES");
  REQUIRE(status == 0);
  json a = json::parse(on), b = json::parse(off);
  CHECK(a["values"]["msdm2"].get<double>() > 0.0);
  CHECK(a["values"] == b["values"]);
  CHECK(a["vertices"] == b["vertices"]);
}
