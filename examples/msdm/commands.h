// Subcommands of the msdm tool. Each registers its options on the CLI11 app
// and runs when chosen; errors are thrown (msdm::Error for bad input,
// UsageError for inconsistent options) and turned into exit codes by main().
#pragma once

#include "control/mesh_score.h"
#include "metric/mesh.h"
#include "metric/mesh_io.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json_fwd.hpp>

#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>

namespace msdm::tool {

/// Options that parse but do not make sense together: exit code 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Registers `compare` and returns the function that runs it.
std::function<int()> add_compare(CLI::App& app);

/// Registers `simplify` (perceptually bounded decimation, issue 3).
std::function<int()> add_simplify(CLI::App& app);

/// Registers `distort` (the seed's corpus generator, issue 4).
std::function<int()> add_distort(CLI::App& app);

/// Registers `calibrate` (fits to opinion scores, issue 4).
std::function<int()> add_calibrate(CLI::App& app);

/// Registers `quantize` and returns the function that runs it.
std::function<int()> add_quantize(CLI::App& app);

/// Registers `watermark` (embed, detect, attack) and returns the function that runs it.
std::function<int()> add_watermark(CLI::App& app);

/// Reads a whole string as a finite number (no trailing characters; "nan"
/// and "inf" are refused). False when it is not one.
bool parse_finite(const std::string& text, double* value);

/// CLI11 checks with plain messages, for every floating-point option and the
/// unsigned ones: a finite number (CLI11 itself reads "nan" and "inf", NAN
/// is the budgets' "not given", and "-1" wraps around in an unsigned
/// option), one that is also > 0, and one that is >= 0 (CLI11's
/// PositiveNumber and NonNegativeNumber print the whole range of a double in
/// their messages).
const CLI::Validator& finite_number();
const CLI::Validator& positive_number();
const CLI::Validator& non_negative_number();

/// `text` as one line: line breaks and other control characters (from a
/// file name, or a CSV field that holds a line break) written as escapes
/// (\n, \r, \t, \xHH), so that an error or a note is always one line.
std::string one_line(const std::string& text);
/// Prints a note about the input on stderr ("msdm: note: ...", one line).
void note(const std::string& text);

/// A command's JSON object as one line of text. Bytes of a path that are not
/// UTF-8 (Linux allows any) are written as U+FFFD: JSON strings hold Unicode
/// only, and failing there would fail the command after its work was done.
std::string json_text(const nlohmann::ordered_json& j);

/// Loads a mesh and prints, as notes, what loading had to do (triangulated
/// polygons, split non-manifold vertices, ...); `report`, if given, receives
/// the counts.
Mesh load_input(const std::string& path, LoadReport* report = nullptr);

/// Adds --weld (LoadOptions::weld for every load_input of the command);
/// `drop_copies` sets LoadOptions::drop_welded when the command runs (one
/// whose output is a new mesh: simplify), and says so in the help.
void add_weld(CLI::App& command, bool drop_copies = false);
/// The options load_input uses (what the command's flags set).
const LoadOptions& load_options();

/// Before any work, for commands whose output keeps every vertex of the
/// input in its order (quantize, watermark embed): when `output` is an STL
/// file, throws msdm::Error if the input's vertices could not be written as
/// they are (StlReadBack::losses), and notes that the file will number them
/// otherwise when it does (MSDM then no longer pairs them with the input's).
void check_stl_output(const std::string& output, const Mesh& input);

/// Sets the thread count of the whole run (<= 0: all cores).
void set_threads(int threads);

/// Registers --threads (0..1024, default all cores) and --json (one JSON object).
void add_threads_json(CLI::App& command, int& threads, bool& json);

/// A perceptual budget as the loops (quantize, watermark embed) take it:
/// --max-msdm, --max-msdm2 or --max-mos (NAN: not given), the --calibration
/// file of --max-mos, and --metric (empty: not given) for --max-mos and for
/// the loop's fixed mode (--bits, --strength: no search).
struct BudgetCli {
  double max_msdm = NAN, max_msdm2 = NAN, max_mos = NAN;
  std::string calibration, metric;
};

/// Registers --max-msdm, --max-msdm2 and --max-mos.
void add_budget_limits(CLI::App& command, BudgetCli& budget);

/// Registers --calibration and --metric; `fixed` names the loop's fixed-mode
/// option ("--bits") in the help of --metric, whose default is `fallback`.
void add_budget_metric(CLI::App& command, BudgetCli& budget, const std::string& fixed,
                       ScoreMetric fallback = ScoreMetric::msdm);

/// Checks the budget options of `command` ("quantize"): exactly one of the
/// three budgets and the fixed-mode option `fixed` (given: `fixed_given`),
/// --calibration only with --max-mos, --metric not with --max-msdm/--max-msdm2,
/// metric budgets positive. Throws UsageError.
void check_budget(const BudgetCli& budget, bool fixed_given, const std::string& command, const std::string& fixed);

/// The budget the options name: the metric and its largest value; --max-mos
/// through budget_from_mos (the seed's curve, seed eq. 17, or the calibration
/// file). Without a budget (fixed mode): the --metric metric (default
/// `fallback`), value 0. Throws UsageError (--max-mos with msdm2 and no
/// calibration file, --metric other than the file's), msdm::Error (from
/// budget_from_mos).
ScoreBudget resolve_budget(const BudgetCli& budget, ScoreMetric fallback = ScoreMetric::msdm);

/// Adds to a loop's JSON "max_mos" (when --max-mos was given) and, for MSDM
/// without a calibration file, "mos": the predicted opinion score of `value`
/// (seed eq. 17).
void add_mos_json(nlohmann::ordered_json& j, const BudgetCli& budget, ScoreMetric metric, double value);

}  // namespace msdm::tool
