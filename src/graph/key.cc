#include <cctype>

#include <fmt/format.h>

#include <mvio/graph/key.h>

namespace mvio {

std::string keyToString(Key k) {
  const char c = symbolChr(k);
  if (std::isprint(static_cast<unsigned char>(c)) && c != ' ') {
    return fmt::format("{}{}", c, symbolIndex(k));
  }
  return fmt::format("{}", k);
}

}  // namespace mvio
