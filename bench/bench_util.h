// Helpers shared by the benchmarks that run the msdm tool (bench_compare,
// bench_simplify): spawning a process and measuring it, reading numbers from
// its JSON line, timing statistics, formatting, and the closing "reproduce:"
// and "problems:" lines that bench/run_*.sh read. Benchmark code only: never
// linked into the library.
#pragma once

#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace bench {

/// True when `path` names a regular file.
bool file_exists(const std::string& path);

/// `path` made absolute against the working directory (unchanged when it
/// already is, is empty, or the working directory cannot be read).
std::string absolute(const std::string& path);

/// The file name of `path` without folder and extension: "a/b/cow.off" -> "cow".
std::string stem_of(const std::string& path);

/// The benchmark cache: $MSDM_BENCH_CACHE when set and not empty, else `fallback`.
std::string default_cache(const std::string& fallback);

/// The mesh a quantization benchmark names: "cow", "bimba" and "armadillo" in
/// DATA/mepp2 (the shared data), "dragon-resN" (or "dragon-vrip") in the
/// cache's dragon ladder, anything else a path.
std::string named_mesh(const std::string& name, const std::string& data, const std::string& cache);

/// Takes the next command-line argument as the value of the current option.
using ArgValue = std::function<std::string()>;

/// Walks the arguments argv[1..argc-1]: calls handle(arg, value) for each,
/// where value() takes the next argument as the option's value (usage(arg +
/// " needs a value") when there is none). A std::logic_error out of handle
/// (std::stoi, std::stod, ...) becomes usage("bad value for " + arg).
/// `usage` must not return (it exits with status 2).
void for_each_arg(int argc, char** argv, const std::function<void(const std::string& arg, const ArgValue& value)>& handle,
                  const std::function<void(const std::string& why)>& usage);

/// Seconds since t0 (steady clock).
double since(std::chrono::steady_clock::time_point t0);

/// Smallest value (0 for none).
double best_of(const std::vector<double>& v);

/// Median (mean of the two middle values for an even count; 0 for none).
double median_of(std::vector<double> v);

/// `v` with `digits` digits after the point.
std::string fixed(double v, int digits);

/// `n` with thousands separators: 1234567 -> "1,234,567".
std::string thousands(std::size_t n);

/// `s` quoted for a POSIX shell (unchanged when it needs no quotes).
std::string shell_quote(const std::string& s);

/// The first line of `s` (without its newline).
std::string first_line(const std::string& s);

/// What became of one child process.
struct ProcessResult {
  bool spawned = false;     // false: pipe/posix_spawn failed (see why)
  std::string why;          // when not spawned
  int exit_code = -1;       // -1: did not exit normally (signal, killed, not spawned)
  int signal = 0;           // the signal that ended it, 0 if none
  bool timed_out = false;   // killed (SIGKILL) at the timeout
  std::string stdout_text;  // all it wrote on stdout
  std::string stderr_text;  // what it wrote on stderr (read back from the stderr file)
  double wall_seconds = 0;  // the whole process, from spawn to exit
  double cpu_seconds = 0;   // user + system CPU of the child
  long max_rss_kib = 0;     // ru_maxrss of the child (KiB on Linux)
};

/// Runs argv (posix_spawn; argv[0] is a path), stdout captured, stderr into
/// the file `stderr_path`, and collects its resource use with wait4. With
/// `timeout_seconds` > 0 the child is killed (SIGKILL) once it runs longer.
ProcessResult run_process(const std::vector<std::string>& argv, const std::string& stderr_path,
                          double timeout_seconds = 0.0);

/// The number under the first `"key":` of a JSON text (the tool's one-line
/// output); nullopt when the key is absent or not followed by a number.
std::optional<double> json_number(const std::string& text, const std::string& key);

/// Prints the closing lines every benchmark prints: "reproduce: " and the
/// command line (with $MSDM_BENCH_CACHE when set), then, when `problems` is
/// not empty, "problems:" and one "- " line each. Returns the exit code:
/// 0 without problems, 1 with.
int finish(int argc, char** argv, const std::vector<std::string>& problems);

}  // namespace bench
