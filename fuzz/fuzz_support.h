#pragma once
/// Shared by the libFuzzer targets: the readers take file paths, so each input is written to
/// a file in a folder of this process (several fuzzers may run at once), and the promises of
/// the headers are checked with a trap, which libFuzzer reports as a crash with the input.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <Eigen/LU>

#include <mvio/core/error.h>
#include <mvio/core/types.h>

namespace mvio::fuzz {

/// The folder of this process, removed at exit (a crash leaves it for inspection).
inline const std::filesystem::path& processDir() {
  struct Dir {
    std::filesystem::path path;
    Dir()
        : path(std::filesystem::temp_directory_path() /
               ("mvio-fuzz-" + std::to_string(::getpid()))) {
      std::filesystem::create_directories(path);
    }
    ~Dir() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  };
  static const Dir dir;
  return dir.path;
}

/// Writes the input to processDir()/name (truncating the previous input) and returns the path.
inline std::string writeInput(const std::uint8_t* data, std::size_t size, const std::string& name) {
  const std::string path = (processDir() / name).string();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", path.c_str());
    __builtin_trap();
  }
  return path;
}

/// A promise of the reader's header was broken: say which, then trap.
[[noreturn]] inline void broken(const char* what, const char* file, int line) {
  std::fprintf(stderr, "fuzz: %s:%d: promise broken: %s\n", file, line, what);
  __builtin_trap();
}

#define MVIO_FUZZ_CHECK(cond) \
  ((cond) ? static_cast<void>(0) : ::mvio::fuzz::broken(#cond, __FILE__, __LINE__))

/// Every InputError must name the file it is about (docs/conventions.md, "Errors").
inline void checkNamesFile(const InputError& e, const std::string& path) {
  if (e.source() != path) {
    std::fprintf(stderr, "fuzz: InputError does not name the file: %s\n", e.what());
    __builtin_trap();
  }
}

/// A rotation matrix: finite, orthonormal, determinant +1.
inline bool isRotation(const Mat3& R) {
  return R.allFinite() && (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-9 &&
         std::abs(R.determinant() - 1.0) < 1e-9;
}

}  // namespace mvio::fuzz
