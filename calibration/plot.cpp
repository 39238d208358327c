#include "calibration/plot.h"

#include "calibration/atomic_write.h"
#include "calibration/statistics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace msdm {

namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

std::string label(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

/// A "nice" tick step (1, 2 or 5 times a power of ten) giving about 5 ticks over [0, hi].
double tick_step(double hi) {
  const double raw = hi / 5.0;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

std::string marker(int shape, double x, double y, const std::string& colour) {
  const double r = 4.5;
  const std::string style = " fill=\"" + colour + "\" fill-opacity=\"0.8\" stroke=\"black\" stroke-width=\"0.6\"/>\n";
  switch (shape % 5) {
    case 0: return "<circle cx=\"" + num(x) + "\" cy=\"" + num(y) + "\" r=\"" + num(r) + "\"" + style;
    case 1: return "<rect x=\"" + num(x - r) + "\" y=\"" + num(y - r) + "\" width=\"" + num(2 * r) + "\" height=\"" + num(2 * r) + "\"" + style;
    case 2: return "<polygon points=\"" + num(x) + "," + num(y - r * 1.2) + " " + num(x + r * 1.1) + "," + num(y + r * 0.8) + " " + num(x - r * 1.1) + "," + num(y + r * 0.8) + "\"" + style;
    case 3: return "<polygon points=\"" + num(x) + "," + num(y - r * 1.3) + " " + num(x + r * 1.3) + "," + num(y) + " " + num(x) + "," + num(y + r * 1.3) + " " + num(x - r * 1.3) + "," + num(y) + "\"" + style;
    default: return "<polygon points=\"" + num(x) + "," + num(y + r * 1.2) + " " + num(x + r * 1.1) + "," + num(y - r * 0.8) + " " + num(x - r * 1.1) + "," + num(y - r * 0.8) + "\"" + style;
  }
}

}  // namespace

std::string plot_svg(const Calibration& c, const std::string& x_label) {
  const double W = 720, H = 500, left = 70, right = 190, top = 50, bottom = 60;
  const double pw = W - left - right, ph = H - top - bottom;
  double xmax = 0, ymax = c.scale;
  for (const auto& p : c.pairs) {
    xmax = std::max(xmax, p.metric);
    ymax = std::max(ymax, p.mos);
  }
  if (!(xmax > 0)) xmax = 1;
  const double xstep = tick_step(xmax * 1.05), ystep = tick_step(ymax);
  xmax = std::ceil(xmax * 1.05 / xstep) * xstep;
  ymax = std::ceil(ymax / ystep - 1e-9) * ystep;
  auto X = [&](double v) { return left + pw * v / xmax; };
  auto Y = [&](double v) { return top + ph * (1 - v / ymax); };

  std::string s;
  s += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  s += "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" + label(W) + "\" height=\"" + label(H) +
       "\" viewBox=\"0 0 " + label(W) + " " + label(H) + "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  s += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  char title[256];
  std::snprintf(title, sizeof title, "%s: score = %g (1 - \xCE\xA6(%.4g %s %.4g x))   Spearman %s  Pearson %s  RMSE %.3g",
                c.metric.c_str(), c.scale, c.a, c.b < 0 ? "-" : "+", std::fabs(c.b),
                format_correlation(c.statistics.spearman, 3).c_str(), format_correlation(c.statistics.pearson, 3).c_str(),
                c.statistics.rmse);
  s += "<text x=\"" + num(left) + "\" y=\"24\" font-size=\"13\">" + escape(title) + "</text>\n";
  if (c.has_weights) {
    char w[160];
    std::snprintf(w, sizeof w, "fitted weights alpha %.3f  beta %.3f  gamma %.3f", c.weights.alpha, c.weights.beta,
                  c.weights.gamma);
    s += "<text x=\"" + num(left) + "\" y=\"40\" font-size=\"11\" fill=\"#444\">" + escape(w) + "</text>\n";
  }
  // Grid, ticks and axes.
  for (double v = 0; v <= xmax + 1e-12 * xmax; v += xstep) {
    s += "<line x1=\"" + num(X(v)) + "\" y1=\"" + num(top) + "\" x2=\"" + num(X(v)) + "\" y2=\"" + num(top + ph) +
         "\" stroke=\"#e4e4e4\"/>\n";
    s += "<text x=\"" + num(X(v)) + "\" y=\"" + num(top + ph + 16) + "\" text-anchor=\"middle\">" + label(v) + "</text>\n";
  }
  for (double v = 0; v <= ymax + 1e-12 * ymax; v += ystep) {
    s += "<line x1=\"" + num(left) + "\" y1=\"" + num(Y(v)) + "\" x2=\"" + num(left + pw) + "\" y2=\"" + num(Y(v)) +
         "\" stroke=\"#e4e4e4\"/>\n";
    s += "<text x=\"" + num(left - 6) + "\" y=\"" + num(Y(v) + 4) + "\" text-anchor=\"end\">" + label(v) + "</text>\n";
  }
  s += "<rect x=\"" + num(left) + "\" y=\"" + num(top) + "\" width=\"" + num(pw) + "\" height=\"" + num(ph) +
       "\" fill=\"none\" stroke=\"black\"/>\n";
  s += "<text x=\"" + num(left + pw / 2) + "\" y=\"" + num(H - 18) + "\" text-anchor=\"middle\">" + escape(x_label) +
       "</text>\n";
  s += "<text transform=\"translate(18," + num(top + ph / 2) + ") rotate(-90)\" text-anchor=\"middle\">opinion score (MOS)</text>\n";
  // Fitted curve (eq. 17), clipped to the plot.
  std::string pts;
  for (int i = 0; i <= 300; ++i) {
    const double x = xmax * i / 300.0;
    const double y = std::clamp(c.predict(x), 0.0, ymax);
    pts += num(X(x)) + "," + num(Y(y)) + " ";
  }
  s += "<polyline points=\"" + pts + "\" fill=\"none\" stroke=\"#c0392b\" stroke-width=\"2\"/>\n";
  // Points, one marker and colour per group.
  static const char* palette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b",
                                  "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#d62728"};
  std::map<std::string, int> group_index;
  for (const auto& p : c.pairs) group_index.emplace(p.group, 0);
  int k = 0;
  for (auto& [name, idx] : group_index) idx = k++;
  for (const auto& p : c.pairs) {
    const int g = group_index[p.group];
    s += marker(g, X(p.metric), Y(std::clamp(p.mos, 0.0, ymax)), palette[g % 10]);
  }
  // Legend.
  double ly = top + 10;
  s += "<text x=\"" + num(left + pw + 16) + "\" y=\"" + num(ly) + "\" font-weight=\"bold\">groups</text>\n";
  for (const auto& [name, g] : group_index) {
    ly += 20;
    if (ly > top + ph - 30) {
      s += "<text x=\"" + num(left + pw + 30) + "\" y=\"" + num(ly) + "\">...</text>\n";
      break;
    }
    std::string shown = name.size() > 22 ? "..." + name.substr(name.size() - 19) : name;
    s += marker(g, left + pw + 22, ly - 4, palette[g % 10]);
    s += "<text x=\"" + num(left + pw + 34) + "\" y=\"" + num(ly) + "\">" + escape(shown) + "</text>\n";
  }
  ly = top + ph - 6;
  s += "<line x1=\"" + num(left + pw + 12) + "\" y1=\"" + num(ly - 4) + "\" x2=\"" + num(left + pw + 32) + "\" y2=\"" +
       num(ly - 4) + "\" stroke=\"#c0392b\" stroke-width=\"2\"/>\n";
  s += "<text x=\"" + num(left + pw + 36) + "\" y=\"" + num(ly) + "\">fitted curve</text>\n";
  s += "</svg>\n";
  return s;
}

void write_plot(const std::string& path, const Calibration& c, const std::string& x_label) {
  write_text_atomic(path, plot_svg(c, x_label));
}

}  // namespace msdm
