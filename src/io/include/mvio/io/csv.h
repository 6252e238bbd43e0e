#pragma once
/// A strict reader for numeric CSV files (EuRoC / ASL style): '#' starts a comment line,
/// fields are comma-separated with optional spaces, CRLF line ends are accepted. Every error
/// is an InputError naming the file, the line and the field.
#include <cstdint>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

namespace mvio {

class CsvReader {
 public:
  /// `columns`: the field names, used in messages and to check the number of fields.
  CsvReader(std::string path, std::vector<std::string> columns);

  /// Reads the next data row (skipping comments and blank lines). False at end of file.
  bool next();

  std::size_t lineNumber() const { return line_no_; }
  const std::string& path() const { return path_; }

  /// Field i of the current row as an integer / a finite double; InputError otherwise.
  std::int64_t integer(std::size_t i) const;
  double real(std::size_t i) const;
  /// Field i of the current row as text (trimmed).
  std::string text(std::size_t i) const;

  /// Throws an InputError at the current line, naming field i.
  [[noreturn]] void fail(std::size_t i, const std::string& problem) const;

 private:
  std::string path_;
  std::vector<std::string> columns_;
  std::ifstream in_;
  std::string line_;
  std::size_t line_no_ = 0;
  std::vector<std::string_view> fields_;
};

}  // namespace mvio
