// Mesh input and output in full double precision (SPEC, "Common ground").
//
// Reading: CGAL's polygon-soup readers parse the numbers (in double precision;
// OpenMesh's readers round to float). CGAL 5.5 accepts some broken files
// silently and crashes on others, so each text is first walked by a small
// structural check that mirrors how CGAL will consume it:
//  - OFF: CGAL ignores faces beyond the header's count, and turns a huge face
//    size on a corrupt line into a huge allocation;
//  - PLY: CGAL ignores data beyond the declared elements, dereferences null on
//    integer coordinates or a property declared before any element, and
//    resizes a list to whatever length a corrupt count says;
//  - OBJ: CGAL accepts a face index one past the last vertex, and index 0,
//    loses the indices of a face separated by tabs, and refuses a file for
//    one statement it does not know (it is given the 'v' and 'f' lines);
//  - binary OFF: CGAL 5.5 does not read the colour count that follows every
//    face, so a conforming file is misread: we read binary OFF ourselves.
// The soup is then turned into an OpenMesh mesh in file order, splitting what
// does not fit a manifold halfedge mesh the way OpenMesh's own importer does.
//
// Memory (loading sets much of the peak of a comparison): CGAL reads the text
// in place (no stream copy), the text is freed as soon as CGAL has parsed it,
// the checked soup is made flat (uint32 corners) before the mesh is built, the
// mesh's arrays are reserved at their exact final size, and each part of the
// soup is freed once the mesh holds it.
//
#include "metric/mesh_io.h"
#include "metric/positions.h"
#include "metric/radix_sort.h"
#include "metric/surface.h"

#include <CGAL/IO/OBJ.h>
#include <CGAL/IO/OFF.h>
#include <CGAL/IO/PLY.h>
#include <CGAL/IO/STL.h>
#include <CGAL/Simple_cartesian.h>
#include <unistd.h>  // getpid

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <istream>
#include <limits>
#include <mutex>
#include <optional>
#include <sstream>
#include <streambuf>
#include <string_view>
#include <system_error>
#include <unordered_set>

namespace msdm {
namespace {

namespace fs = std::filesystem;

// ------------------------------------------------------------------ messages

/// Keeps an error message on one line whatever the path or CGAL's text holds.
std::string one_line(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    if (c == '\n')
      out += "\\n";
    else if (c == '\r')
      out += "\\r";
    else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      out += '?';
    else
      out += c;
  }
  return out;
}

/// "1 vertex", "3 vertices".
std::string counted(std::uint64_t n, const char* one, const char* many) {
  return std::to_string(n) + " " + (n == 1 ? one : many);
}

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw Error(one_line(path) + ": " + one_line(what));
}

std::string shown(std::string_view token) {
  constexpr std::size_t max_shown = 40;
  std::string t(token.substr(0, max_shown));
  if (token.size() > max_shown) t += "...";
  return "'" + t + "'";
}

std::string format_double(double v) {
  char buf[40];
  auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 17);
  return std::string(buf, r.ptr);
}

// ------------------------------------------------------------------ files

enum class Format { off, ply, obj, stl };

std::optional<Format> format_of(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".off") return Format::off;
  if (ext == ".ply") return Format::ply;
  if (ext == ".obj") return Format::obj;
  if (ext == ".stl") return Format::stl;
  return std::nullopt;
}

/// format_of(path), or the error that names the extension.
Format known_format(const std::string& path) {
  const std::optional<Format> format = format_of(path);
  if (!format)
    fail(path,
         "unknown extension " + shown(fs::path(path).extension().string()) + " (expected .off, .ply, .obj or .stl)");
  return *format;
}

std::string read_whole_file(const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec && ec != std::errc::no_such_file_or_directory) fail(path, "cannot read it (" + ec.message() + ")");
  if (!fs::exists(st)) fail(path, "cannot read it: no such file");
  if (fs::is_directory(st)) fail(path, "cannot read it: it is a directory");
  if (!fs::is_regular_file(st)) fail(path, "cannot read it: not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, std::string("cannot open it for reading (") + std::strerror(errno) + ")");
  // Read straight into a string of the file's size (a stringstream would hold
  // a second copy); grown only if the file grew meanwhile.
  const std::uintmax_t size = fs::file_size(path, ec);
  std::string data(!ec && size < std::numeric_limits<std::size_t>::max() / 2 ? static_cast<std::size_t>(size) : 0, '\0');
  std::size_t got = 0;
  for (;;) {
    in.read(data.data() + got, static_cast<std::streamsize>(data.size() - got));
    got += static_cast<std::size_t>(in.gcount());
    if (!in) break;
    if (std::char_traits<char>::eq_int_type(in.peek(), std::char_traits<char>::eof())) break;
    data.resize(got + std::max<std::size_t>(got / 2, std::size_t(1) << 16));
  }
  if (in.bad()) fail(path, "read error");
  data.resize(got);
  return data;
}

// ------------------------------------------------------------------ text scanning

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }

bool all_space(std::string_view s) {
  return std::all_of(s.begin(), s.end(), [](char c) { return is_space(c); });
}

/// Forward cursor over a text.
class TextCursor {
 public:
  TextCursor(std::string_view text, std::size_t pos) : text_(text), pos_(pos) {}

  bool at_end() const { return pos_ >= text_.size(); }
  std::size_t pos() const { return pos_; }
  char peek() const { return text_[pos_]; }

  void skip_space() {
    while (pos_ < text_.size() && is_space(text_[pos_])) ++pos_;
  }

  /// White space and '#' comment lines, skipped the way CGAL's
  /// skip_comment_OFF does before every OFF vertex and face line.
  void skip_space_and_comments() {
    for (;;) {
      skip_space();
      if (pos_ < text_.size() && text_[pos_] == '#') {
        skip_line();
      } else {
        return;
      }
    }
  }

  void skip_line() {
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    if (pos_ < text_.size()) ++pos_;
  }

  /// The rest of the current line, without its '\n'; moves past the '\n'.
  std::string_view line() {
    const std::size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    std::string_view l = text_.substr(start, pos_ - start);
    if (pos_ < text_.size()) ++pos_;
    return l;
  }

  /// Next white-space-separated token ("" at the end of the text).
  std::string_view word() {
    skip_space();
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_])) ++pos_;
    return text_.substr(start, pos_ - start);
  }

  /// The characters up to the next white space or '#' comment.
  std::string_view token() {
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_]) && text_[pos_] != '#') ++pos_;
    return text_.substr(start, pos_ - start);
  }

  std::string_view alnum_run() {
    const std::size_t start = pos_;
    while (pos_ < text_.size() && std::isalnum(static_cast<unsigned char>(text_[pos_]))) ++pos_;
    return text_.substr(start, pos_ - start);
  }

 private:
  std::string_view text_;
  std::size_t pos_;
};

void split_words(std::string_view line, std::vector<std::string_view>& words) {
  words.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > start) words.push_back(line.substr(start, i - start));
  }
}

std::string_view strip_comment(std::string_view line) {
  const std::size_t hash = line.find('#');
  return hash == std::string_view::npos ? line : line.substr(0, hash);
}

/// The whole token as a double, as CGAL reads it (C locale).
bool parse_number(std::string_view token, double& value) {
  if (token.empty() || token.size() > 400) return false;
  // strtod also reads hexadecimal ("0x1p0" is 1), which CGAL's stream input
  // reads as the 0 before the 'x': refused, not read as another number.
  if (token.find_first_of("xX") != std::string_view::npos) return false;
  char s[402];  // the token, terminated for strtod (no allocation per number)
  std::memcpy(s, token.data(), token.size());
  s[token.size()] = '\0';
  char* end = nullptr;
  value = std::strtod(s, &end);
  return end == s + token.size();
}

/// The whole token as a non-negative integer (OFF writes indices as numbers;
/// CGAL converts them from double, so "3.0" is accepted like "3").
bool parse_count(std::string_view token, std::uint64_t& value) {
  // Plain digits, as indices are written: the integer itself (below 10^15,
  // so exactly the double strtod would give), without strtod.
  if (!token.empty() && token.size() <= 15 &&
      std::all_of(token.begin(), token.end(), [](char ch) { return ch >= '0' && ch <= '9'; })) {
    std::from_chars(token.data(), token.data() + token.size(), value);
    return true;
  }
  double d = 0.0;
  if (!parse_number(token, d) || !(d >= 0.0) || d > 9.0e15 || d != std::floor(d)) return false;
  value = static_cast<std::uint64_t>(d);
  return true;
}

/// Decimal integer with an optional sign, as `istream >> int` reads it.
bool parse_integer(std::string_view token, std::int64_t& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty() || token.front() == '+') return false;
  auto r = std::from_chars(token.data(), token.data() + token.size(), value);
  return r.ec == std::errc() && r.ptr == token.data() + token.size();
}

// ------------------------------------------------------------------ soup

using CgalPoint = CGAL::Simple_cartesian<double>::Point_3;

/// The polygon soup as CGAL's readers produce it (one vector per polygon).
struct Soup {
  std::vector<CgalPoint> points;
  std::vector<std::vector<std::size_t>> polygons;
  /// What the format's reader noted (LoadReport's zeroed PLY values and OBJ
  /// weights); the rest of the report is build_mesh's.
  LoadReport report;
};

/// The same soup once checked, flat: what the mesh is built from. A nested
/// vector costs some 56 bytes per triangle, these 12 (or 16 with polygons).
struct FlatSoup {
  std::vector<CgalPoint> points;
  std::vector<std::uint32_t> corners;  // every polygon's indices, in file order
  std::vector<std::uint32_t> sizes;    // each polygon's size; empty when all are triangles
  std::size_t polygon_count() const { return sizes.empty() ? corners.size() / 3 : sizes.size(); }
};

/// Frees a container's memory now (clear() keeps the capacity).
template <class T>
void release(T& c) {
  T().swap(c);
}

/// Read-only stream buffer over text in memory: CGAL reads the file's text
/// where it is, where an istringstream would hold a second copy of it.
class MemoryBuffer : public std::streambuf {
 public:
  explicit MemoryBuffer(std::string_view text) {
    char* p = const_cast<char*>(text.data());  // never written: no put area, no pbackfail
    setg(p, p, p + text.size());
  }

 protected:
  pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode which) override {
    if (!(which & std::ios_base::in)) return pos_type(off_type(-1));
    const off_type size = egptr() - eback();
    off_type base = 0;
    if (dir == std::ios_base::cur)
      base = gptr() - eback();
    else if (dir == std::ios_base::end)
      base = size;
    const off_type target = base + off;
    if (target < 0 || target > size) return pos_type(off_type(-1));
    setg(eback(), eback() + target, egptr());
    return pos_type(target);
  }
  pos_type seekpos(pos_type pos, std::ios_base::openmode which) override {
    return seekoff(off_type(pos), std::ios_base::beg, which);
  }
};

/// An input stream over text in memory (see MemoryBuffer).
class MemoryStream : public std::istream {
 public:
  explicit MemoryStream(std::string_view text) : std::istream(nullptr), buffer_(text) { rdbuf(&buffer_); }

 private:
  MemoryBuffer buffer_;
};

/// Runs a CGAL reader; its exceptions (a failed CGAL assertion, bad_alloc)
/// become msdm::Error.
template <class Read>
bool run_cgal(const std::string& path, const char* format, Read&& read) {
  try {
    return read();
  } catch (const std::exception& e) {
    fail(path, std::string("CGAL failed to read it as ") + format + ": " + e.what());
  } catch (...) {
    fail(path, std::string("CGAL failed to read it as ") + format);
  }
}

// ------------------------------------------------------------------ OFF

struct OffHeader {
  bool binary = false;
  bool homogeneous = false;
  bool extras = false;  // normals, colours or texture coordinates per vertex
  std::uint64_t vertices = 0;
  std::uint64_t faces = 0;
  std::size_t body = 0;  // offset of the first byte after the header
};

/// Reads a count of the ASCII header the way CGAL's `in >> int` does: white
/// space, then a sign and digits, stopping before anything else.
std::uint64_t off_header_count(const std::string& path, TextCursor& c, const char* what) {
  c.skip_space();
  if (c.at_end()) fail(path, std::string("truncated OFF header: no ") + what + " count");
  // The whole token up to white space or a comment, digits only ("3.5",
  // "-3" or "+3" are no count).
  const std::string_view w = c.token();
  std::int64_t n = 0;
  const bool digits =
      std::all_of(w.begin(), w.end(), [](char ch) { return std::isdigit(static_cast<unsigned char>(ch)) != 0; });
  if (!digits || !parse_integer(w, n) || n > std::numeric_limits<int>::max())
    fail(path, std::string("bad ") + what + " count " + shown(w) + " in the OFF header");
  return static_cast<std::uint64_t>(n);
}

/// `*edges_missing_at` (if given) is set, before the edge count is read, to
/// where an edge count would go when the vertex and face counts end their line
/// (npos otherwise).
OffHeader parse_off_header(const std::string& path, const std::string& text, std::size_t* edges_missing_at = nullptr) {
  OffHeader h;
  if (edges_missing_at) *edges_missing_at = std::string::npos;
  TextCursor c(text, 0);
  c.skip_space_and_comments();
  const std::string_view keyword = c.alnum_run();
  std::string_view k = keyword;
  bool dimensional = false;
  if (k.substr(0, 2) == "ST") {
    h.extras = true;
    k.remove_prefix(2);
  }
  if (k.substr(0, 1) == "C") {
    h.extras = true;
    k.remove_prefix(1);
  }
  if (k.substr(0, 1) == "N") {
    h.extras = true;
    k.remove_prefix(1);
  }
  if (k.substr(0, 1) == "4") {
    h.homogeneous = true;
    k.remove_prefix(1);
  }
  if (k.substr(0, 1) == "n") {
    dimensional = true;
    k.remove_prefix(1);
  }
  if (k == "SKEL") fail(path, "is a SKEL file (no surface), not an OFF mesh");
  if (k != "OFF") fail(path, "does not start with an OFF header (found " + shown(keyword) + ")");

  c.skip_space_and_comments();
  // A word after the keyword can only be BINARY; anything else is read as
  // the counts (which then names what is wrong with them).
  if (!c.at_end() && std::isalpha(static_cast<unsigned char>(c.peek()))) {
    const std::string_view b = c.alnum_run();
    if (b != "BINARY") fail(path, "unexpected " + shown(b) + " after the OFF keyword");
    h.binary = true;
    c.skip_line();
    h.body = c.pos();
    if (dimensional) fail(path, "binary nOFF is not supported");
    return h;
  }
  if (dimensional) {
    const std::uint64_t dim = off_header_count(path, c, "dimension");
    if (dim != 3) fail(path, "nOFF of dimension " + std::to_string(dim) + " is not a surface in 3D");
  }
  h.vertices = off_header_count(path, c, "vertex");
  h.faces = off_header_count(path, c, "face");
  if (edges_missing_at) {
    TextCursor rest(text, c.pos());
    if (all_space(strip_comment(rest.line()))) *edges_missing_at = c.pos();
  }
  off_header_count(path, c, "edge");
  h.body = c.pos();
  return h;
}

/// Walks an ASCII OFF body line by line as CGAL's File_scanner_OFF reads it.
void check_off_ascii(const std::string& path, const std::string& text, const OffHeader& h) {
  TextCursor c(text, h.body);
  std::vector<std::string_view> words;
  const std::size_t coordinates = h.homogeneous ? 4 : 3;
  for (std::uint64_t v = 0; v < h.vertices; ++v) {
    c.skip_space_and_comments();
    if (c.at_end())
      fail(path, "truncated: the OFF header declares " + counted(h.vertices, "vertex", "vertices") +
                     ", the file ends after " + std::to_string(v));
    split_words(strip_comment(c.line()), words);
    if (words.size() < coordinates)
      fail(path, "vertex " + std::to_string(v) + " has " + counted(words.size(), "number", "numbers") + ", expected " +
                     std::to_string(coordinates));
    for (std::size_t k = 0; k < coordinates; ++k) {
      double d = 0.0;
      if (!parse_number(words[k], d))
        fail(path, "vertex " + std::to_string(v) + ": " + shown(words[k]) + " is not a number");
      if (!std::isfinite(d))
        fail(path, "vertex " + std::to_string(v) + " has a non-finite coordinate " + shown(words[k]));
    }
  }
  for (std::uint64_t f = 0; f < h.faces; ++f) {
    c.skip_space_and_comments();
    if (c.at_end())
      fail(path, "truncated: the OFF header declares " + counted(h.faces, "face", "faces") + ", the file ends after " +
                     std::to_string(f));
    split_words(strip_comment(c.line()), words);
    std::uint64_t n = 0;
    if (!parse_count(words[0], n)) fail(path, "face " + std::to_string(f) + ": bad vertex count " + shown(words[0]));
    if (n + 1 > words.size())
      fail(path, "face " + std::to_string(f) + " declares " + counted(n, "vertex", "vertices") + " but lists " +
                     std::to_string(words.size() - 1) + " (truncated?)");
    for (std::size_t k = 1; k <= n; ++k) {
      std::uint64_t index = 0;
      if (!parse_count(words[k], index))
        fail(path, "face " + std::to_string(f) + ": " + shown(words[k]) + " is not a vertex index");
      if (index >= h.vertices)
        fail(path, "face " + std::to_string(f) + " refers to vertex " + std::to_string(index) + ", but the file has " +
                       std::to_string(h.vertices) + " vertices");
    }
  }
  c.skip_space_and_comments();
  if (!c.at_end())
    fail(path, "holds more data than its OFF header declares (" + std::to_string(h.vertices) + " vertices, " +
                   std::to_string(h.faces) + " faces)");
}

class ByteReader {
 public:
  ByteReader(const std::string& data, std::size_t pos) : data_(data), pos_(pos) {}
  std::size_t remaining() const { return data_.size() - pos_; }
  std::size_t pos() const { return pos_; }
  bool big_endian_u32(std::uint32_t& v) {
    if (remaining() < 4) return false;
    v = 0;
    for (int i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(data_[pos_ + i]);
    pos_ += 4;
    return true;
  }
  bool big_endian_i32(std::int32_t& v) {
    std::uint32_t u = 0;
    if (!big_endian_u32(u)) return false;
    std::memcpy(&v, &u, 4);
    return true;
  }
  bool big_endian_float(float& v) {
    std::uint32_t u = 0;
    if (!big_endian_u32(u)) return false;
    std::memcpy(&v, &u, 4);
    return true;
  }
  bool skip(std::size_t n) {
    if (remaining() < n) return false;
    pos_ += n;
    return true;
  }

 private:
  const std::string& data_;
  std::size_t pos_;
};

/// Binary OFF faces: vertex count, indices and, with `colour_count`, the
/// colour count and colour components that the format puts after each face.
/// Returns "" or what is wrong.
std::string read_binary_off_faces(ByteReader r, const std::string& data, std::uint64_t faces, bool colour_count,
                                  Soup& soup) {
  soup.polygons.clear();
  soup.polygons.reserve(std::min<std::uint64_t>(faces, r.remaining() / 4));
  for (std::uint64_t f = 0; f < faces; ++f) {
    std::int32_t n = 0;
    if (!r.big_endian_i32(n)) return "truncated: the file ends in face " + std::to_string(f);
    if (n < 0 || static_cast<std::size_t>(n) > r.remaining() / 4)
      return "face " + std::to_string(f) + ": bad vertex count " + std::to_string(n);
    std::vector<std::size_t> polygon(static_cast<std::size_t>(n));
    for (auto& index : polygon) {
      std::int32_t i = 0;
      r.big_endian_i32(i);
      if (i < 0 || static_cast<std::size_t>(i) >= soup.points.size())
        return "face " + std::to_string(f) + " refers to vertex " + std::to_string(i) + ", but the file has " +
               std::to_string(soup.points.size()) + " vertices";
      index = static_cast<std::size_t>(i);
    }
    if (colour_count) {
      std::int32_t k = 0;
      if (!r.big_endian_i32(k)) return "truncated: the file ends in face " + std::to_string(f);
      if (k < 0 || k > 4) return "face " + std::to_string(f) + ": bad colour count " + std::to_string(k);
      if (!r.skip(4 * static_cast<std::size_t>(k))) return "truncated: the file ends in face " + std::to_string(f);
    }
    soup.polygons.push_back(std::move(polygon));
  }
  if (!all_space(std::string_view(data).substr(r.pos())))
    return "holds more data than its OFF header declares (" + std::to_string(soup.points.size()) + " vertices, " +
           std::to_string(faces) + " faces)";
  return "";
}

/// Binary OFF (big-endian int32 counts and indices, float32 coordinates).
/// Read here: CGAL 5.5 skips the colour count after each face.
Soup read_binary_off(const std::string& path, const std::string& data, const OffHeader& h) {
  if (h.extras) fail(path, "binary OFF with normals, colours or texture coordinates is not supported");
  ByteReader r(data, h.body);
  std::int32_t counts[3] = {0, 0, 0};
  for (auto& n : counts)
    if (!r.big_endian_i32(n)) fail(path, "truncated binary OFF header");
  if (counts[0] < 0 || counts[1] < 0) fail(path, "negative count in the binary OFF header");
  const std::size_t nv = static_cast<std::size_t>(counts[0]);
  const std::size_t per_vertex = h.homogeneous ? 4 : 3;
  if (nv > r.remaining() / (4 * per_vertex))
    fail(path,
         "truncated: the OFF header declares " + std::to_string(nv) + " vertices, the file is too short for them");
  Soup soup;
  soup.points.resize(nv);
  for (auto& p : soup.points) {
    float x[4] = {0.f, 0.f, 0.f, 1.f};
    for (std::size_t k = 0; k < per_vertex; ++k) r.big_endian_float(x[k]);
    p = CgalPoint(double(x[0]) / x[3], double(x[1]) / x[3], double(x[2]) / x[3]);
  }
  const std::uint64_t faces = static_cast<std::uint64_t>(counts[1]);
  const std::string conforming = read_binary_off_faces(r, data, faces, true, soup);
  if (conforming.empty()) return soup;
  // Files written without the per-face colour count (as CGAL's reader expects).
  if (read_binary_off_faces(r, data, faces, false, soup).empty()) return soup;
  fail(path, conforming);
}

/// The loaders free `text` as soon as they no longer need it (peak memory).
Soup load_off(const std::string& path, std::string& text) {
  OffHeader h;
  std::size_t edges_missing_at = std::string::npos;
  try {
    h = parse_off_header(path, text, &edges_missing_at);
    if (!h.binary) check_off_ascii(path, text, h);
  } catch (const Error&) {
    // "nv nf" alone on their line, as some writers give them (MeshLab reads
    // them): the edge count was taken from the next line, or from a comment,
    // and the file failed. Read again with the edge count 0 written in; if
    // that fails too, the first reading's message stands.
    if (edges_missing_at == std::string::npos) throw;
    std::string amended = text;
    amended.insert(edges_missing_at, " 0");
    bool read = true;
    try {
      h = parse_off_header(path, amended);
      check_off_ascii(path, amended, h);
    } catch (const Error&) {
      read = false;
    }
    if (!read) throw;  // the first reading's error
    text = std::move(amended);
  }
  if (h.binary) {
    Soup soup = read_binary_off(path, text, h);
    release(text);
    return soup;
  }
  if (h.vertices == 0) fail(path, "has no vertices");
  if (h.faces == 0) fail(path, "has no faces");
  Soup soup;
  bool ok = false;
  {
    MemoryStream in(text);
    ok = run_cgal(path, "OFF",
                  [&] { return CGAL::IO::read_OFF(in, soup.points, soup.polygons, CGAL::parameters::verbose(false)); });
  }
  release(text);
  if (!ok) fail(path, "CGAL could not parse it as OFF");
  if (soup.points.size() != h.vertices || soup.polygons.size() != h.faces)
    fail(path, "CGAL read " + std::to_string(soup.points.size()) + " vertices and " +
                   std::to_string(soup.polygons.size()) + " faces, the header declares " + std::to_string(h.vertices) +
                   " and " + std::to_string(h.faces));
  return soup;
}

// ------------------------------------------------------------------ PLY

enum class PlyType { i8, u8, i16, u16, i32, u32, f32, f64 };

/// The type names CGAL's PLY reader knows.
std::optional<PlyType> ply_type(std::string_view name) {
  if (name == "char" || name == "int8") return PlyType::i8;
  if (name == "uchar" || name == "uint8") return PlyType::u8;
  if (name == "short" || name == "int16") return PlyType::i16;
  if (name == "ushort" || name == "uint16") return PlyType::u16;
  if (name == "int" || name == "int32") return PlyType::i32;
  if (name == "uint" || name == "uint32") return PlyType::u32;
  if (name == "float" || name == "float32") return PlyType::f32;
  if (name == "double" || name == "float64") return PlyType::f64;
  return std::nullopt;
}

std::size_t ply_size(PlyType t) {
  switch (t) {
    case PlyType::i8:
    case PlyType::u8:
      return 1;
    case PlyType::i16:
    case PlyType::u16:
      return 2;
    case PlyType::i32:
    case PlyType::u32:
    case PlyType::f32:
      return 4;
    case PlyType::f64:
      return 8;
  }
  return 0;
}

bool ply_is_integer(PlyType t) { return t != PlyType::f32 && t != PlyType::f64; }
bool ply_is_signed(PlyType t) { return t == PlyType::i8 || t == PlyType::i16 || t == PlyType::i32; }

std::uint64_t ply_max(PlyType t) {
  switch (t) {
    case PlyType::i8:
      return 127;
    case PlyType::u8:
      return 255;
    case PlyType::i16:
      return 32767;
    case PlyType::u16:
      return 65535;
    case PlyType::i32:
      return 2147483647u;
    default:
      return 4294967295u;
  }
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::f32;  // of the value, or of the list entries
  bool list = false;
  PlyType count_type = PlyType::u8;
  std::size_t line_begin = 0, line_end = 0;  // its header line in the file (without the '\n')
  /// The type CGAL is to read this property as, when CGAL does not read the
  /// file's (integer coordinates, face indices narrower than int): load_ply
  /// converts the values before CGAL parses the file.
  std::optional<PlyType> read_as;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
  PlyProperty* find(std::string_view n) {
    for (auto& p : properties)
      if (p.name == n) return &p;
    return nullptr;
  }
  const PlyProperty* find(std::string_view n) const { return const_cast<PlyElement*>(this)->find(n); }
  /// Some property has a read_as type.
  bool converted() const {
    for (const auto& p : properties)
      if (p.read_as) return true;
    return false;
  }
};

enum class PlyFormat { ascii, little_endian, big_endian };

struct PlyLayout {
  PlyFormat format = PlyFormat::ascii;
  std::vector<PlyElement> elements;
  std::size_t body = 0;
  std::uint64_t vertices = 0;
  std::uint64_t faces = 0;
  bool strips = false;  // a tristrips element with a vertex_indices list of int
  bool converted() const {
    return std::any_of(elements.begin(), elements.end(), [](const PlyElement& e) { return e.converted(); });
  }
};

/// The name CGAL knows a type by.
const char* ply_type_name(PlyType t) {
  switch (t) {
    case PlyType::i8: return "char";
    case PlyType::u8: return "uchar";
    case PlyType::i16: return "short";
    case PlyType::u16: return "ushort";
    case PlyType::i32: return "int";
    case PlyType::u32: return "uint";
    case PlyType::f32: return "float";
    case PlyType::f64: return "double";
  }
  return "";
}

bool is_vertex_element(const std::string& n) { return n == "vertex" || n == "vertices"; }
bool is_face_element(const std::string& n) { return n == "face" || n == "faces"; }
/// Triangle strips (Stanford's plytools, the Digital Michelangelo models): one
/// list of vertex indices per item, -1 ending a strip. CGAL does not read them.
bool is_strip_element(const std::string& n) { return n == "tristrips"; }
bool is_strip_list(const PlyElement& e, const PlyProperty& p) {
  return is_strip_element(e.name) && p.list && p.name == "vertex_indices";
}
/// The names a face's list of vertex indices goes by.
constexpr const char* kFaceIndexNames[] = {"vertex_indices", "vertex_index"};
bool is_face_index_list(const PlyElement& e, const PlyProperty& p) {
  return is_face_element(e.name) && p.list &&
         std::any_of(std::begin(kFaceIndexNames), std::end(kFaceIndexNames), [&](const char* n) { return p.name == n; });
}

/// The header, read line by line as CGAL's PLY_reader::init does, refusing
/// what would make CGAL misread the body or dereference null.
PlyLayout parse_ply_header(const std::string& path, const std::string& text) {
  PlyLayout layout;
  TextCursor c(text, 0);
  std::vector<std::string_view> words;
  bool ended = false;
  for (std::size_t line_number = 1; !c.at_end(); ++line_number) {
    const std::size_t line_begin = c.pos();
    const std::string_view line = c.line();
    split_words(line, words);
    const std::string where = " (header line " + std::to_string(line_number) + ")";
    if (line_number == 1) {
      if (words.empty() || words[0] != "ply") fail(path, "does not start with 'ply'");
      continue;
    }
    if (line_number == 2) {
      if (words.size() < 3 || words[0] != "format") fail(path, "no PLY format line" + where);
      if (words[1] == "ascii")
        layout.format = PlyFormat::ascii;
      else if (words[1] == "binary_little_endian")
        layout.format = PlyFormat::little_endian;
      else if (words[1] == "binary_big_endian")
        layout.format = PlyFormat::big_endian;
      else
        fail(path, "unknown PLY format " + shown(words[1]) + where);
      continue;
    }
    if (words.empty()) fail(path, "empty PLY header line" + where);
    const std::string_view keyword = words[0];
    if (keyword == "end_header") {
      ended = true;
      break;
    }
    if (keyword == "element") {
      std::int64_t n = 0;
      if (words.size() < 3 || !parse_integer(words[2], n) || n < 0) fail(path, "bad PLY element line" + where);
      PlyElement e;
      e.name = std::string(words[1]);
      e.count = static_cast<std::uint64_t>(n);
      layout.elements.push_back(std::move(e));
    } else if (keyword == "property") {
      if (layout.elements.empty()) fail(path, "PLY property declared before any element" + where);
      PlyProperty p;
      p.line_begin = line_begin;
      p.line_end = line_begin + line.size();
      if (words.size() >= 2 && words[1] == "list") {
        if (words.size() < 5) fail(path, "bad PLY list property line" + where);
        const auto count_type = ply_type(words[2]);
        const auto type = ply_type(words[3]);
        if (!count_type || !ply_is_integer(*count_type))
          fail(path, "unsupported PLY list length type " + shown(words[2]) + where);
        if (!type) fail(path, "unsupported PLY type " + shown(words[3]) + where);
        p.list = true;
        p.count_type = *count_type;
        p.type = *type;
        p.name = std::string(words[4]);
      } else {
        if (words.size() < 3) fail(path, "bad PLY property line" + where);
        const auto type = ply_type(words[1]);
        if (!type) fail(path, "unsupported PLY type " + shown(words[1]) + where);
        p.type = *type;
        p.name = std::string(words[2]);
      }
      layout.elements.back().properties.push_back(std::move(p));
    }
    // "comment", "obj_info" and other keywords are ignored, as CGAL does.
  }
  if (!ended) fail(path, "truncated: the PLY header has no end_header");
  layout.body = c.pos();

  PlyElement* vertex = nullptr;
  PlyElement* face = nullptr;
  PlyElement* strips = nullptr;
  for (auto& e : layout.elements) {
    if (is_strip_element(e.name)) {
      if (strips) fail(path, "holds more than one PLY tristrips element");
      strips = &e;
    }
    if (e.count > 0 && e.properties.empty()) fail(path, "PLY element '" + e.name + "' has no properties");
    if (is_vertex_element(e.name)) {
      if (vertex) fail(path, "holds more than one PLY vertex element");
      vertex = &e;
    } else if (is_face_element(e.name)) {
      if (face) fail(path, "holds more than one PLY face element");
      face = &e;
    } else if (e.name == "halfedge") {
      // CGAL reads these as uint and dereferences null for any other type.
      for (const char* n : {"source", "target"}) {
        const PlyProperty* p = e.find(n);
        if (p && (p->list || p->type != PlyType::u32))
          fail(path, std::string("PLY halfedge property '") + n + "' is not uint");
      }
    }
  }
  if (!vertex) fail(path, "has no PLY vertex element");
  for (const char* n : {"x", "y", "z"}) {
    PlyProperty* p = vertex->find(n);
    if (!p) fail(path, std::string("the PLY vertex element has no '") + n + "' property");
    if (p->list) fail(path, std::string("PLY vertex property '") + n + "' is a list, not a number");
    // CGAL reads coordinates as float or double only (and crashes on
    // others): integers are read as double (exactly).
    if (ply_is_integer(p->type)) p->read_as = PlyType::f64;
  }
  layout.vertices = vertex->count;
  if (face) {
    PlyProperty* indices = nullptr;
    PlyProperty* narrow = nullptr;
    for (const char* n : kFaceIndexNames) {
      PlyProperty* p = face->find(n);
      if (p && p->list && (p->type == PlyType::i32 || p->type == PlyType::u32) && !indices) indices = p;
      if (p && p->list && ply_is_integer(p->type) && ply_size(p->type) < 4 && !narrow) narrow = p;
    }
    // Indices of char, uchar, short or ushort (CGAL reads int and uint lists
    // only) are read as int or uint.
    if (!indices && narrow) narrow->read_as = ply_is_signed(narrow->type) ? PlyType::i32 : PlyType::u32;
    if (!indices && !narrow) fail(path, "the PLY face element has no vertex_indices list of integers");
    layout.faces = face->count;
  }
  if (strips) {
    const PlyProperty* p = strips->find("vertex_indices");
    if (!p || !p->list || !(p->type == PlyType::i32 || p->type == PlyType::u32))
      fail(path, "the PLY tristrips element has no vertex_indices list of int");
    layout.strips = true;
  }
  return layout;
}

std::string ply_truncated(const PlyElement& e, std::uint64_t item) {
  return "truncated: PLY element '" + e.name + "' declares " + counted(e.count, "item", "items") +
         ", the data ends in item " + std::to_string(item);
}

/// The body checks below also collect the tristrips' indices into `strips`
/// (-1 ends a strip), converted to int64. With `converted`, the binary check
/// also writes there the body with every property that has a read_as type
/// written as that type (integers to double, narrow integers to int or uint,
/// sign-extended from signed types), in the file's byte order.
void check_ply_binary_body(const std::string& path, const std::string& data, const PlyLayout& layout,
                           std::vector<std::int64_t>& strips, std::string* converted) {
  std::size_t pos = layout.body;
  const bool big = layout.format == PlyFormat::big_endian;
  std::size_t copied = pos;  // data before this is in `converted`
  // The integer of type t at `at`, sign-extended from a signed type (as the
  // two's complement bits of an int64).
  auto integer = [&](std::size_t at, PlyType t) {
    const std::size_t size = ply_size(t);
    std::uint64_t u = 0;
    for (std::size_t i = 0; i < size; ++i) u = (u << 8) | static_cast<unsigned char>(data[at + (big ? i : size - 1 - i)]);
    if (ply_is_signed(t) && size < 8 && (u >> (8 * size - 1)) != 0) u |= ~std::uint64_t(0) << (8 * size);
    return std::int64_t(u);
  };
  // Writes the n values of property p at pos as p.read_as.
  auto convert = [&](const PlyProperty& p, std::size_t n) {
    const std::size_t size = ply_size(p.type), to = ply_size(*p.read_as);
    converted->append(data, copied, pos - copied);
    for (std::size_t k = 0; k < n; ++k) {
      const std::int64_t i = integer(pos + k * size, p.type);
      std::uint64_t u = std::uint64_t(i);
      if (*p.read_as == PlyType::f64) {
        const double d = ply_is_signed(p.type) ? double(i) : double(u);
        std::memcpy(&u, &d, 8);
      }
      for (std::size_t b = 0; b < to; ++b) converted->push_back(char(u >> (8 * (big ? to - 1 - b : b)) & 0xffu));
    }
    copied = pos + n * size;
  };
  for (const auto& e : layout.elements) {
    bool fixed = !(converted && e.converted());
    std::size_t item_size = 0;
    for (const auto& p : e.properties) {
      fixed = fixed && !p.list;
      item_size += ply_size(p.type);
    }
    if (fixed) {
      const std::size_t remaining = data.size() - pos;
      if (item_size > 0 && e.count > remaining / item_size) fail(path, ply_truncated(e, remaining / item_size));
      pos += static_cast<std::size_t>(e.count) * item_size;
      continue;
    }
    // Every item holds at least one list length, so this loop ends within the file.
    for (std::uint64_t j = 0; j < e.count; ++j) {
      for (const auto& p : e.properties) {
        if (!p.list) {
          if (data.size() - pos < ply_size(p.type)) fail(path, ply_truncated(e, j));
          if (converted && p.read_as) convert(p, 1);
          pos += ply_size(p.type);
          continue;
        }
        if (data.size() - pos < ply_size(p.count_type)) fail(path, ply_truncated(e, j));
        const std::int64_t n = integer(pos, p.count_type);
        pos += ply_size(p.count_type);
        if (n < 0) fail(path, "PLY element '" + e.name + "' item " + std::to_string(j) + ": negative list length");
        if (static_cast<std::uint64_t>(n) > (data.size() - pos) / ply_size(p.type)) fail(path, ply_truncated(e, j));
        if (converted && p.read_as) convert(p, std::size_t(n));
        if (is_strip_list(e, p)) {
          for (std::int64_t k = 0; k < n; ++k) {
            const std::int64_t i = integer(pos + 4 * std::size_t(k), p.type);
            // int: -1 ends a strip (other negatives are no index); uint strips
            // end with 0xffffffff, its bits
            strips.push_back(i == -1 || i == 0xffffffff ? -1 : i < 0 ? -2 : i);
          }
        }
        pos += static_cast<std::size_t>(n) * ply_size(p.type);
      }
    }
  }
  if (!all_space(std::string_view(data).substr(pos))) fail(path, "holds more data than its PLY header declares");
  if (converted) converted->append(data, copied, std::string::npos);
}

/// Whether CGAL's stream input reads the number `w` (parsed as the double d)
/// as a value of the real type `t`: finite in the type's range ('nan', 'inf'
/// and overflow fail it; underflow reads as 0 or a subnormal). Only a float
/// at the edge of its range is parsed again, as CGAL rounds it.
bool ply_real_readable(std::string_view w, double d, PlyType t) {
  if (!std::isfinite(d)) return false;
  if (t == PlyType::f64 || std::fabs(d) < 3.4e38) return true;  // FLT_MAX is 3.40282347e38
  if (std::fabs(d) > 3.5e38) return false;
  return std::isfinite(std::strtof(std::string(w).c_str(), nullptr));
}

/// Whether CGAL's stream input reads the integer `w` as a value of the
/// integer type `t`: char and uchar go through an int; an unsigned type takes
/// a '-' and wraps, as strtoul does (measured on CGAL 5.5).
bool ply_integer_readable(std::string_view w, PlyType t) {
  std::int64_t i = 0;
  if (!parse_integer(w, i)) return false;
  switch (t) {
    case PlyType::i8:
    case PlyType::u8:
    case PlyType::i32:
      return i >= std::numeric_limits<std::int32_t>::min() && i <= std::numeric_limits<std::int32_t>::max();
    case PlyType::i16:
      return i >= -32768 && i <= 32767;
    case PlyType::u16:
      return i >= -65535 && i <= 65535;
    case PlyType::u32:
      return i >= -4294967295LL && i <= 4294967295LL;
    default:
      return true;
  }
}

/// An integer as written, whatever its size: an optional sign and digits.
bool integer_word(std::string_view w) {
  if (!w.empty() && (w[0] == '+' || w[0] == '-')) w.remove_prefix(1);
  return !w.empty() && std::all_of(w.begin(), w.end(), [](char c) { return c >= '0' && c <= '9'; });
}

/// Checks an ASCII PLY body word by word as CGAL reads it. `zeroed` gets the
/// offsets and lengths of the values of properties the metric does not read
/// (not x, y, z nor face indices) that CGAL could not read as their type: a
/// real that is not finite in it, an integer beyond its range. A face index
/// beyond an int is refused as the vertex it refers to, and any other word
/// that is not a number as such.
void check_ply_ascii_body(const std::string& path, const std::string& text, const PlyLayout& layout,
                          std::vector<std::int64_t>& strips, std::vector<std::pair<std::size_t, std::size_t>>& zeroed,
                          std::string& zeroed_property) {
  TextCursor c(text, layout.body);
  // A property's value: an integer, or a real CGAL can read (else read as 0,
  // when it is a number all the same: 'nan', 'inf', beyond the type's range).
  auto value = [&](const PlyElement& e, std::uint64_t j, const PlyProperty& p, std::string_view w) {
    if (ply_is_integer(p.type)) {
      if (ply_integer_readable(w, p.read_as ? *p.read_as : p.type)) return;
      // CGAL's stream input stops an integer at a '.' and then fails on the
      // rest ("CGAL could not parse it"): said here, with the item.
      if (!integer_word(w))
        fail(path, "PLY element '" + e.name + "' item " + std::to_string(j) + ": " + shown(w) + " is not an integer");
      if (is_face_index_list(e, p))
        fail(path, "face " + std::to_string(j) + " refers to vertex " + std::string(w) + ", but the file has " +
                       std::to_string(layout.vertices) + " vertices");
    } else {
      double d = 0.0;  // strtod reads 'nan' and 'inf' (CGAL does not)
      if (!parse_number(w, d))
        fail(path, "PLY element '" + e.name + "' item " + std::to_string(j) + ": " + shown(w) + " is not a number");
      if (ply_real_readable(w, d, p.type)) return;
    }
    if (zeroed.empty()) zeroed_property = p.name;
    zeroed.push_back({std::size_t(w.data() - text.data()), w.size()});
  };
  for (const auto& e : layout.elements) {
    const bool vertex = is_vertex_element(e.name);
    std::vector<char> coordinate;  // per property, looked up once per element
    for (const auto& p : e.properties) coordinate.push_back(vertex && (p.name == "x" || p.name == "y" || p.name == "z"));
    // Every item consumes at least one word, so this loop ends within the file.
    for (std::uint64_t j = 0; j < e.count; ++j) {
      for (std::size_t pi = 0; pi < e.properties.size(); ++pi) {
        const PlyProperty& p = e.properties[pi];
        const std::string_view w = c.word();
        if (w.empty()) fail(path, ply_truncated(e, j));
        if (!p.list) {
          if (coordinate[pi]) {
            double d = 0.0;
            if (!parse_number(w, d)) fail(path, "vertex " + std::to_string(j) + ": " + shown(w) + " is not a number");
            if (!std::isfinite(d))
              fail(path, "vertex " + std::to_string(j) + " has a non-finite coordinate " + shown(w));
            if (!ply_is_integer(p.type) && !ply_real_readable(w, d, p.type))
              fail(path, "vertex " + std::to_string(j) + " has a coordinate " + shown(w) + " beyond the range of its type " +
                             ply_type_name(p.type));
          } else {
            value(e, j, p, w);
          }
          continue;
        }
        std::int64_t n = 0;
        if (!parse_integer(w, n) || n < 0 || static_cast<std::uint64_t>(n) > ply_max(p.count_type))
          fail(path, "PLY element '" + e.name + "' item " + std::to_string(j) + ": bad list length " + shown(w));
        const bool strip = is_strip_list(e, p);
        for (std::int64_t k = 0; k < n; ++k) {
          const std::string_view v = c.word();
          if (v.empty()) fail(path, ply_truncated(e, j));
          if (strip) {
            std::int64_t i = 0;
            if (!parse_integer(v, i) || i < -1)
              fail(path, "PLY tristrips item " + std::to_string(j) + ": " + shown(v) + " is not a vertex index or -1");
            strips.push_back(i);
          } else {
            value(e, j, p, v);
          }
        }
      }
    }
  }
  c.skip_space();
  if (!c.at_end()) fail(path, "holds more data than its PLY header declares");
}

/// Appends the triangles of triangle strips (-1 ends a strip) to `polygons`:
/// in a strip a b c d e ..., (a b c), (c b d), (c d e), ... every other one
/// turned so that all face one way. Triangles that repeat a vertex (the
/// joins of a strip) are skipped: they are the encoding, not faces.
void decode_strips(const std::string& path, const std::vector<std::int64_t>& strips,
                   std::vector<std::vector<std::size_t>>& polygons) {
  std::size_t run = 0;  // vertices in the current strip so far
  for (std::size_t i = 0; i < strips.size(); ++i) {
    if (strips[i] == -1) {
      run = 0;
      continue;
    }
    if (strips[i] < 0) fail(path, "PLY tristrips index " + std::to_string(i) + " is negative (only -1 ends a strip)");
    if (++run < 3) continue;
    const std::size_t a = std::size_t(strips[i - 2]), b = std::size_t(strips[i - 1]), c = std::size_t(strips[i]);
    if (a == b || b == c || a == c) continue;
    if (run % 2 == 1)
      polygons.push_back({a, b, c});
    else
      polygons.push_back({b, a, c});
  }
}

Soup load_ply(const std::string& path, std::string& data) {
  const PlyLayout layout = parse_ply_header(path, data);
  std::vector<std::int64_t> strips;
  Soup soup;
  if (layout.format == PlyFormat::ascii) {
    std::vector<std::pair<std::size_t, std::size_t>> zeroed;
    check_ply_ascii_body(path, data, layout, strips, zeroed, soup.report.zeroed_property);
    if (!zeroed.empty()) {
      // One pass: each such word becomes "0".
      soup.report.zeroed_values = zeroed.size();
      soup.report.zeroed_value = data.substr(zeroed[0].first, zeroed[0].second);
      std::string out;
      out.reserve(data.size());
      std::size_t at = 0;
      for (const auto& [offset, length] : zeroed) {
        out.append(data, at, offset - at);
        out.push_back('0');
        at = offset + length;
      }
      out.append(data, at, std::string::npos);
      data.swap(out);
    }
  } else {
    std::string body;
    check_ply_binary_body(path, data, layout, strips, layout.converted() ? &body : nullptr);
    if (layout.converted()) data.replace(layout.body, std::string::npos, body);
  }
  // The properties CGAL does not read are declared as the types they were
  // converted to (a binary body, above; an ASCII one reads the same), from the
  // last header line to the first (properties are in the header's order), so
  // that the offsets of the lines before stay valid.
  for (auto e = layout.elements.rbegin(); e != layout.elements.rend(); ++e)
    for (auto it = e->properties.rbegin(); it != e->properties.rend(); ++it) {
      const PlyProperty& p = *it;
      if (!p.read_as) continue;
      const std::string line = p.list ? std::string("property list ") + ply_type_name(p.count_type) + " " +
                                            ply_type_name(*p.read_as) + " " + p.name
                                      : std::string("property ") + ply_type_name(*p.read_as) + " " + p.name;
      data.replace(p.line_begin, p.line_end - p.line_begin, line);
    }
  if (layout.vertices == 0) fail(path, "has no vertices");
  if (layout.faces == 0 && strips.empty()) fail(path, "has no faces");
  // The body checks above have seen every declared item in the file, so these
  // counts are bounded by its size.
  soup.points.reserve(static_cast<std::size_t>(layout.vertices));
  soup.polygons.reserve(static_cast<std::size_t>(layout.faces));
  bool ok = false;
  {
    MemoryStream in(data);
    ok = run_cgal(path, "PLY",
                  [&] { return CGAL::IO::read_PLY(in, soup.points, soup.polygons, CGAL::parameters::verbose(false)); });
  }
  release(data);
  if (!ok) fail(path, "CGAL could not parse it as PLY");
  if (soup.points.size() != layout.vertices || soup.polygons.size() != layout.faces)
    fail(path, "CGAL read " + std::to_string(soup.points.size()) + " vertices and " +
                   std::to_string(soup.polygons.size()) + " faces, the header declares " +
                   std::to_string(layout.vertices) + " and " + std::to_string(layout.faces));
  decode_strips(path, strips, soup.polygons);
  if (soup.polygons.empty()) fail(path, "has no faces: its triangle strips hold no triangle");
  return soup;
}

// ------------------------------------------------------------------ OBJ

struct ObjScan {
  std::size_t vertices = 0;
  LoadReport report;  // the weights it noted (weighted_vertices, ...)
  std::vector<std::size_t> corners;  // resolved 0-based indices of every face, in order
  std::vector<std::size_t> sizes;    // corners of each face
};

/// An OBJ file's statements: '#' starts a comment that runs to the end of its
/// line (also after a statement: "f 1 2 3 # lid"), and a line that ends in a
/// backslash goes on on the next line (the OBJ specification's continuation).
class ObjStatements {
 public:
  explicit ObjStatements(std::string_view text) : c_(text, 0) {}
  bool at_end() const { return c_.at_end(); }
  /// The next statement; `line` gets the number (from 1) of its first line.
  std::string_view next(std::size_t& line) {
    line = ++line_;
    std::string_view l = strip_comment(c_.line());
    if (!continues(l)) return l;
    joined_.clear();
    for (;;) {
      const bool more = continues(l);
      joined_.append(l.data(), more ? l.find_last_not_of(" \t\r\v\f") : l.size());
      if (!more || c_.at_end()) break;
      joined_ += ' ';
      ++line_;
      l = strip_comment(c_.line());
    }
    return joined_;
  }

 private:
  static bool continues(std::string_view l) {
    const std::size_t last = l.find_last_not_of(" \t\r\v\f");
    return last != std::string_view::npos && l[last] == '\\';
  }
  TextCursor c_;
  std::size_t line_ = 0;
  std::string joined_;
};

/// Checks the 'v' and 'f' statements and resolves the face indices, to hold
/// CGAL's result against (CGAL lets index 0 and one past the last vertex
/// through).
ObjScan scan_obj(const std::string& path, const std::string& text) {
  ObjScan scan;
  ObjStatements statements(text);
  std::vector<std::string_view> words;
  while (!statements.at_end()) {
    std::size_t line_number = 0;
    split_words(statements.next(line_number), words);
    if (words.empty()) continue;
    if (words[0] == "v") {
      if (words.size() < 4)
        fail(path, "vertex " + std::to_string(scan.vertices) + " (line " + std::to_string(line_number) + ") has " +
                       std::to_string(words.size() - 1) + " coordinates, expected 3");
      for (std::size_t k = 1; k <= 3; ++k) {
        double d = 0.0;
        if (!parse_number(words[k], d))
          fail(path, "vertex " + std::to_string(scan.vertices) + " (line " + std::to_string(line_number) +
                         "): " + shown(words[k]) + " is not a number");
        if (!std::isfinite(d))
          fail(path, "vertex " + std::to_string(scan.vertices) + " (line " + std::to_string(line_number) +
                         ") has a non-finite coordinate " + shown(words[k]));
      }
      // "v x y z w": w, the weight of rational curves, means nothing to a
      // polygon; read as x y z (as CGAL, Blender and tinyobjloader do), and
      // said when it is not 1. (Seven numbers are x y z and a colour.)
      double w = 1.0;
      if (words.size() == 5 && (!parse_number(words[4], w) || w != 1.0)) {
        if (scan.report.weighted_vertices++ == 0) {
          scan.report.first_weighted_vertex = scan.vertices;
          scan.report.first_weight = std::string(words[4]);
        }
      }
      ++scan.vertices;
    } else if (words[0] == "f") {
      const std::size_t f = scan.sizes.size();
      for (std::size_t k = 1; k < words.size(); ++k) {
        const std::string_view w = words[k].substr(0, words[k].find('/'));
        std::int64_t i = 0;
        if (!parse_integer(w, i))
          fail(path, "face " + std::to_string(f) + " (line " + std::to_string(line_number) + "): " + shown(words[k]) +
                         " is not a vertex index");
        if (i == 0)
          fail(path, "face " + std::to_string(f) + " (line " + std::to_string(line_number) +
                         ") uses vertex index 0; OBJ indices start at 1");
        // Negative indices count back from the last vertex read so far.
        const std::int64_t resolved = i > 0 ? i - 1 : static_cast<std::int64_t>(scan.vertices) + i;
        if (resolved < 0)
          fail(path, "face " + std::to_string(f) + " (line " + std::to_string(line_number) + ") refers to vertex " +
                         std::to_string(i) + " before " + std::to_string(-i) + " vertices were read");
        scan.corners.push_back(static_cast<std::size_t>(resolved));
      }
      scan.sizes.push_back(words.size() - 1);
    }
  }
  return scan;
}

/// Whether CGAL's polygons are the scanned faces, index for index.
bool same_faces(const std::vector<std::vector<std::size_t>>& polygons, const ObjScan& scan) {
  if (polygons.size() != scan.sizes.size()) return false;
  std::size_t k = 0;
  for (std::size_t f = 0; f < polygons.size(); ++f) {
    if (polygons[f].size() != scan.sizes[f]) return false;
    for (std::size_t i : polygons[f])
      if (i != scan.corners[k++]) return false;
  }
  return true;
}

Soup load_obj(const std::string& path, std::string& text) {
  const ObjScan scan = scan_obj(path, text);
  if (scan.vertices == 0) fail(path, "has no vertices");
  if (scan.sizes.empty()) fail(path, "has no faces");
  // CGAL gets the 'v' and 'f' statements only, one per line and without
  // comments: it refuses the whole file on a statement it does not know (such
  // as 'l' polylines), and everything else is ignored anyway. Tabs become
  // spaces: CGAL 5.5 skips to the next space after each face index, so with
  // tabs between indices (as in MEPP2's bimba_deformed.obj) it would keep only
  // the first one.
  std::string statements;
  statements.reserve(text.size());
  {
    ObjStatements c(text);
    std::vector<std::string_view> words;
    while (!c.at_end()) {
      std::size_t line_number = 0;
      const std::string_view line = c.next(line_number);
      split_words(line, words);
      if (words.empty() || (words[0] != "v" && words[0] != "f")) continue;
      statements.append(line.data(), line.size());
      statements += '\n';
    }
  }
  release(text);
  std::replace_if(
      statements.begin(), statements.end(), [](char c) { return c == '\t' || c == '\v' || c == '\f'; }, ' ');
  Soup soup;
  soup.points.reserve(scan.vertices);
  soup.polygons.reserve(scan.sizes.size());
  bool ok = false;
  {
    MemoryStream in(statements);
    ok = run_cgal(path, "OBJ",
                  [&] { return CGAL::IO::read_OBJ(in, soup.points, soup.polygons, CGAL::parameters::verbose(false)); });
  }
  release(statements);
  // CGAL's own index check is weaker than ours (and runs later): report ours.
  for (std::size_t f = 0, k = 0; f < scan.sizes.size(); ++f)
    for (std::size_t end = k + scan.sizes[f]; k < end; ++k)
      if (scan.corners[k] >= scan.vertices)
        fail(path, "face " + std::to_string(f) + " refers to vertex " + std::to_string(scan.corners[k] + 1) +
                       " (1-based), but the file has " + std::to_string(scan.vertices) + " vertices");
  if (!ok) fail(path, "CGAL could not parse it as OBJ");
  if (soup.points.size() != scan.vertices || !same_faces(soup.polygons, scan))
    fail(path, "CGAL read its vertices or faces differently from their text");
  soup.report = scan.report;
  return soup;
}

// ------------------------------------------------------------------ STL

/// The triangle count a binary STL header declares (bytes 80-83, little
/// endian); `data` holds at least 84 bytes.
std::uint32_t stl_declared_count(const std::string& data) {
  std::uint32_t n = 0;
  for (int k = 3; k >= 0; --k) n = (n << 8) | static_cast<unsigned char>(data[80 + k]);
  return n;
}

/// True when `data` is laid out as a binary STL: an 80-byte header, a
/// triangle count n and n records of 50 bytes.
bool binary_stl_layout(const std::string& data) {
  return data.size() >= 84 && data.size() == 84 + 50 * std::uint64_t(stl_declared_count(data));
}

/// An ASCII STL (in lower case) read word by word as CGAL's parser reads it
/// (words it does not know are skipped), refusing what CGAL would refuse with
/// no more than "could not parse", or misread: a coordinate word that is not
/// a number as a whole (CGAL reads "0x1p0" as 0 and skips "x1p0" as a word,
/// so a last coordinate in hexadecimal came out as 0), a non-finite one, a
/// facet without 3 vertices, a file without 'endsolid'.
void check_stl_ascii(const std::string& path, const std::string& text) {
  TextCursor c(text, 0);
  c.word();  // "solid"
  std::uint64_t facets = 0;
  bool ended = false, in_solid = false;
  auto line = [&] {  // of the word just read (counted only for a message)
    return "line " + std::to_string(1 + std::count(text.begin(), text.begin() + std::ptrdiff_t(c.pos()), '\n'));
  };
  auto where = [&](std::uint64_t f) { return "facet " + std::to_string(f) + " (" + line() + ")"; };
  for (std::string_view w = c.word(); !w.empty(); w = c.word()) {
    if (w == "solid") {
      if (in_solid) fail(path, "a 'solid' inside another, without 'endsolid' between them (" + line() + ")");
      in_solid = true;
    } else if (w == "endsolid") {
      ended = true;
      in_solid = false;
    } else if (w == "facet") {
      int vertices = 0;
      for (w = c.word();; w = c.word()) {
        if (w.empty()) fail(path, "truncated: " + where(facets) + " has no 'endfacet'");
        if (w == "endfacet") break;
        if (w != "vertex") continue;
        if (++vertices > 3) fail(path, where(facets) + " has more than 3 vertices; STL facets are triangles");
        for (int k = 0; k < 3; ++k) {
          const std::string_view x = c.word();
          double d = 0.0;
          if (!parse_number(x, d)) fail(path, where(facets) + ": " + shown(x) + " is not a number");
          if (!std::isfinite(d)) fail(path, where(facets) + " has a non-finite coordinate " + shown(x));
        }
      }
      if (vertices != 3)
        fail(path, where(facets) + " has " + counted(std::uint64_t(vertices), "vertex", "vertices") +
                       "; STL facets are triangles");
      ++facets;
    }
  }
  if (!ended || in_solid)
    fail(path, "truncated: no 'endsolid' after " + counted(facets, "facet", "facets"));
}

Soup load_stl(const std::string& path, std::string& data) {
  // ASCII STL keywords in capitals ("SOLID", "FACET NORMAL", ...), as some
  // CAD exporters write them: CGAL's reader knows them in lower case only, and
  // takes such a file for binary. Lower case changes nothing else that
  // counts (the numbers read the same; a solid's name is not kept).
  {
    std::size_t i = 0;
    while (i < data.size() && std::isspace(static_cast<unsigned char>(data[i]))) ++i;
    std::string first = data.substr(i, 5);
    for (char& c : first) c = char(std::tolower(static_cast<unsigned char>(c)));
    const bool binary = binary_stl_layout(data);
    if (first == "solid" && !binary) {
      for (char& c : data) c = char(std::tolower(static_cast<unsigned char>(c)));
      check_stl_ascii(path, data);
    }
    // Neither ASCII nor binary: CGAL would read the bytes as binary records
    // all the same (an ASCII STL behind a stray byte came out as one
    // zero-area triangle; a count below the records, as the first records).
    if (first != "solid" && !binary) {
      std::ostringstream msg;
      msg << "is neither an ASCII STL (it does not start with 'solid') nor a binary STL (";
      if (data.size() < 84) {
        msg << "it has " << data.size() << " bytes, fewer than the 84 of a binary STL's header and count)";
      } else {
        const std::uint32_t n = stl_declared_count(data);
        msg << "its header declares " << counted(n, "triangle", "triangles") << ", " << 84 + 50 * std::uint64_t(n)
            << " bytes with the header, but the file has " << data.size() << ")";
      }
      fail(path, msg.str());
    }
  }
  Soup soup;
  bool ok = false;
  {
    MemoryStream in(data);
    ok = run_cgal(path, "STL",
                  [&] { return CGAL::IO::read_STL(in, soup.points, soup.polygons, CGAL::parameters::verbose(false)); });
  }
  release(data);
  if (!ok) fail(path, "CGAL could not parse it as STL (malformed or truncated)");
  return soup;
}

// ------------------------------------------------------------------ soup -> mesh

/// Checks the soup; returns the bounding box of all its points.
BoundingBox check_soup(const std::string& path, const Soup& soup) {
  if (soup.points.empty()) fail(path, "has no vertices");
  if (soup.polygons.empty()) fail(path, "has no faces");
  if (soup.points.size() > static_cast<std::size_t>(std::numeric_limits<int>::max() / 4))
    fail(path, "has too many vertices");
  BoxBuilder box;
  for (std::size_t i = 0; i < soup.points.size(); ++i) {
    const auto& p = soup.points[i];
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
      fail(path, "vertex " + std::to_string(i) + " has a non-finite coordinate (" + format_double(p[0]) + " " +
                     format_double(p[1]) + " " + format_double(p[2]) + ")");
    box.add(Vec3(p[0], p[1], p[2]));
  }
  if (const std::string problem = coordinate_range_problem(box.box); !problem.empty()) fail(path, problem);
  for (std::size_t f = 0; f < soup.polygons.size(); ++f) {
    const auto& polygon = soup.polygons[f];
    if (polygon.size() < 3)
      fail(path, "face " + std::to_string(f) + " has " + std::to_string(polygon.size()) +
                     " vertices; a face needs at least 3");
    for (std::size_t i : polygon)
      if (i >= soup.points.size()) {
        // A negative index of the file arrives wrapped around.
        const std::string shown_index = i > std::numeric_limits<std::size_t>::max() / 2
                                            ? std::to_string(static_cast<std::int64_t>(i))
                                            : std::to_string(i);
        fail(path, "face " + std::to_string(f) + " refers to vertex " + shown_index + ", but the file has " +
                       std::to_string(soup.points.size()) + " vertices");
      }
  }
  return box.box;
}

/// The checked soup made flat; frees the nested polygons as it goes.
FlatSoup flatten(const std::string& path, Soup&& soup) {
  FlatSoup flat;
  flat.points = std::move(soup.points);
  std::size_t corners = 0;
  bool triangles = true;
  for (const auto& polygon : soup.polygons) {
    corners += polygon.size();
    triangles = triangles && polygon.size() == 3;
  }
  flat.corners.reserve(corners);
  if (!triangles) flat.sizes.reserve(soup.polygons.size());
  for (std::size_t f = 0; f < soup.polygons.size(); ++f) {
    auto& polygon = soup.polygons[f];
    // check_soup has bounded every index by the vertex count.
    for (std::size_t i : polygon) flat.corners.push_back(static_cast<std::uint32_t>(i));
    if (!triangles) {
      if (polygon.size() > std::numeric_limits<std::uint32_t>::max())
        fail(path, "face " + std::to_string(f) + " has too many vertices");
      flat.sizes.push_back(static_cast<std::uint32_t>(polygon.size()));
    }
    release(polygon);
  }
  release(soup.polygons);
  return flat;
}

/// Entries i of a map of vertices (first_at_position, seam_roots) that send
/// i to another vertex: vertices at the position of an earlier one, or joined
/// onto an earlier one.
std::size_t count_not_own(const std::vector<std::uint32_t>& first) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < first.size(); ++i) n += first[i] != i;
  return n;
}

/// The corners of each polygon with repeated indices dropped, keeping the
/// first occurrence of each (a set for long polygons, so that a huge one
/// stays linear).
class PolygonCorners {
 public:
  const std::vector<std::uint32_t>& operator()(const std::uint32_t* polygon, std::size_t size) {
    corners_.clear();
    if (size <= 32) {
      for (std::size_t k = 0; k < size; ++k)
        if (std::find(corners_.begin(), corners_.end(), polygon[k]) == corners_.end()) corners_.push_back(polygon[k]);
    } else {
      seen_.clear();
      for (std::size_t k = 0; k < size; ++k)
        if (seen_.insert(polygon[k]).second) corners_.push_back(polygon[k]);
    }
    return corners_;
  }

 private:
  std::vector<std::uint32_t> corners_;
  std::unordered_set<std::uint32_t> seen_;
};

/// Calls visit(corners) for every polygon of the soup, in file order, with
/// its repeated corners dropped.
template <class Visit>
void for_each_polygon(const FlatSoup& soup, Visit&& visit) {
  PolygonCorners filter;
  const std::uint32_t* next = soup.corners.data();
  const std::size_t n = soup.polygon_count();
  for (std::size_t f = 0; f < n; ++f) {
    const std::size_t size = soup.sizes.empty() ? 3 : soup.sizes[f];
    visit(filter(next, size));
    next += size;
  }
}

/// Seams: an edge between two positions that two faces write on different
/// vertices (positions compared as first_at_position does). Vertices at one
/// position joined through such edges form a set; returns, for every vertex,
/// the lowest vertex of its set (itself when it is on no seam). Vertices that
/// share a position but no edge (a pinch, two fans touching at a point) stay
/// apart: joining them would make a non-manifold vertex.
std::vector<std::uint32_t> seam_roots(const FlatSoup& soup, const std::vector<std::uint32_t>& first) {
  std::vector<std::uint32_t> root(first.size());
  for (std::size_t v = 0; v < root.size(); ++v) root[v] = std::uint32_t(v);
  auto find = [&](std::uint32_t v) {
    while (root[v] != v) v = root[v] = root[root[v]];
    return v;
  };
  auto join = [&](std::uint32_t a, std::uint32_t b) {
    a = find(a), b = find(b);
    if (a != b) root[std::max(a, b)] = std::min(a, b);  // the lower one stays the root
  };
  struct EdgeAt {
    std::uint64_t positions;  // the first vertices at its two ends' positions, lower first
    std::uint32_t a, b;       // its own ends, in that order
  };
  // Only edges with an end at a position other vertices share can be written
  // on different vertices; the others (most of a mesh) are left out of the
  // sort. Whether an edge is kept depends on its two positions only, so an
  // edge's group below is kept whole or not at all, and a group left out
  // joins nothing (its faces write the same two vertices).
  std::vector<char> shared(first.size(), 0);
  for (std::size_t v = 0; v < first.size(); ++v)
    if (first[v] != v) shared[v] = shared[first[v]] = 1;
  std::vector<EdgeAt> edges;
  for_each_polygon(soup, [&](const std::vector<std::uint32_t>& corners) {
    if (corners.size() < 3) return;
    for (std::size_t k = 0; k < corners.size(); ++k) {
      std::uint32_t a = corners[k], b = corners[(k + 1) % corners.size()];
      if (first[a] == first[b] || !(shared[a] || shared[b])) continue;
      if (first[a] > first[b]) std::swap(a, b);
      edges.push_back({(std::uint64_t(first[a]) << 32) | first[b], a, b});
    }
  });
  std::sort(edges.begin(), edges.end(), [](const EdgeAt& x, const EdgeAt& y) { return x.positions < y.positions; });
  // Only edges that two faces write: joining those of three or more faces
  // would make a non-manifold edge (loading splits such edges apart).
  for (std::size_t i = 0, j = 0; i < edges.size(); i = j) {
    while (j < edges.size() && edges[j].positions == edges[i].positions) ++j;
    if (j - i != 2) continue;
    join(edges[i].a, edges[i + 1].a);
    join(edges[i].b, edges[i + 1].b);
  }
  for (std::size_t v = 0; v < root.size(); ++v) root[v] = find(std::uint32_t(v));
  return root;
}

/// The edge between vertices a and b as one integer, whichever way round.
std::uint64_t undirected_edge(std::uint32_t a, std::uint32_t b) {
  return a < b ? (std::uint64_t(a) << 32) | b : (std::uint64_t(b) << 32) | a;
}

/// Sorts undirected edges a << 32 | b (a < b, undirected_edge) by edge,
/// stably; `edge(x)` reads an item's edge. The key is a * n + b (fewer bits,
/// so fewer passes, than the edge itself), n the vertex count (every corner
/// is below it).
template <class T, class EdgeFn>
void sort_by_edge(std::vector<T>& items, std::uint64_t vertices, EdgeFn&& edge) {
  if (vertices <= (std::uint64_t(1) << 31))
    radix_sort(items, bits_for(vertices * vertices), [vertices, &edge](const T& x) {
      const std::uint64_t e = edge(x);
      return (e >> 32) * vertices + (e & 0xffffffffu);
    });
  else
    radix_sort(items, 64, edge);
}

/// Triangles and edges of the mesh the soup makes when no face needs
/// splitting (splits add vertices and edges beyond these): the mesh's
/// reservation. Exact, because a reservation too large stays resident where
/// the arrays lie on huge pages (examples/msdm/allocation.cpp).
std::pair<std::size_t, std::size_t> triangles_and_edges(const FlatSoup& soup, std::size_t vertices) {
  std::vector<std::uint64_t> edges;
  edges.reserve(soup.corners.size());
  std::size_t triangles = 0;
  for_each_polygon(soup, [&](const std::vector<std::uint32_t>& corners) {
    if (corners.size() < 3) return;
    // The fan's edges: the polygon's outline and its diagonals from corner 0
    // (a concave polygon's ear diagonals differ: the count is a reservation).
    triangles += corners.size() - 2;
    for (std::size_t k = 1; k < corners.size(); ++k) edges.push_back(undirected_edge(corners[k - 1], corners[k]));
    edges.push_back(undirected_edge(corners.back(), corners[0]));
    for (std::size_t k = 2; k + 1 < corners.size(); ++k) edges.push_back(undirected_edge(corners[0], corners[k]));
  });
  sort_by_edge(edges, vertices, [](std::uint64_t e) { return e; });
  return {triangles, static_cast<std::size_t>(std::unique(edges.begin(), edges.end()) - edges.begin())};
}

/// OpenMesh prints a line to omerr for every face add_face refuses; the
/// refusal is expected here (and answered by splitting), so the stream is
/// muted while the mesh is built. A mutex keeps concurrent loads consistent.
class MutedOpenMeshErrors {
 public:
  MutedOpenMeshErrors() : lock_(mutex()), was_enabled_(omerr().is_enabled()) { omerr().disable(); }
  ~MutedOpenMeshErrors() {
    if (was_enabled_) omerr().enable();
  }
  MutedOpenMeshErrors(const MutedOpenMeshErrors&) = delete;
  MutedOpenMeshErrors& operator=(const MutedOpenMeshErrors&) = delete;

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  bool was_enabled_;
};

/// Splits one polygon into triangles, as index triples into its corner list,
/// each in the polygon's own orientation. The fan from the first corner, as
/// OpenMesh's triangulate() makes it, whenever it covers the polygon: always
/// for a convex polygon (every turn of its outline the same way about its
/// Newell normal), and for a concave one when every fan triangle turns the
/// polygon's way (then they cover it exactly once). Otherwise, as MeshLab and
/// Assimp do, the polygon is cut at its ears, in the plane of the normal's two
/// smaller axes: such a fan folds triangles over and leaves part of the
/// polygon uncovered. Keeping the fan wherever it is sound keeps the
/// triangles (and so MSDM's same-connectivity test) independent of the
/// positions for all but those polygons.
class PolygonTriangulator {
 public:
  /// Ear clipping costs up to (corners)^3; a polygon with more corners than
  /// this is fanned (and counted apart) even where its fan folds.
  static constexpr std::size_t kMaxEarCorners = 256;

  enum class Kind { fan, ears, folded_fan };

  Kind operator()(const std::vector<Vec3>& p, std::vector<std::array<std::uint32_t, 3>>& out) {
    const std::size_t n = p.size();
    out.clear();
    Vec3 normal = Vec3::Zero();  // Newell's normal: twice the vector area
    for (std::size_t i = 0; i < n; ++i) normal += p[i].cross(p[(i + 1) % n]);
    bool convex = true;
    for (std::size_t i = 0; i < n && convex; ++i) {
      const Vec3 &a = p[(i + n - 1) % n], &b = p[i], &c = p[(i + 1) % n];
      convex = (b - a).cross(c - b).dot(normal) >= 0.0;
    }
    if (convex || !(normal.squaredNorm() > 0.0)) return fan(n, out);
    // 2-D coordinates across the normal's largest axis, turned so that the
    // outline runs counter-clockwise.
    int axis = 0;
    normal.cwiseAbs().maxCoeff(&axis);
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    const double sign = normal[axis] > 0 ? 1.0 : -1.0;
    xy_.resize(n);
    for (std::size_t i = 0; i < n; ++i) xy_[i] = {p[i][u], sign * p[i][v]};
    bool fan_folds = false;
    for (std::size_t k = 1; k + 1 < n && !fan_folds; ++k) fan_folds = !(cross(xy_[0], xy_[k], xy_[k + 1]) > 0.0);
    if (!fan_folds) return fan(n, out);
    if (n > kMaxEarCorners) {
      fan(n, out);
      return Kind::folded_fan;
    }
    next_.resize(n);
    prev_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      next_[i] = std::uint32_t((i + 1) % n);
      prev_[i] = std::uint32_t((i + n - 1) % n);
    }
    std::size_t left = n;
    std::uint32_t i = 0;
    std::size_t since_clip = 0;  // corners tried since the last ear
    while (left > 3) {
      if (since_clip == left) {  // no ear (a self-intersecting outline): fan what is left
        const std::uint32_t start = i;
        std::uint32_t b = next_[start];
        while (next_[b] != start) {
          out.push_back({start, b, next_[b]});
          b = next_[b];
        }
        return Kind::ears;
      }
      const std::uint32_t a = prev_[i], c = next_[i];
      if (is_ear(a, i, c)) {
        out.push_back({a, i, c});
        next_[a] = c;
        prev_[c] = a;
        --left;
        since_clip = 0;
        i = a;  // a's ear status changed: try it next
      } else {
        ++since_clip;
        i = c;
      }
    }
    out.push_back({prev_[i], i, next_[i]});
    return Kind::ears;
  }

 private:
  static double cross(const std::array<double, 2>& o, const std::array<double, 2>& a,
                      const std::array<double, 2>& b) {
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  }

  /// (a, b, c) turns left and holds no other remaining corner (on its edges
  /// included, unless the corner sits on one of a, b, c).
  bool is_ear(std::uint32_t a, std::uint32_t b, std::uint32_t c) const {
    const auto &pa = xy_[a], &pb = xy_[b], &pc = xy_[c];
    if (!(cross(pa, pb, pc) > 0.0)) return false;
    for (std::uint32_t k = next_[c]; k != a; k = next_[k]) {
      const auto& q = xy_[k];
      if (q == pa || q == pb || q == pc) continue;
      if (cross(pa, pb, q) >= 0.0 && cross(pb, pc, q) >= 0.0 && cross(pc, pa, q) >= 0.0) return false;
    }
    return true;
  }

  static Kind fan(std::size_t n, std::vector<std::array<std::uint32_t, 3>>& out) {
    for (std::size_t k = 1; k + 1 < n; ++k) out.push_back({0, std::uint32_t(k), std::uint32_t(k + 1)});
    return Kind::fan;
  }

  std::vector<std::array<double, 2>> xy_;
  std::vector<std::uint32_t> next_, prev_;
};

/// Counts the triangles smaller than 1e-12 of the bounding box's largest side
/// (zero-area ones aside), and refuses a mesh most of whose triangles are:
/// double precision cannot resolve them against that scale (the closest-point
/// tie tolerance is 1e-14 of the diagonal, so every query near them tests
/// them all, and a self-comparison is no longer 0). Found on a mesh shrunk to
/// a point but for one vertex.
class UnresolvableFaces {
 public:
  explicit UnresolvableFaces(double largest_side) : largest_side_(largest_side), limit_(1e-12 * largest_side) {}

  void add(const Mesh::Point& a, const Mesh::Point& b, const Mesh::Point& c) {
    // The largest coordinate difference (no squares: no underflow at 1e-300).
    const double longest = std::max({(b - a).l8_norm(), (c - b).l8_norm(), (a - c).l8_norm()});
    if (!(longest > 0.0)) return;  // all corners at one point: a zero-area face, counted apart
    ++sized_;
    if (longest < limit_) {
      ++tiny_;
      largest_tiny_ = std::max(largest_tiny_, longest);
    }
  }

  void check(const std::string& path) const {
    if (tiny_ == 0 || 2 * tiny_ <= sized_) return;
    std::ostringstream msg;
    msg.precision(3);
    msg << tiny_ << " of its " << sized_ << " faces are smaller than 1e-12 of the bounding box's largest side (up to "
        << largest_tiny_ << " against " << largest_side_
        << "): double precision cannot measure them at that scale (a stray vertex far from the rest?)";
    fail(path, msg.str());
  }

 private:
  double largest_side_, limit_;
  std::size_t tiny_ = 0, sized_ = 0;
  double largest_tiny_ = 0.0;
};

/// Which polygons to turn (corner order reversed) so that every edge shared
/// by exactly two polygons is used in opposite directions by them: a
/// consistent orientation, without which the halfedge mesh can only take the
/// turned ones on vertices of their own, cut from their neighbours (the
/// curvature and the windows then stop at those cuts). Each part connected
/// through such edges keeps the orientation of the majority of its polygons
/// (of its lowest-numbered polygon on a tie). A part that cannot be oriented
/// (a Moebius band) is left as the file has it. Edges of three or more
/// polygons, and polygons on the same corners as the other one of their edge
/// (a face written twice), join nothing: those are split as non-manifold.
/// Returns the count of polygons to turn; flip[f] set for each.
std::size_t orientation_flips(const FlatSoup& soup, std::size_t vertices, std::vector<char>& flip) {
  const std::size_t n = soup.polygon_count();
  flip.assign(n, 0);
  // Every polygon side as (undirected edge, polygon, forward), sorted by edge.
  struct Side {
    std::uint64_t edge;
    std::uint32_t polygon;
    bool forward;
  };
  std::vector<Side> sides;
  sides.reserve(soup.corners.size());
  std::vector<std::uint64_t> corner_set(n, 0);  // a hash of each polygon's sorted corners
  std::vector<std::uint32_t> sorted;
  std::uint32_t f = 0;
  for_each_polygon(soup, [&](const std::vector<std::uint32_t>& corners) {
    if (corners.size() >= 3) {
      for (std::size_t k = 0; k < corners.size(); ++k) {
        const std::uint32_t a = corners[k], b = corners[(k + 1) % corners.size()];
        sides.push_back({undirected_edge(a, b), f, a < b});
      }
      sorted.assign(corners.begin(), corners.end());
      std::sort(sorted.begin(), sorted.end());
      std::uint64_t h = sorted.size();
      for (const std::uint32_t c : sorted) h = (h ^ c) * 0x9E3779B97F4A7C15ull;
      corner_set[f] = h;
    }
    ++f;
  });
  // By edge, then polygon: the sides are listed in polygon order, and the
  // sort keeps that order among equal edges (stable).
  sort_by_edge(sides, vertices, [](const Side& x) { return x.edge; });
  // Links between the two polygons of each manifold edge, both ways (CSR):
  // `turn` = the two use the edge in the same direction, so exactly one of
  // them must be turned.
  std::vector<std::uint32_t> start(n + 1, 0);
  auto manifold_pair = [&](std::size_t i) {
    return i + 1 < sides.size() && sides[i].edge == sides[i + 1].edge &&
           (i == 0 || sides[i - 1].edge != sides[i].edge) &&
           (i + 2 >= sides.size() || sides[i + 2].edge != sides[i].edge) && sides[i].polygon != sides[i + 1].polygon &&
           corner_set[sides[i].polygon] != corner_set[sides[i + 1].polygon];
  };
  for (std::size_t i = 0; i < sides.size(); ++i)
    if (manifold_pair(i)) ++start[sides[i].polygon + 1], ++start[sides[i + 1].polygon + 1];
  for (std::size_t k = 0; k < n; ++k) start[k + 1] += start[k];
  std::vector<std::pair<std::uint32_t, bool>> link(start[n]);
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < sides.size(); ++i)
      if (manifold_pair(i)) {
        const Side &x = sides[i], &y = sides[i + 1];
        const bool turn = x.forward == y.forward;
        link[fill[x.polygon]++] = {y.polygon, turn};
        link[fill[y.polygon]++] = {x.polygon, turn};
      }
  }
  release(sides);
  // Breadth-first over each part from its lowest-numbered polygon.
  std::vector<char> seen(n, 0);
  std::vector<std::uint32_t> part;
  std::size_t turned = 0;
  for (std::uint32_t root = 0; root < n; ++root) {
    if (seen[root]) continue;
    seen[root] = 1;
    part.assign(1, root);
    std::size_t flips = 0;
    bool orientable = true;
    for (std::size_t head = 0; head < part.size(); ++head) {
      const std::uint32_t g = part[head];
      for (std::uint32_t k = start[g]; k < start[g + 1]; ++k) {
        const auto [h, turn] = link[k];
        const char wanted = char(flip[g] ^ turn);
        if (seen[h]) {
          orientable = orientable && flip[h] == wanted;
          continue;
        }
        seen[h] = 1;
        flip[h] = wanted;
        flips += flip[h];
        part.push_back(h);
      }
    }
    if (!orientable) {
      for (const std::uint32_t g : part) flip[g] = 0;
      flips = 0;
    } else if (2 * flips > part.size()) {  // the majority is turned: turn the others instead
      for (const std::uint32_t g : part) flip[g] ^= 1;
      flips = part.size() - flips;
    }
    turned += flips;
  }
  return turned;
}

/// Builds the mesh, freeing the soup's parts as soon as they are used: the
/// mesh's arrays are reserved at their final size (no growth by doubling
/// unless faces must be split).
Mesh build_mesh(const std::string& path, FlatSoup soup, const BoundingBox& box, const LoadOptions& options,
                LoadReport& report) {
  std::size_t file_vertices = soup.points.size();  // the mesh's vertices before any split
  report.file_vertices = file_vertices;
  report.file_faces = soup.polygon_count();
  // Vertices at one position joined through seams: with `weld`, every face
  // corner goes to the lowest of them (the others stay in the vertex list,
  // without faces); without, they are counted.
  std::vector<std::uint32_t> seam;
  std::size_t joinable = 0;
  {
    const std::vector<std::uint32_t> first = first_at_position(soup.points);
    report.duplicate_positions = count_not_own(first);
    if (report.duplicate_positions > 0) {
      seam = seam_roots(soup, first);
      joinable = count_not_own(seam);
    }
  }
  const bool drop = options.weld && options.drop_welded && joinable > 0;
  if (options.weld && joinable > 0) {
    for (std::uint32_t& c : soup.corners) c = seam[c];
    report.welded_vertices = joinable;
    if (drop) {
      // The joined copies leave the vertex list; the others move up, in order.
      std::vector<std::uint32_t> index(file_vertices);
      std::size_t m = 0;
      for (std::size_t i = 0; i < file_vertices; ++i)
        if (seam[i] == i) {
          index[i] = std::uint32_t(m);
          soup.points[m++] = soup.points[i];
        }
      soup.points.resize(m);
      for (std::uint32_t& c : soup.corners) c = index[c];
      file_vertices = m;
      report.welded_copies_removed = true;
    }
  } else {
    report.seam_vertices = joinable;
  }

  std::size_t reserve_edges = 0, reserve_triangles = 0;
  std::tie(reserve_triangles, reserve_edges) = triangles_and_edges(soup, file_vertices);
  Mesh mesh;
  mesh.reserve(file_vertices, reserve_edges, reserve_triangles);
  for (const auto& p : soup.points) mesh.add_vertex(Mesh::Point(p.x(), p.y(), p.z()));
  release(soup.points);

  MutedOpenMeshErrors muted;
  PolygonTriangulator triangulate;
  std::vector<Vec3> outline;
  const std::vector<std::array<std::uint32_t, 3>> triangle{{0, 1, 2}};
  std::vector<std::array<std::uint32_t, 3>> polygon_pieces;
  std::vector<std::uint32_t> reversed;
  const LoadReport before_faces = report;
  // Adds the soup's faces to `m` (which holds the file's vertices only),
  // polygon f turned when flip[f] (flip empty: none turned).
  auto add_faces = [&](Mesh& m, const std::vector<char>& flip, UnresolvableFaces& small) {
    std::size_t f = 0;
    for_each_polygon(soup, [&](const std::vector<std::uint32_t>& file_corners) {
      const bool turn = !flip.empty() && flip[f++];
      if (file_corners.size() < 3) {
        ++report.dropped_faces;
        return;
      }
      const std::vector<std::uint32_t>* corners_ptr = &file_corners;
      if (turn) {  // the same first corner, the others in reverse
        reversed.assign(1, file_corners[0]);
        reversed.insert(reversed.end(), file_corners.rbegin(), file_corners.rend() - 1);
        corners_ptr = &reversed;
      }
      const std::vector<std::uint32_t>& corners = *corners_ptr;
      const std::vector<std::array<std::uint32_t, 3>>* pieces = &triangle;
      if (corners.size() > 3) {
        ++report.triangulated_polygons;
        outline.clear();
        for (const std::uint32_t c : corners) {
          const Mesh::Point& q = m.point(Mesh::VertexHandle(static_cast<int>(c)));
          outline.emplace_back(q[0], q[1], q[2]);
        }
        const auto kind = triangulate(outline, polygon_pieces);
        report.ear_cut_polygons += kind == PolygonTriangulator::Kind::ears;
        report.folded_fan_polygons += kind == PolygonTriangulator::Kind::folded_fan;
        pieces = &polygon_pieces;
      }
      for (const auto& piece : *pieces) {
        Mesh::VertexHandle v[3] = {Mesh::VertexHandle(static_cast<int>(corners[piece[0]])),
                                   Mesh::VertexHandle(static_cast<int>(corners[piece[1]])),
                                   Mesh::VertexHandle(static_cast<int>(corners[piece[2]]))};
        const Mesh::Point a = m.point(v[0]), b = m.point(v[1]), c = m.point(v[2]);
        if (OpenMesh::cross(b - a, c - a).l8_norm() == 0.0) ++report.degenerate_triangles;  // no squares: no underflow
        small.add(a, b, c);
        if (m.add_face(v[0], v[1], v[2]).is_valid()) continue;
        // Non-manifold vertex or edge, or an orientation no turn could make
        // consistent: as OpenMesh's importer does, put the face on fresh
        // copies of its vertices and mark the copies, the face and its edges.
        for (auto& h : v) {
          h = m.add_vertex(Mesh::Point(m.point(h)));
          m.status(h).set_fixed_nonmanifold(true);
        }
        report.split_vertices += 3;
        const Mesh::FaceHandle face = m.add_face(v[0], v[1], v[2]);
        if (!face.is_valid()) fail(path, "OpenMesh refused a face on fresh vertices");
        m.status(face).set_fixed_nonmanifold(true);
        for (auto e : m.fe_range(face)) m.status(e).set_fixed_nonmanifold(true);
      }
    });
  };
  UnresolvableFaces small(box.maxdim());
  add_faces(mesh, {}, small);
  if (report.split_vertices > 0) {
    // Some faces did not fit: if turning some makes the orientation
    // consistent, build the mesh again with them turned (only then: a mesh
    // that fits as it is pays nothing for this).
    std::vector<char> flip;
    const std::size_t turned = orientation_flips(soup, file_vertices, flip);
    if (turned > 0) {
      std::vector<Mesh::Point> points(file_vertices);
      for (std::size_t i = 0; i < file_vertices; ++i) points[i] = mesh.point(Mesh::VertexHandle(int(i)));
      mesh.clear();
      mesh.reserve(file_vertices, reserve_edges, reserve_triangles);
      for (const Mesh::Point& p : points) mesh.add_vertex(p);
      release(points);
      report = before_faces;
      report.turned_faces = turned;
      small = UnresolvableFaces(box.maxdim());
      add_faces(mesh, flip, small);
    }
  }
  release(soup.corners);
  release(soup.sizes);
  if (mesh.n_faces() == 0)
    fail(path, "has no face left: all " + std::to_string(report.file_faces) + " faces repeat a vertex index");
  small.check(path);
  // Only zero-area triangles (every face a segment or a point): no surface,
  // so no curvature, no projection and no window means anything (the corners
  // of a square written on one line scored MSDM2 0.41 against a tetrahedron).
  if (report.degenerate_triangles == mesh.n_faces())
    fail(path, mesh.n_faces() == 1 ? std::string("has no surface: its one triangle has zero area")
                                   : "has no surface: all " + std::to_string(mesh.n_faces()) + " triangles have zero area");
  // Every radius of the metrics is a fraction of the bounding box's largest
  // side, isolated vertices included (SPEC): say so when they widen it.
  BoxBuilder faces_box;
  for (std::size_t i = 0; i < file_vertices; ++i) {
    const Mesh::VertexHandle vh(static_cast<int>(i));
    if (mesh.is_isolated(vh)) {
      if (report.welded_vertices && !drop && seam[i] != i) continue;  // welded onto an earlier vertex
      ++report.isolated_vertices;
    } else {
      const Mesh::Point& q = mesh.point(vh);
      faces_box.add(Vec3(q[0], q[1], q[2]));
    }
  }
  if (report.isolated_vertices) {
    report.largest_side_of_faces = faces_box.box.maxdim();
    report.largest_side = box.maxdim();
  }
  return mesh;
}

// ------------------------------------------------------------------ writing

/// Output written to a temporary file in the target's folder and renamed over
/// the target on commit(); removed if commit() is never reached.
class AtomicFile {
 public:
  explicit AtomicFile(const std::string& path) : path_(path) {
    const fs::path target(path);
    if (target.filename().empty()) fail(path, "is not a file name");
    static std::atomic<unsigned> counter{0};
    temp_ = target.parent_path() /
            ("." + target.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    out_.open(temp_, std::ios::binary | std::ios::trunc);
    if (!out_) fail(path, "cannot create the temporary file " + temp_.string() + " (" + std::strerror(errno) + ")");
  }
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  ~AtomicFile() {
    if (committed_) return;
    out_.close();
    std::error_code ec;
    fs::remove(temp_, ec);
  }

  /// Appends to `buffer` freely; call flush_if_large() now and then.
  std::string buffer;

  void flush_if_large() {
    if (buffer.size() >= (1u << 20)) flush();
  }

  void commit() {
    flush();
    out_.close();
    if (out_.fail()) fail(path_, "cannot finish writing " + temp_.string());
    std::error_code ec;
    fs::rename(temp_, path_, ec);
    if (ec) fail(path_, "cannot rename the temporary file over it (" + ec.message() + ")");
    committed_ = true;
  }

 private:
  void flush() {
    out_.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    buffer.clear();
    if (!out_) fail(path_, "cannot write " + temp_.string() + " (" + std::strerror(errno) + ")");
  }

  std::string path_;
  fs::path temp_;
  std::ofstream out_;
  bool committed_ = false;
};

void append_double(std::string& out, double v) {
  char buf[40];
  auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 17);
  out.append(buf, r.ptr);
}

void append_point(std::string& out, const Mesh::Point& p) {
  append_double(out, p[0]);
  out += ' ';
  append_double(out, p[1]);
  out += ' ';
  append_double(out, p[2]);
}

/// Output index of every vertex (-1 for deleted ones) and their count.
std::vector<int> output_indices(const Mesh& mesh, std::size_t& count) {
  std::vector<int> index(mesh.n_vertices(), -1);
  count = 0;
  for (auto v : mesh.vertices()) index[v.idx()] = static_cast<int>(count++);
  return index;
}

std::size_t live_faces(const Mesh& mesh) {
  std::size_t n = 0;
  for (auto f : mesh.faces()) {
    (void)f;
    ++n;
  }
  return n;
}

std::array<int, 3> corners_of(const Mesh& mesh, Mesh::FaceHandle f) {
  std::array<int, 3> c = {0, 0, 0};
  int k = 0;
  for (auto v : mesh.fv_range(f)) {
    if (k < 3) c[k] = v.idx();
    ++k;
  }
  return c;
}

void put_le(std::string& out, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) out += static_cast<char>((v >> (8 * i)) & 0xff);
}

void put_le_double(std::string& out, double v) {
  std::uint64_t u = 0;
  std::memcpy(&u, &v, sizeof v);
  put_le(out, u, 8);
}

}  // namespace

// ------------------------------------------------------------------ public API

std::vector<std::string> LoadReport::notes() const {
  std::vector<std::string> lines;
  if (weighted_vertices)
    lines.push_back("ignored the weight w of " + counted(weighted_vertices, "vertex", "vertices") + " (" +
                    shown(first_weight) + " at vertex " + std::to_string(first_weighted_vertex) +
                    (weighted_vertices == 1 ? "" : " first") +
                    "): the coordinates are read as x y z, not divided by w (w weighs rational curves, not polygons)");
  if (zeroed_values)
    lines.push_back("read " + counted(zeroed_values, "value", "values") + " of properties the metric does not use as 0 (" +
                    shown(zeroed_value) + " of property '" + zeroed_property +
                    (zeroed_values == 1 ? "'): CGAL cannot read it as its type" : "' first): CGAL cannot read them as their type") +
                    " (not finite, or beyond its range)");
  if (triangulated_polygons) {
    std::string line = "triangulated " + counted(triangulated_polygons, "polygon", "polygons") + " into triangles";
    std::vector<std::string> parts;
    if (ear_cut_polygons)
      parts.push_back(std::to_string(ear_cut_polygons) + " concave, whose fan from the first corner would fold, cut at " +
                      (ear_cut_polygons == 1 ? "its" : "their") + " ears");
    if (folded_fan_polygons)
      parts.push_back(std::to_string(folded_fan_polygons) + " of more than " +
                      std::to_string(PolygonTriangulator::kMaxEarCorners) + " corners fanned all the same: " +
                      (folded_fan_polygons == 1 ? "its" : "their") + " triangles fold over and overlap");
    if (!parts.empty()) {
      line += " (" + parts[0];
      for (std::size_t k = 1; k < parts.size(); ++k) line += "; " + parts[k];
      line += ")";
    }
    lines.push_back(line);
  }
  if (dropped_faces)
    lines.push_back("dropped " + counted(dropped_faces, "face", "faces") +
                    " repeating a vertex index (no triangle left)");
  if (turned_faces)
    lines.push_back("turned " + counted(turned_faces, "face", "faces") +
                    " to orient " + (turned_faces == 1 ? "it" : "them") +
                    " like their neighbours (each connected part keeps the orientation of most of its faces)");
  if (split_vertices)
    lines.push_back("added " + counted(split_vertices, "vertex", "vertices") +
                    " to split non-manifold vertices and edges");
  if (isolated_vertices) {
    std::string line = "kept " + counted(isolated_vertices, "isolated vertex", "isolated vertices") + " (no incident face)";
    // Widened by more than 1 %: every radius of the metrics grows with it.
    if (largest_side > 1.01 * largest_side_of_faces) {
      std::ostringstream widen;
      widen.precision(3);
      widen << (isolated_vertices == 1 ? "; it widens" : "; they widen") << " the bounding box's largest side from "
            << largest_side_of_faces << " to " << largest_side << ", and every radius of the metrics with it";
      line += widen.str();
    }
    lines.push_back(line);
  }
  if (welded_vertices)
    lines.push_back("welded " + counted(welded_vertices, "vertex", "vertices") + " onto an earlier vertex across " +
                    (welded_vertices == 1 ? "its seam" : "their seams") +
                    (welded_copies_removed ? " (removed from the vertex list)" : " (kept in the vertex list, without faces)"));
  if (welded_vertices && duplicate_positions > welded_vertices) {
    lines.push_back(counted(duplicate_positions - welded_vertices, "other vertex", "other vertices") +
                    " at the position of an earlier vertex, on no seam (kept)");
  } else if (!welded_vertices && duplicate_positions) {
    std::string line = counted(duplicate_positions, "vertex", "vertices") + " at the position of an earlier vertex (kept)";
    if (seam_vertices)
      line += "; " + std::to_string(seam_vertices) + (seam_vertices == 1 ? " of them is" : " of them are") +
              " on edges that other faces write on other vertices at the same positions: seams, not joined, where "
              "the curvature and the windows stop as at a boundary (--weld joins them)";
    lines.push_back(line);
  }
  if (degenerate_triangles)
    lines.push_back("kept " + counted(degenerate_triangles, "zero-area triangle", "zero-area triangles"));
  return lines;
}

/// Classic Mac OS line ends: a text with '\r' and no '\n' has its '\r' read
/// as '\n' (such a file read as one line: "has no faces", or "truncated"). In
/// a binary PLY or OFF only the header is text; a binary STL has none. The
/// length does not change, so offsets into the data stay.
void read_mac_line_ends(Format format, std::string& data) {
  std::size_t end = data.size();
  if (format == Format::stl && binary_stl_layout(data)) return;
  if (format == Format::ply) {
    const std::size_t h = data.find("end_header");
    if (h != std::string::npos && data.substr(0, h).find("format binary") != std::string::npos) end = h + 11;
  } else if (format == Format::off) {
    const std::size_t b = data.substr(0, 64).find("BINARY");
    if (b != std::string::npos) end = b + 7;
  }
  end = std::min(end, data.size());
  const std::string_view text(data.data(), end);
  if (text.find('\n') != std::string_view::npos || text.find('\r') == std::string_view::npos) return;
  std::replace(data.begin(), data.begin() + std::ptrdiff_t(end), '\r', '\n');
}

Mesh load_mesh(const std::string& path, LoadReport* report, const LoadOptions& options) {
  const Format format = known_format(path);
  std::string data = read_whole_file(path);
  // A UTF-8 byte-order mark, as Windows editors write one: not part of the
  // text (it hid OFF's and PLY's keyword, and an OBJ's first vertex line).
  // A binary STL's header is arbitrary bytes: left alone.
  if (data.compare(0, 3, "\xEF\xBB\xBF") == 0 && !(format == Format::stl && binary_stl_layout(data)))
    data.erase(0, 3);
  read_mac_line_ends(format, data);
  if (all_space(data)) fail(path, "is empty");
  Soup soup;
  switch (format) {
    case Format::off:
      soup = load_off(path, data);
      break;
    case Format::ply:
      soup = load_ply(path, data);
      break;
    case Format::obj:
      soup = load_obj(path, data);
      break;
    case Format::stl:
      soup = load_stl(path, data);
      break;
  }
  const BoundingBox box = check_soup(path, soup);
  LoadReport local = std::move(soup.report);
  Mesh mesh = build_mesh(path, flatten(path, std::move(soup)), box, options, local);
  if (report) *report = local;
  return mesh;
}

bool is_stl_path(const std::string& path) { return known_format(path) == Format::stl; }

StlReadBack stl_read_back(const Mesh& mesh) {
  StlReadBack r;
  std::size_t nv = 0;
  const std::vector<int> index = output_indices(mesh, nv);
  std::vector<int> first(mesh.n_vertices(), -1);  // number on reading: order of first appearance
  int next = 0;
  for (auto f : mesh.faces())
    for (int c : corners_of(mesh, f))
      if (first[c] < 0) {
        r.renumbered |= index[c] != next;
        first[c] = next++;
      }
  std::vector<Mesh::Point> points;  // of the vertices with a face: the ones an STL file holds
  for (auto v : mesh.vertices()) {
    if (first[v.idx()] < 0) ++r.isolated;
    else points.push_back(mesh.point(v));
  }
  r.merged = count_not_own(first_at_position(points));
  return r;
}

std::string StlReadBack::losses() const {
  std::string why;
  if (isolated)
    why = counted(isolated, "isolated vertex", "isolated vertices") + " would be lost";
  if (merged)
    why += (why.empty() ? "" : ", and ") + counted(merged, "vertex", "vertices") +
           " at the position of another would merge with it";
  return why;
}

void save_mesh(const std::string& path, const Mesh& mesh) {
  const Format format = known_format(path);
  if (format == Format::stl)
    if (const std::string why = stl_read_back(mesh).losses(); !why.empty())
      fail(path, "STL keeps no vertex list, so this mesh would not read back as it is: " + why +
                     "; write .off, .ply or .obj");
  std::size_t nv = 0;
  const std::vector<int> index = output_indices(mesh, nv);
  const std::size_t nf = live_faces(mesh);

  AtomicFile file(path);
  std::string& out = file.buffer;
  auto face_line = [&](const char* prefix, int base, Mesh::FaceHandle f) {
    const auto c = corners_of(mesh, f);
    out += prefix;
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      out += std::to_string(index[c[k]] + base);
    }
    out += '\n';
    file.flush_if_large();
  };
  auto vertex_lines = [&](const char* prefix) {
    for (auto v : mesh.vertices()) {
      out += prefix;
      append_point(out, mesh.point(v));
      out += '\n';
      file.flush_if_large();
    }
  };

  switch (format) {
    case Format::off:
      out += "OFF\n" + std::to_string(nv) + " " + std::to_string(nf) + " 0\n";
      vertex_lines("");
      for (auto f : mesh.faces()) face_line("3", 0, f);
      break;
    case Format::obj:
      out += "# " + std::to_string(nv) + " vertices, " + std::to_string(nf) + " faces\n";
      vertex_lines("v ");
      for (auto f : mesh.faces()) face_line("f", 1, f);
      break;
    case Format::ply:
      out += "ply\nformat ascii 1.0\nelement vertex " + std::to_string(nv) +
             "\nproperty double x\nproperty double y\nproperty double z\nelement face " + std::to_string(nf) +
             "\nproperty list uchar int vertex_indices\nend_header\n";
      vertex_lines("");
      for (auto f : mesh.faces()) face_line("3", 0, f);
      break;
    case Format::stl:
      out += "solid msdm\n";
      for (auto f : mesh.faces()) {
        const auto c = corners_of(mesh, f);
        const Mesh::Point a = mesh.point(Mesh::VertexHandle(c[0]));
        const Mesh::Point b = mesh.point(Mesh::VertexHandle(c[1]));
        const Mesh::Point d = mesh.point(Mesh::VertexHandle(c[2]));
        Mesh::Point n = OpenMesh::cross(b - a, d - a);
        const double len = n.norm();
        n = len > 0.0 && std::isfinite(len) ? Mesh::Point(n / len) : Mesh::Point(0.0, 0.0, 0.0);
        out += "  facet normal ";
        append_point(out, n);
        out += "\n    outer loop\n";
        for (const auto& p : {a, b, d}) {
          out += "      vertex ";
          append_point(out, p);
          out += '\n';
        }
        out += "    endloop\n  endfacet\n";
        file.flush_if_large();
      }
      out += "endsolid msdm\n";
      break;
  }
  file.commit();
}

std::array<unsigned char, 3> heat_color(double value, double lo, double hi) {
  double t = 0.0;
  if (hi > lo)
    t = (value - lo) / (hi - lo);
  else
    t = value > lo ? 1.0 : 0.0;  // empty range: below or at lo is blue, above is red
  if (std::isnan(t)) t = 0.0;    // NaN value or bounds show as the low end
  t = std::clamp(t, 0.0, 1.0);
  auto level = [](double s) { return static_cast<unsigned char>(std::lround(255.0 * std::clamp(s, 0.0, 1.0))); };
  if (t < 0.25) return {0, level(t / 0.25), 255};
  if (t < 0.5) return {0, 255, level(1.0 - (t - 0.25) / 0.25)};
  if (t < 0.75) return {level((t - 0.5) / 0.25), 255, 0};
  return {255, level(1.0 - (t - 0.75) / 0.25), 0};
}

void save_quality_ply(const std::string& path, const Mesh& mesh, const std::vector<double>& values, double lo,
                      double hi) {
  if (values.size() != mesh.n_vertices())
    fail(path,
         "got " + std::to_string(values.size()) + " values for " + std::to_string(mesh.n_vertices()) + " vertices");
  std::size_t nv = 0;
  const std::vector<int> index = output_indices(mesh, nv);
  const std::size_t nf = live_faces(mesh);

  AtomicFile file(path);
  std::string& out = file.buffer;
  out += "ply\nformat binary_little_endian 1.0\ncomment per-vertex values: colour over [" + format_double(lo) + ", " +
         format_double(hi) + "] blue-cyan-green-yellow-red, value in 'quality'\nelement vertex " + std::to_string(nv) +
         "\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty uchar green\n"
         "property uchar blue\nproperty double quality\nelement face " +
         std::to_string(nf) + "\nproperty list uchar int vertex_indices\nend_header\n";
  for (auto v : mesh.vertices()) {
    const Mesh::Point& p = mesh.point(v);
    for (int k = 0; k < 3; ++k) put_le_double(out, p[k]);
    const double value = values[v.idx()];
    for (unsigned char c : heat_color(value, lo, hi)) out += static_cast<char>(c);
    put_le_double(out, value);
    file.flush_if_large();
  }
  for (auto f : mesh.faces()) {
    out += static_cast<char>(3);
    for (int c : corners_of(mesh, f)) put_le(out, static_cast<std::uint32_t>(index[c]), 4);
    file.flush_if_large();
  }
  file.commit();
}

void save_values(const std::string& path, const std::vector<double>& values) {
  AtomicFile file(path);
  for (double v : values) {
    append_double(file.buffer, v);
    file.buffer += '\n';
    file.flush_if_large();
  }
  file.commit();
}

void check_output(const std::string& path, bool mesh) {
  if (mesh) known_format(path);
  std::error_code ec;
  if (fs::is_directory(path, ec)) fail(path, "is a folder, not a file name");
  fs::path folder = fs::path(path).parent_path();
  if (folder.empty()) folder = ".";
  if (!fs::is_directory(folder, ec)) fail(path, "cannot be written: the folder " + folder.string() + " does not exist");
  if (::access(folder.c_str(), W_OK) != 0)
    fail(path, "cannot be written: the folder " + folder.string() + " is not writable (" + std::strerror(errno) + ")");
}

bool same_file(const std::string& output, const std::string& input) {
  std::error_code ec;
  if (fs::exists(output, ec) && fs::exists(input, ec)) return fs::equivalent(output, input, ec) && !ec;
  std::error_code e1, e2;
  const fs::path a = fs::absolute(output, e1), b = fs::absolute(input, e2);
  if (e1 || e2) return fs::path(output).lexically_normal() == fs::path(input).lexically_normal();
  // Canonical where the folders can be searched (absolute first: a relative
  // path whose first element does not exist would stay relative, "x.ply"
  // against "./x.ply"), else the normalised spellings.
  const fs::path ca = fs::weakly_canonical(a, e1), cb = fs::weakly_canonical(b, e2);
  if (!e1 && !e2) return ca == cb;
  return a.lexically_normal() == b.lexically_normal();
}

void ensure_not_input(const std::string& output, const std::vector<std::string>& inputs) {
  for (const auto& input : inputs)
    if (same_file(output, input))
      throw Error(one_line(output) + ": refusing to write over the input file " + one_line(input));
}

}  // namespace msdm
