#include "egoexo/common/parse.h"

#include <cmath>
#include <cstdlib>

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

}  // namespace egoexo
