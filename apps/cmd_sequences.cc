// mvio experiment sequences: runs the pipeline on a set of recordings and writes the table of
// results papers print, one row per recording plus the mean and the worst over them.
//
// Each recording runs as a child process of this binary (`mvio run FOLDER --out DIR/<name>
// --quiet`), at most --threads at once, its stdout and stderr going to DIR/<name>/log.txt: a
// child that fails or crashes costs its own row only, and the runs share no state. When all
// have ended, each one's written files (states.csv, states_smoothed.csv, groundtruth.csv,
// metrics.json) are evaluated again here, with both alignments, online and smoothed.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <mvio/core/assert.h>
#include <mvio/core/error.h>
#include <mvio/eval/trajectory_eval.h>
#include <mvio/io/output.h>
#include <mvio/io/trajectory_io.h>
#include <mvio/pipeline/config.h>

#include "commands.h"
#include "run_output.h"

namespace mvio::app {
namespace {
namespace fs = std::filesystem;

struct SequencesOptions {
  std::string out;
  unsigned threads = 0;  // 0: the number of cores
  std::string config_path;
  std::string align = "posyaw";
  std::vector<std::string> folders;
};

// ---- The columns of the table.

/// What the worst row takes over the sequences.
enum class Worst { kMax, kMin, kNone };

struct Column {
  const char* key;          ///< CSV column and JSON key
  const char* header;       ///< Markdown header with its unit; {} is the alignment's name
  const char* description;  ///< for --help
  int decimals;             ///< in the Markdown table; -1: an integer, one decimal if not
  Worst worst;
};

// The derived columns (ratio, drift, RPE, yaw drift, NEES) and the figure use the --align
// alignment; the ATE columns give both.
const std::vector<Column>& columns() {
  static const std::vector<Column> c = {
      {"duration_s", "duration [s]",
       "time from the first to the last estimate matched with the ground truth", 1, Worst::kNone},
      {"distance_m", "distance [m]", "distance travelled by the ground truth over that time", 1,
       Worst::kNone},
      {"ate_every_frame_posyaw_m", "ATE every frame, posyaw [m]",
       "RMSE of the position of every frame's online estimate (states.csv), aligned by "
       "translation and yaw",
       3, Worst::kMax},
      {"ate_every_frame_se3_m", "ATE every frame, se3 [m]", "the same, aligned by SE(3)", 3,
       Worst::kMax},
      {"ate_smoothed_posyaw_m", "ATE smoothed keyframes, posyaw [m]",
       "RMSE of the position of the smoothed keyframes (states_smoothed.csv: the final "
       "estimate of every keyframe), aligned by translation and yaw",
       3, Worst::kMax},
      {"ate_smoothed_se3_m", "ATE smoothed keyframes, se3 [m]", "the same, aligned by SE(3)", 3,
       Worst::kMax},
      {"ate_ratio_every_frame_to_smoothed", "every frame / smoothed ({})",
       "every-frame ATE divided by the smoothed keyframes' ATE", 2, Worst::kMax},
      {"drift_pct", "drift ({}) [%]", "every-frame ATE in percent of the distance", 2,
       Worst::kMax},
      {"rpe_10m_translation_pct", "RPE 10 m ({}) [%]",
       "mean translation error of the every-frame estimate over 10 m segments of ground-truth "
       "travel, in percent of 10 m; empty when the ground truth travels less than 10 m",
       2, Worst::kMax},
      {"yaw_drift_deg_per_m", "yaw drift ({}) [deg/m]",
       "mean over the RPE lengths of the mean yaw error / length (the lengths of `mvio eval`'s "
       "default: the paper's that fit, else 1-10 m)",
       4, Worst::kMax},
      {"initialized_after_s", "init [s]", "time from the first frame to the initialisation", 2,
       Worst::kMax},
      {"reinitializations", "re-inits", "number of re-initialisations", -1, Worst::kMax},
      {"frontend_ms_median", "front-end [ms]", "median front-end time per frame", 2,
       Worst::kMax},
      {"backend_ms_median", "back-end [ms]", "median back-end time per keyframe", 2,
       Worst::kMax},
      {"realtime_factor", "real-time factor",
       "seconds of data per second of processing (worst: the smallest)", 1, Worst::kMin},
      {"keyframe_nees", "keyframe NEES",
       "mean 6-D pose NEES of the smoothed keyframes against their covariance, the estimate "
       "anchored on the truth at its first pose (6 when consistent)",
       2, Worst::kMax},
      {"keyframe_nees_position", "keyframe position NEES",
       "the same for the position block alone (3 when consistent)", 2, Worst::kMax},
  };
  return c;
}

std::size_t columnIndex(const std::string& key) {
  const auto& c = columns();
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (key == c[i].key) return i;
  }
  MVIO_ASSERT(false, "no column '{}'", key);
  return 0;
}

/// One row of the table.
struct Row {
  std::string name;
  bool ok = false;
  std::string status = "ok";  ///< for a failed sequence: what failed
  std::vector<std::optional<double>> values = std::vector<std::optional<double>>(columns().size());
  void set(const std::string& key, std::optional<double> v) { values[columnIndex(key)] = v; }
  std::optional<double> get(const std::string& key) const { return values[columnIndex(key)]; }
};

// ---- One recording.

struct Sequence {
  std::string folder;  ///< as given
  std::string name;    ///< base name (the parent's for .../mav0)
  std::string dir;     ///< DIR/<name>: the run's outputs and log.txt
  pid_t pid = -1;
  std::chrono::steady_clock::time_point start;
  double wall_s = 0.0;
  int exit_code = -1;
  std::string failure;  ///< empty when the child ran and exited 0, else e.g. "failed (exit 3)"
  std::string log_tail;  ///< the last line of the log of a child that failed
};

/// The last non-empty line of a log (shortened), for the row of a run that failed.
std::string lastLine(const std::string& path) {
  std::string text;
  try {
    text = readFileWhole(path);
  } catch (const InputError&) {
    return "(no log)";
  }
  std::size_t end = text.find_last_not_of(" \t\r\n");
  if (end == std::string::npos) return "(the log is empty)";
  const std::size_t begin = text.find_last_of("\r\n", end);
  std::string line = text.substr(begin == std::string::npos ? 0 : begin + 1,
                                 end - (begin == std::string::npos ? 0 : begin + 1) + 1);
  if (line.size() > 200) line = line.substr(0, 197) + "...";
  return line;
}

/// The folder's name in the results: its base name, or its parent's if it is `mav0` (EuRoC
/// recordings are given either way). Lexical, so a symbolic link keeps its own name.
std::string sequenceName(const std::string& folder) {
  fs::path p = fs::absolute(folder).lexically_normal();
  if (!p.has_filename()) p = p.parent_path();  // a trailing separator
  std::string name = p.filename().string();
  if (name == "mav0") name = p.parent_path().filename().string();
  return name;
}

/// A word of a command line as a shell would need it.
std::string shellWord(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                        "0123456789_-+=./:,@%") == std::string::npos) {
    return s;
  }
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// Starts `mvio ARGS` (this very binary, through /proc/self/exe, so that every run uses the
/// same program even if the file is replaced meanwhile) with stdout and stderr into `log` and
/// stdin from /dev/null. The pid, or the reason it could not start.
std::optional<std::string> spawnRun(const std::vector<std::string>& args, const std::string& log,
                                    pid_t* pid) {
  std::vector<std::string> argv_s{"mvio"};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  const int err = posix_spawn(pid, "/proc/self/exe", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (err != 0) return fmt::format("could not start mvio run: {}", std::strerror(err));
  return std::nullopt;
}

/// Runs every sequence, at most `threads` at once, and prints a line as each one ends.
void runAll(std::vector<Sequence>& seqs, unsigned threads, const SequencesOptions& o) {
  std::map<pid_t, std::size_t> running;
  std::size_t next = 0;
  const auto finished = [&](Sequence& s) {
    s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - s.start).count();
    if (s.failure.empty()) {
      fmt::print("{}: done in {:.0f} s\n", s.name, s.wall_s);
    } else {
      fmt::print("{}: {} after {:.0f} s: {} (log: {}/log.txt)\n", s.name, s.failure, s.wall_s,
                 s.log_tail, s.dir);
    }
    std::fflush(stdout);
  };
  while (next < seqs.size() || !running.empty()) {
    while (running.size() < threads && next < seqs.size()) {
      Sequence& s = seqs[next++];
      std::vector<std::string> args{"run", s.folder, "--out", s.dir, "--quiet", "--align", o.align};
      if (!o.config_path.empty()) {
        args.push_back("--config");
        args.push_back(o.config_path);
      }
      s.start = std::chrono::steady_clock::now();
      if (const auto err = spawnRun(args, s.dir + "/log.txt", &s.pid)) {
        s.failure = "not started";
        s.log_tail = *err;
        finished(s);
        continue;
      }
      running[s.pid] = static_cast<std::size_t>(&s - seqs.data());
    }
    if (running.empty()) continue;
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(fmt::format("waitpid: {}", std::strerror(errno)));
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;  // not one of the runs
    Sequence& s = seqs[it->second];
    running.erase(it);
    if (WIFEXITED(status)) {
      s.exit_code = WEXITSTATUS(status);
      if (s.exit_code != 0) {
        s.failure = fmt::format("failed (exit {})", s.exit_code);
        s.log_tail = lastLine(s.dir + "/log.txt");
      }
    } else {
      const int sig = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
      s.exit_code = 128 + sig;  // as a shell reports it
      s.failure = fmt::format("killed by signal {} ({})", sig, strsignal(sig));
      s.log_tail = lastLine(s.dir + "/log.txt");
    }
    finished(s);
  }
}

std::optional<double> numberOf(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || !j[key].is_number()) return std::nullopt;
  return j[key].get<double>();
}

std::optional<double> ratio(double a, double b) {
  if (!(b > 0.0)) return std::nullopt;
  return a / b;
}

/// The evaluation of one run from its files, and its top view (SVG) when it succeeds.
Row evaluateSequence(const Sequence& s, eval::Alignment primary, std::string* svg) {
  Row row;
  row.name = s.name;
  if (!s.failure.empty()) {
    row.status = fmt::format("{}: {}", s.failure, s.log_tail);
    return row;
  }
  try {
    const std::string metrics_path = s.dir + "/metrics.json";
    if (!fs::exists(metrics_path)) {
      throw InputError(metrics_path, 0, "",
                       "not written: the run had no ground truth or could not be evaluated "
                       "(see log.txt)");
    }
    nlohmann::json metrics;
    try {
      metrics = nlohmann::json::parse(readFileWhole(metrics_path));
    } catch (const nlohmann::json::exception& e) {
      throw InputError(metrics_path, 0, "", e.what());
    }
    // The whole run, as `mvio run` scores it (a re-initialisation continues in the same
    // world frame).
    const Trajectory online = readTrajectoryAuto(s.dir + "/states.csv").states;
    const Trajectory smoothed = readTrajectoryAuto(s.dir + "/states_smoothed.csv").states;
    const Trajectory gt = readTrajectoryAuto(s.dir + "/groundtruth.csv").states;

    std::map<eval::Alignment, eval::EvalResult> on, sm;
    for (const eval::Alignment a : {eval::Alignment::kPosYaw, eval::Alignment::kSe3}) {
      eval::EvalOptions eo;
      eo.alignment = a;
      eo.nees_frame = eval::NeesFrame::kFirstPose;  // as mvio run takes it
      on.emplace(a, eval::evaluate(online, gt, eo));
      sm.emplace(a, eval::evaluate(smoothed, gt, eo));
    }
    const eval::EvalResult& om = on.at(primary);
    const eval::EvalResult& smm = sm.at(primary);
    eval::EvalOptions ten;
    ten.alignment = primary;
    ten.segment_lengths_m = {10.0};
    const eval::EvalResult rpe10 = eval::evaluate(online, gt, ten);

    row.set("duration_s", om.duration_s);
    row.set("distance_m", om.distance_m);
    row.set("ate_every_frame_posyaw_m", on.at(eval::Alignment::kPosYaw).ate_m.rmse);
    row.set("ate_every_frame_se3_m", on.at(eval::Alignment::kSe3).ate_m.rmse);
    row.set("ate_smoothed_posyaw_m", sm.at(eval::Alignment::kPosYaw).ate_m.rmse);
    row.set("ate_smoothed_se3_m", sm.at(eval::Alignment::kSe3).ate_m.rmse);
    row.set("ate_ratio_every_frame_to_smoothed", ratio(om.ate_m.rmse, smm.ate_m.rmse));
    row.set("drift_pct", om.distance_m >= kMinDistanceForPercentM
                             ? ratio(100.0 * om.ate_m.rmse, om.distance_m)
                             : std::nullopt);
    if (!rpe10.rpe.empty() && rpe10.rpe.front().count > 0) {
      row.set("rpe_10m_translation_pct", rpe10.rpe.front().translation_pct.mean);
    }
    row.set("yaw_drift_deg_per_m", om.yaw_drift_deg_per_m);
    row.set("initialized_after_s", numberOf(metrics, "initialized_after_s"));
    row.set("reinitializations", numberOf(metrics, "reinitializations"));
    row.set("frontend_ms_median", numberOf(metrics, "frontend_ms_median"));
    row.set("backend_ms_median", numberOf(metrics, "backend_ms_median"));
    row.set("realtime_factor", numberOf(metrics, "realtime_factor"));
    if (smm.nees && smm.nees->count > 0) {
      row.set("keyframe_nees", smm.nees->mean);
      row.set("keyframe_nees_position", smm.nees->position_mean);
    }

    // Top view: the ground truth and the every-frame estimate mapped onto it.
    PlotSeries truth{"ground truth", {}, {}, false, 0};
    for (const auto& g : gt) {
      truth.x.push_back(g.T_w_b.translation().x());
      truth.y.push_back(g.T_w_b.translation().y());
    }
    PlotSeries est{fmt::format("every frame ({} aligned)", eval::alignmentName(primary)), {}, {},
                   false, 1};
    for (const auto& e : online) {
      const Vec3 p = om.transform.apply(e.T_w_b).translation();
      est.x.push_back(p.x());
      est.y.push_back(p.y());
    }
    PlotOptions po;
    po.title = fmt::format("{}: top view, every-frame ATE {:.3f} m ({})", s.name, om.ate_m.rmse,
                           eval::alignmentName(primary));
    po.x_label = "x [m]";
    po.y_label = "y [m]";
    po.equal_aspect = true;
    *svg = svgLinePlot({truth, est}, po);
    row.ok = true;
  } catch (const std::exception& e) {
    row.status = fmt::format("not evaluated: {}", e.what());
    row.values.assign(columns().size(), std::nullopt);
  }
  return row;
}

/// The mean and the worst over the rows that were evaluated.
std::pair<Row, Row> summaryRows(const std::vector<Row>& rows) {
  Row mean, worst;
  mean.name = "mean";
  worst.name = "worst";
  std::size_t ok = 0;
  for (const Row& r : rows) ok += r.ok ? 1 : 0;
  mean.ok = worst.ok = ok > 0;
  mean.status = worst.status = fmt::format("over {} of {} sequences", ok, rows.size());
  for (std::size_t c = 0; c < columns().size(); ++c) {
    double sum = 0.0;
    std::size_t n = 0;
    std::optional<double> w;
    for (const Row& r : rows) {
      if (!r.ok || !r.values[c]) continue;
      const double v = *r.values[c];
      sum += v;
      ++n;
      if (columns()[c].worst == Worst::kMax) w = w ? std::max(*w, v) : v;
      if (columns()[c].worst == Worst::kMin) w = w ? std::min(*w, v) : v;
    }
    if (n > 0) mean.values[c] = sum / static_cast<double>(n);
    worst.values[c] = w;
  }
  return {mean, worst};
}

std::string headerOf(const Column& c, eval::Alignment primary) {
  return fmt::format(fmt::runtime(c.header), eval::alignmentName(primary));
}

std::string markdownCell(const Column& c, std::optional<double> v) {
  if (!v) return "";
  if (c.decimals < 0) {
    return *v == std::round(*v) ? fmt::format("{:.0f}", *v) : fmt::format("{:.1f}", *v);
  }
  return fmt::format("{:.{}f}", *v, c.decimals);
}

std::string markdownTable(const std::vector<Row>& rows, eval::Alignment primary) {
  std::string header = "| sequence |", rule = "|---|";
  for (const Column& c : columns()) {
    header += fmt::format(" {} |", headerOf(c, primary));
    rule += "---|";
  }
  std::string s = header + "\n" + rule + "\n";
  for (const Row& r : rows) {
    s += fmt::format("| {} |", r.name);
    if (!r.ok) {
      // The reason in the first cell; a '|' in it would end the cell.
      std::string why;
      for (char ch : r.status) why += ch == '|' ? std::string("\\|") : std::string(1, ch);
      s += fmt::format(" {} |", why);
      for (std::size_t c = 1; c < columns().size(); ++c) s += " |";
    } else {
      for (std::size_t c = 0; c < columns().size(); ++c) {
        s += fmt::format(" {} |", markdownCell(columns()[c], r.values[c]));
      }
    }
    s += "\n";
  }
  return s;
}

std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string csvTable(const std::vector<Row>& rows) {
  std::string s = "sequence,status";
  for (const Column& c : columns()) s += std::string(",") + c.key;
  s += "\n";
  for (const Row& r : rows) {
    s += csvField(r.name) + "," + csvField(r.status);
    for (const auto& v : r.values) s += v ? fmt::format(",{:.10g}", *v) : std::string(",");
    s += "\n";
  }
  return s;
}

nlohmann::ordered_json rowJson(const Row& r) {
  nlohmann::ordered_json j;
  j["name"] = r.name;
  j["ok"] = r.ok;
  j["status"] = r.status;
  for (std::size_t c = 0; c < columns().size(); ++c) {
    const auto& v = r.values[c];
    if (!v) {
      j[columns()[c].key] = nullptr;
    } else if (columns()[c].decimals < 0 && *v == std::round(*v)) {
      j[columns()[c].key] = std::llround(*v);  // a count
    } else {
      j[columns()[c].key] = *v;
    }
  }
  return j;
}

std::string utcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return buf;
}

int runSequences(SequencesOptions o) {
  const eval::Alignment primary = *eval::parseAlignment(o.align);  // checked by CLI11
  if (o.threads == 0) o.threads = std::max(1u, std::thread::hardware_concurrency());
  // Everything that can be refused is refused before the first run starts.
  if (!o.config_path.empty()) (void)loadRunConfig(o.config_path);
  std::vector<Sequence> seqs;
  std::map<std::string, std::string> folder_of_name;
  for (const std::string& f : o.folders) {
    std::error_code ec;
    if (!fs::exists(f, ec)) throw InputError(f, 0, "", "no such folder");
    if (!fs::is_directory(f, ec)) throw InputError(f, 0, "", "not a folder");
    Sequence s;
    s.folder = f;
    s.name = sequenceName(f);
    if (s.name.empty() || s.name == "." || s.name == "..") {
      throw InputError(f, 0, "", "the folder has no name to give its results");
    }
    const auto [it, inserted] = folder_of_name.emplace(s.name, f);
    if (!inserted) {
      throw InputError(f, 0, "",
                       fmt::format("has the same name '{}' as {}: both would write {}/{}", s.name,
                                   it->second, o.out, s.name));
    }
    s.dir = (fs::path(o.out) / s.name).string();
    seqs.push_back(std::move(s));
  }

  std::string command = "mvio experiment sequences --out " + shellWord(o.out) +
                        fmt::format(" --threads {}", o.threads);
  if (!o.config_path.empty()) command += " --config " + shellWord(o.config_path);
  command += " --align " + o.align;
  for (const auto& f : o.folders) command += " " + shellWord(f);
  const std::string date = utcNow();

  fmt::print("mvio experiment sequences: {} recordings, {} at a time; each run's log in {}/<name>/log.txt\n",
             seqs.size(), std::min<std::size_t>(o.threads, seqs.size()), o.out);
  std::fflush(stdout);
  for (const Sequence& s : seqs) {
    std::error_code ec;
    fs::create_directories(s.dir, ec);
    if (ec) throw InputError(s.dir, 0, "", fmt::format("cannot create: {}", ec.message()));
  }
  const auto start = std::chrono::steady_clock::now();
  runAll(seqs, o.threads, o);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  std::vector<Row> rows;
  int failed = 0;
  for (const Sequence& s : seqs) {
    std::string svg;
    rows.push_back(evaluateSequence(s, primary, &svg));
    const std::string svg_path = (fs::path(o.out) / (s.name + ".svg")).string();
    if (rows.back().ok) {
      writeFileAtomically(svg_path, svg);
    } else {
      ++failed;
      std::error_code ec;
      fs::remove(svg_path, ec);  // no stale figure from an earlier run
      if (s.failure.empty()) fmt::print("{}: {}\n", s.name, rows.back().status);
    }
  }
  const auto [mean, worst] = summaryRows(rows);
  std::vector<Row> all = rows;
  all.push_back(mean);
  all.push_back(worst);

  const std::string table = markdownTable(all, primary);
  writeFileAtomically(o.out + "/results.md",
                      fmt::format("`{}` ({})\n\n{}", command, date, table));
  writeFileAtomically(o.out + "/results.csv", csvTable(all));
  nlohmann::ordered_json j;
  j["experiment"] = "sequences";
  j["command"] = command;
  j["date"] = date;
  j["alignment"] = o.align;
  j["wall_s"] = wall_s;
  for (const Column& c : columns()) {
    j["columns"][c.key] = fmt::format("{}: {}", headerOf(c, primary), c.description);
  }
  j["sequences"] = nlohmann::ordered_json::array();
  for (std::size_t i = 0; i < rows.size(); ++i) {
    nlohmann::ordered_json r = rowJson(rows[i]);
    r["folder"] = seqs[i].folder;
    r["output"] = seqs[i].dir;
    r["exit_code"] = seqs[i].exit_code >= 0 ? nlohmann::ordered_json(seqs[i].exit_code) : nullptr;
    r["wall_s"] = seqs[i].wall_s;
    j["sequences"].push_back(r);
  }
  j["mean"] = rowJson(mean);
  j["worst"] = rowJson(worst);
  writeFileAtomically(o.out + "/results.json", j.dump(2) + "\n");

  fmt::print("\n{}\n", table);
  fmt::print("{} of {} sequences evaluated in {:.0f} s; wrote {}/results.md, results.csv, "
             "results.json and <name>.svg per sequence\n",
             rows.size() - static_cast<std::size_t>(failed), rows.size(), wall_s, o.out);
  return failed > 0 ? 1 : 0;
}

}  // namespace

void addSequencesCommand(CLI::App* experiment, int* exit_code) {
  auto o = std::make_shared<SequencesOptions>();
  CLI::App* cmd = experiment->add_subcommand(
      "sequences",
      "Run the pipeline on each recording folder (EuRoC / ASL or TUM-VI, with ground truth), "
      "one `mvio run` process per recording and at most --threads at once, and write the "
      "table of results: one row per recording, then the mean and the worst over them. "
      "Exit 1 if a run failed or could not be evaluated (its row says why; the others still "
      "run), 2 on bad input (before anything runs).");
  cmd->add_option("--out", o->out,
                  "output folder: results.md, results.csv, results.json, <name>.svg (top view) "
                  "and <name>/ (the run's files and log.txt)")
      ->required();
  cmd->add_option("--threads", o->threads,
                  fmt::format("runs at once (default: the number of cores, {})",
                              std::max(1u, std::thread::hardware_concurrency())))
      ->check(CLI::Range(1u, 1024u));
  cmd->add_option("--config", o->config_path, "run configuration YAML, passed to every run")
      ->check(CLI::ExistingFile);
  cmd->add_option("--align", o->align,
                  "alignment of the derived columns (ratio, drift, RPE, yaw drift, NEES) and of "
                  "the figures; the ATE columns give both")
      ->check(CLI::IsMember({"posyaw", "se3"}))
      ->capture_default_str();
  cmd->add_option("folders", o->folders,
                  "recording folders; each one's results are named by its base name (by its "
                  "parent's for .../mav0)")
      ->required();
  std::string footer =
      "Columns (the derived ones with the --align alignment):\n  sequence: the folder's name\n";
  for (const Column& c : columns()) {
    footer += fmt::format("  {}: {}\n", headerOf(c, eval::Alignment::kPosYaw), c.description);
  }
  footer +=
      "Rows 'mean' and 'worst' are over the sequences evaluated; worst is the largest value "
      "(the smallest for the real-time factor).";
  cmd->footer(footer);
  cmd->callback([o, exit_code] { *exit_code = runSequences(*o); });
}

}  // namespace mvio::app
