#pragma once
/// Invalid user input (files, options, parameters): an exception whose message names the
/// source, and where known the line and the field.
#include <stdexcept>
#include <string>

namespace mvio {

/// Bad input from outside the library. what() reads "FILE:LINE: field 'NAME': PROBLEM" with
/// the parts that are known, so a user can go straight to the offending value.
class InputError : public std::runtime_error {
 public:
  /// `source`: file name or option name; `line`: 1-based, 0 if not applicable; `field`: column
  /// or key name, empty if not applicable.
  InputError(std::string source, std::size_t line, std::string field, const std::string& problem);
  explicit InputError(const std::string& problem);

  const std::string& source() const { return source_; }
  std::size_t line() const { return line_; }
  const std::string& field() const { return field_; }

 private:
  std::string source_;
  std::size_t line_ = 0;
  std::string field_;
};

}  // namespace mvio
