// The Prometheus text exposition format (version 0.0.4) for /metrics: one builder for the
// network's counters and the other stages' (render, input), so that every line is escaped and
// typed the same way.
//
// Threading: a plain value; build one on whichever thread answers the request.
#pragma once

#include <string>

namespace egoexo::server {

// A label value with backslash and quote escaped and newlines replaced (the format's rules).
std::string PrometheusEscape(const std::string& value);

class PrometheusText {
 public:
  // `# HELP`, `# TYPE` and one sample; `type` is "counter" or "gauge", `labels` the text
  // between the braces (already escaped; empty: none).
  PrometheusText& Add(const char* name, const char* type, const char* help, double value,
                      const std::string& labels = "");
  PrometheusText& Append(const std::string& more) {
    text_ += more;
    return *this;
  }
  const std::string& str() const { return text_; }

 private:
  std::string text_;
};

}  // namespace egoexo::server
