#pragma once
/// Time in mvio is an int64 count of nanoseconds (as in EuRoC / ASL files); seconds appear
/// only where a duration enters the math (dt).
#include <cmath>
#include <cstdint>

namespace mvio {

using Timestamp = std::int64_t;  ///< nanoseconds

constexpr double nsToSeconds(std::int64_t ns) { return static_cast<double>(ns) * 1e-9; }
inline std::int64_t secondsToNs(double s) { return std::llround(s * 1e9); }

}  // namespace mvio
