#include <charconv>
#include <cmath>

#include <fmt/format.h>

#include <mvio/core/error.h>
#include <mvio/io/csv.h>

namespace mvio {
namespace {

std::string_view trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

}  // namespace

CsvReader::CsvReader(std::string path, std::vector<std::string> columns)
    : path_(std::move(path)), columns_(std::move(columns)), in_(path_) {
  if (!in_) throw InputError(path_, 0, "", "cannot open file for reading");
}

bool CsvReader::next() {
  while (std::getline(in_, line_)) {
    ++line_no_;
    const std::string_view body = trim(line_);
    if (body.empty() || body.front() == '#') continue;
    fields_.clear();
    std::string_view rest = line_;
    while (true) {
      const auto comma = rest.find(',');
      fields_.push_back(trim(rest.substr(0, comma)));
      if (comma == std::string_view::npos) break;
      rest.remove_prefix(comma + 1);
    }
    if (fields_.size() != columns_.size()) {
      throw InputError(
          path_, line_no_, "",
          fmt::format("expected {} comma-separated fields ({} ... {}), found {}{}", columns_.size(),
                      columns_.front(), columns_.back(), fields_.size(),
                      fields_.size() < columns_.size() ? " (truncated row?)" : ""));
    }
    return true;
  }
  if (in_.bad()) throw InputError(path_, line_no_, "", "read error");
  return false;
}

void CsvReader::fail(std::size_t i, const std::string& problem) const {
  throw InputError(path_, line_no_, i < columns_.size() ? columns_[i] : fmt::format("#{}", i),
                   problem);
}

std::int64_t CsvReader::integer(std::size_t i) const {
  const std::string_view f = fields_.at(i);
  std::int64_t v = 0;
  const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
  if (f.empty()) fail(i, "empty field");
  if (ec == std::errc::result_out_of_range) fail(i, fmt::format("integer out of range: '{}'", f));
  if (ec != std::errc() || ptr != f.data() + f.size()) {
    fail(i, fmt::format("not an integer: '{}'", f));
  }
  return v;
}

std::string CsvReader::text(std::size_t i) const { return std::string(fields_.at(i)); }

double CsvReader::real(std::size_t i) const {
  const std::string_view f = fields_.at(i);
  if (f.empty()) fail(i, "empty field");
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
  if (ec != std::errc() || ptr != f.data() + f.size()) {
    fail(i, fmt::format("not a number: '{}'", f));
  }
  if (!std::isfinite(v)) fail(i, fmt::format("non-finite value '{}'", f));
  return v;
}

}  // namespace mvio
