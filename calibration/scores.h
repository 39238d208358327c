// Opinion-score files: CSV with a header, one (reference, test) pair per row,
// its mean opinion score, optionally a group and per-subject raw scores from
// which the MOS is computed as in the seed (Lavoue et al. 2006, section
// 3.1.3, eq. 16).
#pragma once

#include <string>
#include <vector>

namespace msdm {

/// Header names of the columns. Other databases' names are mapped with
/// parse_column_map ("reference=NAME,test=NAME,mos=NAME,group=NAME,subject=PREFIX").
struct ColumnMap {
  std::string reference = "reference";
  std::string test = "test";
  std::string mos = "mos";
  std::string group = "group";
  std::string subject_prefix = "subject_";  ///< every column whose name starts with it is one subject
};

/// Parses "key=NAME,key=NAME" (keys reference, test, mos, group, subject)
/// over the defaults. Throws msdm::Error naming the bad item.
ColumnMap parse_column_map(const std::string& text);

struct ScoreRow {
  int line = 0;                   ///< 1-based line of the file
  std::string reference, test;    ///< as written in the file
  std::string reference_path, test_path;  ///< resolved against the CSV's folder
  std::string group;              ///< the group column, or the reference as written when absent/empty
  double mos = 0.0;               ///< the mos column, or eq. 16 over the subjects when that cell is empty
  bool mos_from_subjects = false;
  std::vector<double> subjects;   ///< raw scores, NaN where a subject did not rate the pair
};

struct ScoreFile {
  std::string path;
  std::vector<std::string> subject_names;
  std::vector<ScoreRow> rows;
};

/// Reads a score file. Delimiter: comma, semicolon or tab, whichever the
/// header uses most; fields may be double-quoted; a UTF-8 BOM, CR line ends,
/// blank lines and lines starting with '#' are accepted. Required columns
/// (after mapping): reference, test, and mos unless subject columns are
/// present. Throws msdm::Error "PATH:LINE: what is wrong" for a bad row
/// (field count, empty path, non-numeric or non-finite score, empty mos with
/// no subject score), and "PATH: ..." for a bad header or an empty file.
ScoreFile read_scores(const std::string& path, const ColumnMap& columns = {});

/// The 1-based line of the first row of a score file that holds an opinion
/// score (a non-empty cell in its mos or subject_* columns, default names),
/// or 0 when no row does (a manifest of `msdm distort` before the study).
/// Throws msdm::Error when the file cannot be read or parsed.
int first_scored_line(const std::string& path);

/// Seed eq. 16: each subject's scores are normalised by that subject's mean
/// and standard deviation (z-scores over the pairs the subject rated), then
/// averaged over the subjects who rated the pair. The averages are put back
/// on the rating scale with the mean mu and standard deviation sigma of all
/// raw scores: MOS_i = mu + sigma * mean_j (r_ij - mu_j) / sigma_j (an affine
/// map, so correlations are unchanged and --scale keeps its meaning).
/// `scores[i][j]` is pair i, subject j, NaN when missing. Population standard
/// deviations. A pair nobody rated gets NaN. Throws msdm::Error naming the
/// subject (from `names`) whose scores are all equal, or when there is no
/// score at all.
std::vector<double> normalise_subjects(const std::vector<std::vector<double>>& scores,
                                       const std::vector<std::string>& names = {});

}  // namespace msdm
