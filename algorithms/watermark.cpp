#include "algorithms/watermark.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace msdm {

std::uint64_t SplitMix64::next() {
  std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::uint64_t SplitMix64::below(std::uint64_t n) {
  // Reject the top partial block so that every residue is equally likely.
  const std::uint64_t limit = std::numeric_limits<std::uint64_t>::max() -
                              std::numeric_limits<std::uint64_t>::max() % n;
  std::uint64_t x;
  do x = next();
  while (x >= limit);
  return x % n;
}

double SplitMix64::uniform() { return double(next() >> 11) * 0x1.0p-53; }

std::uint64_t key_seed(const std::string& key) {
  std::uint64_t h = 0xcbf29ce484222325ull;  // FNV-1a 64
  for (unsigned char c : key) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

BitMapping bit_mapping(const std::string& key, std::size_t bits) {
  BitMapping m;
  m.bin_of_bit.resize(bits);
  m.scramble.resize(bits);
  for (std::size_t i = 0; i < bits; ++i) m.bin_of_bit[i] = int(i);
  SplitMix64 rng(key_seed(key));
  // Fisher-Yates: the permutation depends only on the key and N.
  for (std::size_t i = bits; i > 1; --i) std::swap(m.bin_of_bit[i - 1], m.bin_of_bit[rng.below(i)]);
  for (std::size_t i = 0; i < bits; ++i) m.scramble[i] = char(rng.next() >> 63);
  return m;
}

std::vector<int> parse_payload(const std::string& text) {
  if (text.empty()) throw Error("watermark: the payload is empty (a string of 0 and 1 is expected)");
  std::vector<int> bits;
  bits.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '0' && text[i] != '1')
      throw Error("watermark: the payload must be a string of 0 and 1; character " + std::to_string(i + 1) +
                  " is '" + std::string(1, text[i]) + "'");
    bits.push_back(text[i] - '0');
  }
  return bits;
}

std::string payload_string(const std::vector<int>& bits) {
  std::string s;
  for (int b : bits) s += b ? '1' : '0';
  return s;
}

double NormBins::width() const { return count.empty() ? 0.0 : (rho_max - rho_min) / double(count.size()); }

NormBins norm_bins(const Mesh& mesh, std::size_t bins) {
  const std::size_t n = mesh.n_vertices();
  if (bins == 0) throw Error("watermark: the number of bits must be at least 1");
  if (n < min_vertices_per_bin * bins)
    throw Error("watermark: " + std::to_string(bins) + (bins == 1 ? " bit needs" : " bits need") + " at least " +
                std::to_string(min_vertices_per_bin * bins) + " vertices (" + std::to_string(min_vertices_per_bin) +
                " per bin); the mesh has " + std::to_string(n));
  NormBins b;
  // Centre of mass: the mean of the vertex positions.
  Mesh::Point c(0.0, 0.0, 0.0);
  for (auto v : mesh.vertices()) c += mesh.point(v);
  c /= double(n);
  b.centre = c;
  b.rho.resize(n);
  b.rho_min = std::numeric_limits<double>::infinity();
  b.rho_max = 0.0;
  for (auto v : mesh.vertices()) {
    const double r = (mesh.point(v) - c).norm();  // vertex norm, the radial spherical coordinate
    b.rho[v.idx()] = r;
    b.rho_min = std::min(b.rho_min, r);
    b.rho_max = std::max(b.rho_max, r);
  }
  if (!(b.rho_max - b.rho_min > 1e-12 * b.rho_max))
    throw Error("watermark: the vertex norms do not vary (all vertices at the same distance from the centre)");
  b.count.assign(bins, 0);
  b.mean.assign(bins, 0.0);
  b.bin.resize(n);
  b.x.resize(n);
  const double width = b.width();
  for (std::size_t i = 0; i < n; ++i) {
    // Bin partition: bins of equal width (rho_max - rho_min) / N.
    const double t = (b.rho[i] - b.rho_min) / width;
    const std::size_t k = std::min(bins - 1, std::size_t(std::max(0.0, std::floor(t))));
    b.bin[i] = int(k);
    // Normalisation to [0, 1] by the bin's bounds.
    b.x[i] = std::clamp(t - double(k), 0.0, 1.0);
    ++b.count[k];
    b.mean[k] += b.x[i];
  }
  for (std::size_t k = 0; k < bins; ++k) b.mean[k] = b.count[k] ? b.mean[k] / double(b.count[k]) : 0.5;
  return b;
}

namespace {

double mean_power(const std::vector<double>& x, double k) {
  double s = 0.0;
  for (double v : x) s += std::pow(v, k);
  return s / double(x.size());
}

/// The exponent nearest to 1 whose mapping x -> x^k (the paper's histogram
/// mapping function) brings the mean of x to at least `target` (up = true)
/// or at most `target`. mean(x^k) decreases as k grows, so k is bisected on
/// log k; returns 1 when the mean already meets the target, NaN when even
/// k = 1e-6 (or 1e6) does not reach it.
double exponent_for(const std::vector<double>& x, double target, bool up) {
  auto meets = [&](double m) { return up ? m >= target : m <= target; };
  if (meets(mean_power(x, 1.0))) return 1.0;
  const double far = up ? std::log(1e-6) : std::log(1e6);
  if (!meets(mean_power(x, std::exp(far)))) return std::numeric_limits<double>::quiet_NaN();
  double ok = far, bad = 0.0;  // log k: `ok` meets the target, `bad` does not
  for (int it = 0; it < 64; ++it) {
    const double mid = 0.5 * (ok + bad);
    (meets(mean_power(x, std::exp(mid))) ? ok : bad) = mid;
  }
  return std::exp(ok);
}

}  // namespace

EmbedReport embed_watermark(Mesh& mesh, const std::string& key, const std::vector<int>& payload, double alpha,
                            int max_passes) {
  if (payload.empty()) throw Error("watermark: the payload is empty");
  for (int b : payload)
    if (b != 0 && b != 1) throw Error("watermark: payload bits must be 0 or 1");
  if (!(alpha > 0.0 && alpha < 0.5)) throw Error("watermark: the strength must be in (0, 0.5), got " + std::to_string(alpha));
  const std::size_t bits = payload.size();
  const BitMapping map = bit_mapping(key, bits);
  // Per bin, the symbol it carries: 1 -> mean >= 1/2 + alpha, 0 -> mean <= 1/2 - alpha.
  std::vector<int> symbol(bits);
  for (std::size_t i = 0; i < bits; ++i) symbol[map.bin_of_bit[i]] = payload[i] ^ map.scramble[i];

  EmbedReport report;
  std::vector<double> k_total(bits, 1.0);
  const double tolerance = 1e-9;
  std::vector<std::vector<int>> members(bits);
  std::vector<std::vector<double>> xs(bits);
  for (report.passes = 0;; ++report.passes) {
    const NormBins b = norm_bins(mesh, bits);
    if (report.passes == 0)
      for (std::size_t k = 0; k < bits; ++k)
        if (b.count[k] < min_vertices_per_bin)
          throw Error("watermark: bin " + std::to_string(k + 1) + " of " + std::to_string(bits) + " holds " +
                      std::to_string(b.count[k]) + " vertices (at least " + std::to_string(min_vertices_per_bin) +
                      " needed): use fewer bits");
    bool all_met = true;
    for (std::size_t k = 0; k < bits; ++k) {
      const double target = symbol[k] ? 0.5 + alpha : 0.5 - alpha;  // method I: mean shifted by +/- alpha
      if (symbol[k] ? b.mean[k] < target - tolerance : b.mean[k] > target + tolerance) all_met = false;
    }
    if (all_met || report.passes == max_passes) {
      report.converged = all_met;
      break;
    }
    for (std::size_t k = 0; k < bits; ++k) {
      members[k].clear();
      xs[k].clear();
    }
    for (std::size_t i = 0; i < b.bin.size(); ++i) {
      members[b.bin[i]].push_back(int(i));
      xs[b.bin[i]].push_back(b.x[i]);
    }
    const double width = b.width();
    bool stuck = false;
#pragma omp parallel for schedule(dynamic, 1) reduction(|| : stuck)
    for (long kk = 0; kk < long(bits); ++kk) {
      const std::size_t k = std::size_t(kk);
      if (xs[k].empty()) continue;
      const double target = symbol[k] ? 0.5 + alpha : 0.5 - alpha;
      const double e = exponent_for(xs[k], target, symbol[k] == 1);
      if (std::isnan(e)) {
        stuck = true;
        continue;
      }
      if (e == 1.0) continue;
      k_total[k] *= e;
      const double lower = b.rho_min + double(k) * width;
      for (std::size_t j = 0; j < members[k].size(); ++j) {
        const int i = members[k][j];
        const double rho = b.rho[i];
        if (rho <= 0.0) continue;
        // Histogram mapping x -> x^k, then back to the bin's range of norms.
        const double new_rho = lower + std::pow(xs[k][j], e) * width;
        auto v = mesh.vertex_handle(unsigned(i));
        // Same direction from the centre, new norm (spherical -> Cartesian).
        mesh.set_point(v, b.centre + (mesh.point(v) - b.centre) * (new_rho / rho));
      }
    }
    if (stuck)
      throw StrengthUnreachable("watermark: a bin cannot reach the strength " + std::to_string(alpha) +
                  " (too many of its norms at its bounds): use a lower strength or fewer bits");
  }
  const Detection d = detect_watermark(mesh, key, bits);
  report.margins = d.margins;
  report.k.resize(bits);
  for (std::size_t i = 0; i < bits; ++i) report.k[i] = k_total[map.bin_of_bit[i]];
  return report;
}

Detection detect_watermark(const Mesh& mesh, const std::string& key, std::size_t bits) {
  const NormBins b = norm_bins(mesh, bits);
  const BitMapping map = bit_mapping(key, bits);
  Detection d;
  d.payload.resize(bits);
  d.margins.resize(bits);
  for (std::size_t i = 0; i < bits; ++i) {
    const std::size_t k = std::size_t(map.bin_of_bit[i]);
    // The detector: the bin's mean against 1/2 (empty bins read 1/2, margin 0).
    const double m = b.mean[k] - 0.5;
    d.margins[i] = map.scramble[i] ? -m : m;
    d.payload[i] = d.margins[i] > 0.0 ? 1 : 0;
  }
  return d;
}

double bit_error_rate(const std::vector<int>& a, const std::vector<int>& b) {
  if (a.size() != b.size()) throw Error("bit error rate: payloads of different lengths");
  if (a.empty()) return 0.0;
  std::size_t wrong = 0;
  for (std::size_t i = 0; i < a.size(); ++i) wrong += a[i] != b[i];
  return double(wrong) / double(a.size());
}

}  // namespace msdm
