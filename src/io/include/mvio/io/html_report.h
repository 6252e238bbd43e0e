#pragma once
/// report.html: one self-contained page (no network, no external files) with a summary table
/// and inline SVG plots of a run: the estimate against ground truth seen from above and the
/// height over time, the error over time, and the per-frame timing. A small inline script
/// checks that every plot was drawn and records the count in <body data-plots="N">, so a
/// headless browser test can verify it.
#include <string>
#include <utility>
#include <vector>

namespace mvio {

struct ReportTrajectory {
  std::string name;
  std::vector<double> t_s, x, y, z;  ///< seconds from the start, metres
};

struct ReportData {
  std::string title;
  /// (label, value) rows of the summary table, in order.
  std::vector<std::pair<std::string, std::string>> summary;
  ReportTrajectory estimate;
  ReportTrajectory ground_truth;  ///< aligned to the estimate; empty if there is none
  std::vector<double> error_t_s, position_error_m, rotation_error_deg;  ///< per estimate
  std::vector<double> frame_t_s, frontend_ms, backend_ms;  ///< timing; empty series are skipped
};

std::string htmlReport(const ReportData& data);

}  // namespace mvio
