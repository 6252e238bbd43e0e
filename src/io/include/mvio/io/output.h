#pragma once
/// Result files: written whole or not at all, and a small self-contained SVG line plot.
#include <string>
#include <vector>

namespace mvio {

/// Writes `content` to a temporary file beside `path` and renames it into place, so a
/// reader never sees a partial file. Creates the parent folder. InputError on failure.
void writeFileAtomically(const std::string& path, const std::string& content);
/// The whole content of a file, bytes as they are; InputError naming it if it cannot be read.
std::string readFileWhole(const std::string& path);

struct PlotSeries {
  std::string name;
  std::vector<double> x, y;
  bool dashed = false;
  int color = -1;  ///< index into the palette; -1: by position
};

struct PlotOptions {
  std::string title, x_label, y_label;
  bool log_x = false, log_y = false;
  bool equal_aspect = false;  ///< one unit spans the same length on both axes (maps)
  int width = 720, height = 480;
};

/// An SVG document (no external resources) with axes, ticks, a legend and one polyline
/// per series. Non-finite points, and non-positive ones on a log axis, are skipped.
std::string svgLinePlot(const std::vector<PlotSeries>& series, const PlotOptions& options);

}  // namespace mvio
