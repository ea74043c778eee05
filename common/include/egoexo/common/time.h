// Clocks. Wall-clock timestamps on the wire are Unix-epoch nanoseconds (`_ns`), so a browser can
// relate them to Date.now(); durations inside the process use the steady clock.
#pragma once

#include <chrono>
#include <cstdint>

namespace egoexo {

inline uint64_t WallClockNs() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
}

inline double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace egoexo
