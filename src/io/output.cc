#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include <fmt/format.h>

#include <mvio/core/error.h>
#include <mvio/io/output.h>

namespace mvio {

void writeFileAtomically(const std::string& path, const std::string& content) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  std::error_code ec;
  if (target.has_parent_path()) fs::create_directories(target.parent_path(), ec);
  if (ec) throw InputError(path, 0, "", "cannot create the folder: " + ec.message());
  std::random_device rd;
  const fs::path tmp = target.string() + fmt::format(".tmp-{:08x}", rd());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(tmp.string(), 0, "", "cannot open for writing");
    out << content;
    out.flush();
    if (!out) {
      fs::remove(tmp, ec);
      throw InputError(tmp.string(), 0, "", "write failed");
    }
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(path, 0, "", "cannot move the finished file into place");
  }
}

std::string readFileWhole(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot be read");
  std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path, 0, "", "read failed");
  return content;
}

namespace {

struct Axis {
  double lo = 0, hi = 1;
  bool log = false;
  double map(double v, double a, double b) const {
    const double t = log ? (std::log10(v) - lo) / (hi - lo) : (v - lo) / (hi - lo);
    return a + t * (b - a);
  }
};

Axis makeAxis(const std::vector<PlotSeries>& s, bool x, bool log) {
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& ser : s) {
    for (double v : x ? ser.x : ser.y) {
      if (!std::isfinite(v) || (log && v <= 0)) continue;
      const double w = log ? std::log10(v) : v;
      lo = std::min(lo, w);
      hi = std::max(hi, w);
    }
  }
  if (!std::isfinite(lo)) lo = 0, hi = 1;
  if (hi - lo < 1e-12) hi = lo + 1;
  if (log) {
    lo = std::floor(lo);
    hi = std::ceil(hi);
  }
  return {lo, hi, log};
}

std::string escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else
      o += c;
  }
  return o;
}

}  // namespace

std::string svgLinePlot(const std::vector<PlotSeries>& series, const PlotOptions& o) {
  static const char* kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
  const double L = 80, R = o.width - 20, T = 40, B = o.height - 60;
  Axis ax = makeAxis(series, true, o.log_x), ay = makeAxis(series, false, o.log_y);
  if (o.equal_aspect && !o.log_x && !o.log_y) {
    // Widen the axis with the smaller scale so one unit spans the same pixels on both.
    const double sx = (ax.hi - ax.lo) / (R - L), sy = (ay.hi - ay.lo) / (B - T);
    Axis& a = sx < sy ? ax : ay;
    const double pixels = sx < sy ? R - L : B - T;
    const double half = 0.5 * std::max(sx, sy) * pixels, mid = 0.5 * (a.lo + a.hi);
    a.lo = mid - half;
    a.hi = mid + half;
  }
  std::string svg = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" "
      "font-family=\"sans-serif\" "
      "font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
      o.width, o.height);
  svg += fmt::format("<text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
                     o.width / 2, escape(o.title));
  svg += fmt::format(
      "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\n", L, T,
      R - L, B - T);
  const auto ticks = [](const Axis& a) {
    std::vector<double> t;
    if (a.log) {
      for (double e = a.lo; e <= a.hi + 1e-9; e += 1) t.push_back(std::pow(10.0, e));
    } else {
      for (int i = 0; i <= 5; ++i) t.push_back(a.lo + (a.hi - a.lo) * i / 5.0);
    }
    return t;
  };
  for (double v : ticks(ax)) {
    const double px = ax.map(v, L, R);
    svg += fmt::format(
        "<line x1=\"{0:.1f}\" y1=\"{1}\" x2=\"{0:.1f}\" y2=\"{2}\" stroke=\"#ddd\"/>"
        "<text x=\"{0:.1f}\" y=\"{3}\" text-anchor=\"middle\">{4:.3g}</text>\n",
        px, T, B, B + 16, v);
  }
  for (double v : ticks(ay)) {
    const double py = ay.map(v, B, T);
    svg += fmt::format(
        "<line x1=\"{1}\" y1=\"{0:.1f}\" x2=\"{2}\" y2=\"{0:.1f}\" stroke=\"#ddd\"/>"
        "<text x=\"{3}\" y=\"{0:.1f}\" text-anchor=\"end\" dy=\"4\">{4:.3g}</text>\n",
        py, L, R, L - 6, v);
  }
  svg += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", (L + R) / 2,
                     o.height - 20, escape(o.x_label));
  svg += fmt::format(
      "<text x=\"18\" y=\"{0}\" text-anchor=\"middle\" transform=\"rotate(-90 18 "
      "{0})\">{1}</text>\n",
      (T + B) / 2, escape(o.y_label));
  for (std::size_t i = 0; i < series.size(); ++i) {
    const auto& s = series[i];
    std::string pts;
    for (std::size_t k = 0; k < s.x.size() && k < s.y.size(); ++k) {
      if (!std::isfinite(s.x[k]) || !std::isfinite(s.y[k])) continue;
      if ((o.log_x && s.x[k] <= 0) || (o.log_y && s.y[k] <= 0)) continue;
      pts += fmt::format("{:.1f},{:.1f} ", ax.map(s.x[k], L, R), ay.map(s.y[k], B, T));
    }
    const char* color = kColors[(s.color >= 0 ? static_cast<std::size_t>(s.color) : i) % 6];
    svg +=
        fmt::format("<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"2\"{} points=\"{}\"/>\n",
                    color, s.dashed ? " stroke-dasharray=\"6,4\"" : "", pts);
    svg += fmt::format(
        "<line x1=\"{0}\" y1=\"{1}\" x2=\"{2}\" y2=\"{1}\" stroke=\"{3}\" stroke-width=\"2\"{4}/>"
        "<text x=\"{5}\" y=\"{6}\">{7}</text>\n",
        L + 10, T + 16 + 16 * i, L + 34, color, s.dashed ? " stroke-dasharray=\"6,4\"" : "", L + 40,
        T + 20 + 16 * i, escape(s.name));
  }
  return svg + "</svg>\n";
}

}  // namespace mvio
