#pragma once
/// Runs the mvio command line (MVIO_CLI_PATH) as a user would, capturing its output.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

#include <fmt/format.h>

namespace mvio::testing {

struct CliResult {
  int status;       ///< exit code, -1 if it did not exit normally
  std::string out;  ///< stdout and stderr together
};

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

}  // namespace mvio::testing
