#include "egoexo/common/parse.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>

#include "egoexo/common/error.h"

namespace egoexo {

double ParseNumber(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end || !std::isfinite(v)) {
    throw InputError(flag + " expects a number, got '" + text + "'");
  }
  return v;
}

int ParseInt(const std::string& flag, const std::string& text, int lo, int hi) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno != 0 || v < lo || v > hi) {
    throw InputError(flag + " expects an integer within [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "], got '" + text + "'");
  }
  return static_cast<int>(v);
}

}  // namespace egoexo
