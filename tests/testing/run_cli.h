#pragma once
/// Runs the mvio command line (MVIO_CLI_PATH) as a user would, capturing its output.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>

namespace mvio::testing {

struct CliResult {
  int status;       ///< exit code, -1 if it did not exit normally
  std::string out;  ///< stdout and stderr together
};

/// How much longer than on the normal build a test may wait for the command line:
/// MVIO_TEST_TIME_SCALE (scripts/sanitize.sh sets it, as the sanitizers slow the runs several
/// times over), 1 without it.
inline double timeScale() {
  const char* s = std::getenv("MVIO_TEST_TIME_SCALE");
  const double f = s ? std::atof(s) : 1.0;
  return f >= 1.0 ? f : 1.0;
}

/// Runs `command` in a shell (stderr merged into stdout).
inline CliResult runShell(const std::string& command) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return {-1, "popen failed"};
  std::string out;
  std::array<char, 4096> buf{};
  while (std::size_t n = std::fread(buf.data(), 1, buf.size(), pipe)) out.append(buf.data(), n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

/// Runs `mvio ARGS`.
inline CliResult runCli(const std::string& args) {
  return runShell(fmt::format("'{}' {}", MVIO_CLI_PATH, args));
}

/// `mvio ARGS` started in the background (no shell), with stdout and stderr going to files
/// (a file never fills up and blocks the child as a pipe would), so that a test can watch its
/// output, send it signals and wait for it. The destructor kills and reaps it if still running.
class CliProcess {
 public:
  CliProcess(const std::vector<std::string>& args, std::string stdout_path, std::string stderr_path)
      : stdout_path_(std::move(stdout_path)), stderr_path_(std::move(stderr_path)) {
    std::vector<std::string> argv_s{MVIO_CLI_PATH};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, stdout_path_.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, stderr_path_.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    // The child starts with default handlers and an empty mask, whatever the test runner set.
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    sigset_t none, all;
    sigemptyset(&none);
    sigfillset(&all);
    posix_spawnattr_setsigmask(&attr, &none);
    posix_spawnattr_setsigdefault(&attr, &all);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    if (posix_spawn(&pid_, argv[0], &actions, &attr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawnattr_destroy(&attr);
    posix_spawn_file_actions_destroy(&actions);
  }
  ~CliProcess() {
    if (pid_ > 0 && !status_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  CliProcess(const CliProcess&) = delete;
  CliProcess& operator=(const CliProcess&) = delete;

  bool started() const { return pid_ > 0; }
  void signal(int sig) const { kill(pid_, sig); }

  static std::string readFile(const std::string& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  std::string out() const { return readFile(stdout_path_); }
  std::string err() const { return readFile(stderr_path_); }

  /// Waits until stdout contains `text` (true) or the child exits or `timeout` passes (false).
  /// (`timeout` is scaled by timeScale().)
  bool waitForOutput(const std::string& text, std::chrono::duration<double> timeout) {
    const auto end = std::chrono::steady_clock::now() +
                     std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                         timeout * timeScale());
    while (std::chrono::steady_clock::now() < end) {
      if (out().find(text) != std::string::npos) return true;
      if (poll()) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

  /// Waits for the child to end: its exit code, -SIG if a signal killed it, nothing after
  /// `timeout` times timeScale() (it is then still running).
  std::optional<int> wait(std::chrono::duration<double> timeout) {
    const auto end = std::chrono::steady_clock::now() +
                     std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                         timeout * timeScale());
    while (!poll() && std::chrono::steady_clock::now() < end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return status_;
  }

 private:
  /// Reaps the child if it has ended; true when it has.
  bool poll() {
    if (status_) return true;
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) != pid_) return false;
    status_ = WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
    return true;
  }

  std::string stdout_path_, stderr_path_;
  pid_t pid_ = -1;
  std::optional<int> status_;
};

}  // namespace mvio::testing
