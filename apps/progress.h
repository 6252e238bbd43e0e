#pragma once
// A progress bar on stderr for long runs, drawn only when stderr is a terminal (so logs and
// pipes get no control characters), redrawn at most 10 times a second.
#include <chrono>
#include <string>

namespace mvio::app {

class ProgressBar {
 public:
  /// `total`: the amount of work (e.g. seconds of data); `unit` is printed after the counts.
  ProgressBar(std::string label, double total, std::string unit);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  void update(double done);
  /// Clears the bar (also done by the destructor).
  void finish();
  bool enabled() const { return enabled_; }

 private:
  std::string label_, unit_;
  double total_;
  bool enabled_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace mvio::app
