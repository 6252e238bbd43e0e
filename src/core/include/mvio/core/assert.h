#pragma once
/// Programmer errors and broken invariants. They throw mvio::InvariantError (never exit()),
/// so a library user can catch them at the API boundary and tests can check them.
#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace mvio {

/// A broken precondition or invariant: a bug in the caller or in mvio, not bad user input.
class InvariantError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

[[noreturn]] void throwInvariantError(const char* file, int line, const char* condition,
                                      const std::string& message);

}  // namespace mvio

/// MVIO_ASSERT(cond, "fmt {}", args...): throws mvio::InvariantError naming the condition.
#define MVIO_ASSERT(cond, ...)                                                            \
  do {                                                                                    \
    if (!(cond)) [[unlikely]] {                                                           \
      ::mvio::throwInvariantError(__FILE__, __LINE__, #cond, ::fmt::format(__VA_ARGS__)); \
    }                                                                                     \
  } while (false)
