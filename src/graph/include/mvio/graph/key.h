#pragma once
/// Variable keys: a character and an index packed into 64 bits, as in x(3) = symbol('x', 3).
#include <cstdint>
#include <string>

namespace mvio {

using Key = std::uint64_t;

constexpr int kKeyIndexBits = 56;
constexpr Key symbol(char c, std::uint64_t index) {
  return (static_cast<Key>(static_cast<unsigned char>(c)) << kKeyIndexBits) |
         (index & ((Key{1} << kKeyIndexBits) - 1));
}
constexpr char symbolChr(Key k) { return static_cast<char>(k >> kKeyIndexBits); }
constexpr std::uint64_t symbolIndex(Key k) { return k & ((Key{1} << kKeyIndexBits) - 1); }

/// "x3" for symbol('x', 3); the plain number for keys without a printable character.
std::string keyToString(Key k);

}  // namespace mvio
