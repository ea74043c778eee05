#include "prometheus_text.h"

#include <cstdio>

namespace egoexo::server {

std::string PrometheusEscape(const std::string& value) {
  std::string out;
  for (char c : value) {
    if (c == '\\' || c == '"') out += '\\';
    out += c == '\n' ? ' ' : c;
  }
  return out;
}

PrometheusText& PrometheusText::Add(const char* name, const char* type, const char* help,
                                    double value, const std::string& labels) {
  text_ +=
      std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n" + name;
  if (!labels.empty()) text_ += "{" + labels + "}";
  char number[32];
  std::snprintf(number, sizeof(number), " %.17g\n", value);
  text_ += number;
  return *this;
}

}  // namespace egoexo::server
