#include <mvio/core/assert.h>
#include <mvio/core/error.h>

namespace mvio {
namespace {

std::string formatInputError(const std::string& source, std::size_t line, const std::string& field,
                             const std::string& problem) {
  std::string out = source;
  if (line > 0) out += fmt::format(":{}", line);
  if (!out.empty()) out += ": ";
  if (!field.empty()) out += fmt::format("field '{}': ", field);
  return out + problem;
}

}  // namespace

void throwInvariantError(const char* file, int line, const char* condition,
                         const std::string& message) {
  throw InvariantError(fmt::format("{}:{}: check '{}' failed: {}", file, line, condition, message));
}

InputError::InputError(std::string source, std::size_t line, std::string field,
                       const std::string& problem)
    : std::runtime_error(formatInputError(source, line, field, problem)),
      source_(std::move(source)),
      line_(line),
      field_(std::move(field)) {}

InputError::InputError(const std::string& problem) : std::runtime_error(problem) {}

}  // namespace mvio
