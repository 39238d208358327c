#include "calibration/scores.h"

#include "calibration/atomic_write.h"
#include "metric/mesh.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>

namespace msdm {

namespace fs = std::filesystem;

namespace {

std::string trim(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

/// Splits one CSV line; false when a quoted field is not closed.
bool split_line(const std::string& line, char delim, std::vector<std::string>& out) {
  out.clear();
  std::string field;
  bool quoted = false, was_quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        field += c;
      }
    } else if (c == '"' && trim(field).empty()) {
      quoted = was_quoted = true;
      field.clear();
    } else if (c == delim) {
      out.push_back(was_quoted ? field : trim(field));
      field.clear();
      was_quoted = false;
    } else {
      field += c;
    }
  }
  if (quoted) return false;
  out.push_back(was_quoted ? field : trim(field));
  return true;
}

/// Parses a whole field as a finite double.
bool parse_number(const std::string& text, double& out) {
  if (text.empty()) return false;
  const char* b = text.data();
  const char* e = b + text.size();
  if (*b == '+') ++b;
  const auto r = std::from_chars(b, e, out);
  return r.ec == std::errc() && r.ptr == e && std::isfinite(out);
}

}  // namespace

ColumnMap parse_column_map(const std::string& text) {
  ColumnMap m;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item = trim(item);
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size())
      throw Error("--columns: '" + item + "' is not KEY=NAME");
    const std::string key = trim(item.substr(0, eq)), name = trim(item.substr(eq + 1));
    if (key == "reference") m.reference = name;
    else if (key == "test") m.test = name;
    else if (key == "mos") m.mos = name;
    else if (key == "group") m.group = name;
    else if (key == "subject") m.subject_prefix = name;
    else throw Error("--columns: unknown key '" + key + "' (reference, test, mos, group, subject)");
  }
  return m;
}

std::vector<double> normalise_subjects(const std::vector<std::vector<double>>& scores,
                                       const std::vector<std::string>& names) {
  const std::size_t n = scores.size();
  const std::size_t k = n ? scores[0].size() : 0;
  auto name = [&](std::size_t j) { return j < names.size() ? names[j] : "subject " + std::to_string(j + 1); };
  std::vector<double> mean(k, 0.0), sd(k, 0.0);
  double all_sum = 0, all_sum2 = 0;
  std::size_t all_n = 0;
  for (std::size_t j = 0; j < k; ++j) {
    double s = 0, s2 = 0;
    std::size_t c = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double r = scores[i][j];
      if (std::isnan(r)) continue;
      s += r;
      s2 += r * r;
      ++c;
    }
    all_sum += s;
    all_sum2 += s2;
    all_n += c;
    if (c == 0) continue;  // a subject who rated nothing contributes nothing
    mean[j] = s / c;
    const double var = std::max(0.0, s2 / c - mean[j] * mean[j]);
    sd[j] = std::sqrt(var);
    if (!(sd[j] > 1e-12 * std::max(1.0, std::fabs(mean[j]))))
      throw Error(name(j) + " gives the same score to every pair it rated: it cannot be normalised (eq. 16)");
  }
  if (all_n == 0) throw Error("no subject score at all");
  const double mu = all_sum / all_n;
  const double sigma = std::sqrt(std::max(0.0, all_sum2 / all_n - mu * mu));
  std::vector<double> mos(n);
  for (std::size_t i = 0; i < n; ++i) {
    double z = 0;
    std::size_t c = 0;
    for (std::size_t j = 0; j < k; ++j) {
      const double r = scores[i][j];
      if (std::isnan(r)) continue;
      z += (r - mean[j]) / sd[j];  // eq. 16: the subject's score normalised by its mean and deviation
      ++c;
    }
    mos[i] = c == 0 ? std::numeric_limits<double>::quiet_NaN() : mu + sigma * (z / c);  // average over subjects, back on the rating scale
  }
  return mos;
}

namespace {

/// Splits the record that starts at lines[li]: a quoted field may hold line
/// breaks (RFC 4180), so the record goes on over the next lines while a quote
/// is open; li ends at its last line. Throws "unclosed quote" with the
/// record's first line when the file ends first.
void split_record(const std::string& path, const std::vector<std::string>& lines, std::size_t& li, char delim,
                  std::vector<std::string>& out) {
  const std::size_t first = li;
  if (split_line(lines[li], delim, out)) return;
  std::string record = lines[li];
  do {
    if (li + 1 == lines.size()) throw Error(path + ":" + std::to_string(first + 1) + ": unclosed quote");
    record += '\n';
    record += lines[++li];
  } while (!split_line(record, delim, out));
}

/// A CSV file split into fields: the header and the data rows with their
/// 1-based line numbers (of a row's first line). Blank lines and lines
/// starting with '#' are skipped (outside quoted fields);
/// a UTF-8 byte order mark is dropped; the delimiter is the commonest of ',',
/// ';' and tab in the header. Throws msdm::Error naming the file and line.
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::pair<int, std::vector<std::string>>> rows;
};

CsvTable read_table(const std::string& path) {
  const std::string text = read_text(path);
  std::vector<std::string> lines;
  {
    std::string line;
    std::stringstream ss(text);
    // Classic Mac line ends (a lone '\r', as Excel's "CSV (Macintosh)" writes
    // them) where the text has no '\n': the whole file was one header line.
    const char end = text.find('\n') == std::string::npos && text.find('\r') != std::string::npos ? '\r' : '\n';
    while (std::getline(ss, line, end)) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      lines.push_back(line);
    }
  }
  if (!lines.empty() && lines[0].rfind("\xEF\xBB\xBF", 0) == 0) lines[0].erase(0, 3);
  std::size_t h = 0;
  while (h < lines.size() && (trim(lines[h]).empty() || trim(lines[h])[0] == '#')) ++h;
  if (h == lines.size()) throw Error(path + ": empty score file (no header line)");
  const std::string& header_line = lines[h];
  char delim = ',';
  std::size_t best = std::count(header_line.begin(), header_line.end(), ',');
  for (char d : {';', '\t'}) {
    const std::size_t c = std::count(header_line.begin(), header_line.end(), d);
    if (c > best) best = c, delim = d;
  }
  CsvTable table;
  split_record(path, lines, h, delim, table.header);
  std::vector<std::string> f;
  for (std::size_t li = h + 1; li < lines.size(); ++li) {
    const std::string t = trim(lines[li]);
    if (t.empty() || t[0] == '#') continue;
    const std::string where = path + ":" + std::to_string(li + 1) + ": ";
    const std::size_t first = li;
    split_record(path, lines, li, delim, f);
    if (f.size() != table.header.size())
      throw Error(where + std::to_string(f.size()) + " fields, the header has " + std::to_string(table.header.size()));
    table.rows.emplace_back(static_cast<int>(first + 1), f);
  }
  return table;
}

/// Index of the column named `name` (case-insensitive), or -1.
int column_of(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (lower(header[i]) == lower(name)) return static_cast<int>(i);
  return -1;
}

/// The columns whose names start with `prefix` (case-insensitive).
std::vector<int> columns_with_prefix(const std::vector<std::string>& header, const std::string& prefix) {
  std::vector<int> out;
  const std::string p = lower(prefix);
  for (std::size_t i = 0; i < header.size(); ++i)
    if (!p.empty() && lower(header[i]).rfind(p, 0) == 0) out.push_back(static_cast<int>(i));
  return out;
}

}  // namespace

int first_scored_line(const std::string& path) {
  const CsvTable table = read_table(path);
  const ColumnMap columns;
  std::vector<int> cells = columns_with_prefix(table.header, columns.subject_prefix);
  if (const int c = column_of(table.header, columns.mos); c >= 0) cells.push_back(c);
  for (const auto& [line, f] : table.rows)
    for (int c : cells)
      if (!f[c].empty()) return line;
  return 0;
}

ScoreFile read_scores(const std::string& path, const ColumnMap& columns) {
  ScoreFile file;
  file.path = path;
  const CsvTable table = read_table(path);
  const std::vector<std::string>& header = table.header;
  const fs::path folder = fs::path(path).parent_path();
  auto resolve = [&](const std::string& p) {
    const fs::path q(p);
    return q.is_absolute() || folder.empty() ? q.string() : (folder / q).string();
  };
  std::string all;  // the header's names, the first 12
  for (std::size_t i = 0; i < header.size() && i < 12; ++i) all += (all.empty() ? "" : ", ") + header[i];
  if (header.size() > 12) all += ", and " + std::to_string(header.size() - 12) + " more";
  const std::vector<int> subject_cols = columns_with_prefix(header, columns.subject_prefix);
  for (int c : subject_cols) file.subject_names.push_back(header[c]);
  const int c_ref = column_of(header, columns.reference), c_test = column_of(header, columns.test),
            c_mos = column_of(header, columns.mos), c_group = column_of(header, columns.group);
  auto missing = [&](const char* key, const std::string& name) {
    return Error(path + ": header has no column '" + name + "' (columns: " + all + "); map yours with --columns " +
                 key + "=NAME");
  };
  if (c_ref < 0) throw missing("reference", columns.reference);
  if (c_test < 0) throw missing("test", columns.test);
  if (c_mos < 0 && subject_cols.empty()) throw missing("mos", columns.mos);

  std::vector<std::vector<double>> subject_scores;
  bool need_eq16 = false;
  for (const auto& [line, f] : table.rows) {
    const std::string where = path + ":" + std::to_string(line) + ": ";
    ScoreRow r;
    r.line = line;
    r.reference = f[c_ref];
    r.test = f[c_test];
    if (r.reference.empty()) throw Error(where + "empty " + columns.reference);
    if (r.test.empty()) throw Error(where + "empty " + columns.test);
    r.reference_path = resolve(r.reference);
    r.test_path = resolve(r.test);
    r.group = c_group >= 0 && !f[c_group].empty() ? f[c_group] : r.reference;
    r.subjects.assign(subject_cols.size(), std::numeric_limits<double>::quiet_NaN());
    bool any_subject = false;
    for (std::size_t j = 0; j < subject_cols.size(); ++j) {
      const std::string& cell = f[subject_cols[j]];
      if (cell.empty() || lower(cell) == "na" || lower(cell) == "nan") continue;
      if (!parse_number(cell, r.subjects[j]))
        throw Error(where + file.subject_names[j] + " '" + cell + "' is not a finite number");
      any_subject = true;
    }
    const std::string mos_cell = c_mos >= 0 ? f[c_mos] : std::string();
    if (!mos_cell.empty()) {
      if (!parse_number(mos_cell, r.mos)) throw Error(where + columns.mos + " '" + mos_cell + "' is not a finite number");
    } else if (any_subject) {
      r.mos_from_subjects = need_eq16 = true;
    } else {
      throw Error(where + "empty " + columns.mos +
                  (subject_cols.empty() ? " (fill in the opinion scores)" : " and no subject score"));
    }
    subject_scores.push_back(r.subjects);
    file.rows.push_back(std::move(r));
  }
  if (file.rows.empty()) throw Error(path + ": no score row after the header");
  if (need_eq16) {
    std::vector<double> mos;
    try {
      mos = normalise_subjects(subject_scores, file.subject_names);
    } catch (const Error& e) {
      throw Error(path + ": " + e.what());
    }
    for (std::size_t i = 0; i < file.rows.size(); ++i)
      if (file.rows[i].mos_from_subjects) file.rows[i].mos = mos[i];
  }
  return file;
}

}  // namespace msdm
