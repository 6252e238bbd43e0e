#include <mvio/io/html_report.h>

#include <fmt/format.h>

#include <mvio/io/output.h>

namespace mvio {
namespace {

std::string escapeHtml(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '&':
        o += "&amp;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

std::string figure(const std::string& svg, const std::string& caption) {
  return fmt::format("<figure class=\"plot\">\n{}<figcaption>{}</figcaption>\n</figure>\n", svg,
                     escapeHtml(caption));
}

}  // namespace

std::string htmlReport(const ReportData& d) {
  std::string body;
  body += fmt::format("<h1>{}</h1>\n<table>\n", escapeHtml(d.title));
  for (const auto& [k, v] : d.summary) {
    body += fmt::format("<tr><th>{}</th><td>{}</td></tr>\n", escapeHtml(k), escapeHtml(v));
  }
  body += "</table>\n";
  const bool gt = !d.ground_truth.x.empty();
  {
    std::vector<PlotSeries> s;
    if (gt) s.push_back({"ground truth", d.ground_truth.x, d.ground_truth.y, true, 2});
    s.push_back({d.estimate.name, d.estimate.x, d.estimate.y, false, 0});
    PlotOptions o;
    o.title = "Top view";
    o.x_label = "x [m]";
    o.y_label = "y [m]";
    o.equal_aspect = true;
    o.height = 560;
    body += figure(svgLinePlot(s, o), gt ? "Estimate and ground truth (aligned), from above."
                                         : "Estimate, from above.");
  }
  {
    std::vector<PlotSeries> s;
    if (gt) s.push_back({"ground truth", d.ground_truth.t_s, d.ground_truth.z, true, 2});
    s.push_back({d.estimate.name, d.estimate.t_s, d.estimate.z, false, 0});
    PlotOptions o;
    o.title = "Height over time";
    o.x_label = "t [s]";
    o.y_label = "z [m]";
    body += figure(svgLinePlot(s, o), "Height of the body frame.");
  }
  if (!d.position_error_m.empty()) {
    PlotOptions o;
    o.title = "Position error over time";
    o.x_label = "t [s]";
    o.y_label = "error [m]";
    body += figure(svgLinePlot({{"position error", d.error_t_s, d.position_error_m, false, 1}}, o),
                   "Distance between the estimate and the aligned ground truth.");
    PlotOptions r = o;
    r.title = "Rotation error over time";
    r.y_label = "error [deg]";
    body +=
        figure(svgLinePlot({{"rotation error", d.error_t_s, d.rotation_error_deg, false, 3}}, r),
               "Angle of R_est^T R_gt after alignment.");
  }
  {
    std::vector<PlotSeries> s;
    if (!d.frontend_ms.empty()) s.push_back({"front-end", d.frame_t_s, d.frontend_ms, false, 4});
    if (!d.backend_ms.empty()) s.push_back({"back-end", d.frame_t_s, d.backend_ms, false, 0});
    if (!s.empty()) {
      PlotOptions o;
      o.title = "Time per frame";
      o.x_label = "t [s]";
      o.y_label = "time [ms]";
      body +=
          figure(svgLinePlot(s, o), "Processing time of each frame (keyframes for the back-end).");
    }
  }
  return fmt::format(
      R"(<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{0}</title>
<script>
// Scripting errors anywhere on the page are counted in <html data-errors="N">.
document.documentElement.setAttribute("data-errors", "0");
window.addEventListener("error", function () {{
  var n = Number(document.documentElement.getAttribute("data-errors")) + 1;
  document.documentElement.setAttribute("data-errors", String(n));
}});
</script>
<style>
body {{ font-family: sans-serif; margin: 2em; color: #222; }}
table {{ border-collapse: collapse; margin-bottom: 1.5em; }}
th, td {{ border: 1px solid #ccc; padding: 4px 10px; text-align: left; }}
th {{ background: #f4f4f4; font-weight: normal; }}
figure.plot {{ display: inline-block; margin: 0 1em 1.5em 0; vertical-align: top; }}
figcaption {{ font-size: 90%; color: #555; }}
</style>
</head>
<body data-plots="0">
{1}<script>
// Count the plots that were drawn: an SVG with at least one polyline of two or more points.
(function () {{
  var drawn = 0;
  document.querySelectorAll("figure.plot svg").forEach(function (svg) {{
    var ok = false;
    svg.querySelectorAll("polyline").forEach(function (p) {{
      if (p.points && p.points.numberOfItems >= 2) ok = true;
    }});
    if (ok && svg.getBBox().width > 0) drawn += 1;
  }});
  document.body.setAttribute("data-plots", String(drawn));
}})();
</script>
</body>
</html>
)",
      escapeHtml(d.title), body);
}

}  // namespace mvio
