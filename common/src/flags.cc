#include "egoexo/common/flags.h"

#include <cstdio>
#include <cstdlib>

#include "egoexo/common/check.h"
#include "egoexo/common/error.h"
#include "egoexo/common/parse.h"

namespace egoexo {

FlagTable& FlagTable::Value(
    const std::string& name,
    std::function<void(const std::string& flag, const std::string& value)> apply) {
  for (const Entry& e : entries_) EGOEXO_CHECK(e.name != name);  // a flag listed twice: our bug
  entries_.push_back({name, true, std::move(apply)});
  return *this;
}

FlagTable& FlagTable::Switch(const std::string& name, std::function<void()> apply) {
  for (const Entry& e : entries_) EGOEXO_CHECK(e.name != name);
  entries_.push_back(
      {name, false, [apply = std::move(apply)](const auto&, const auto&) { apply(); }});
  return *this;
}

FlagTable& FlagTable::Help(const char* usage) {
  const auto print = [usage] {
    std::fputs(usage, stdout);
    std::exit(0);
  };
  return Switch("--help", print).Switch("-h", print);
}

FlagTable& FlagTable::Text(const std::string& name, std::string* out) {
  return Value(name, [out](const std::string&, const std::string& v) { *out = v; });
}

FlagTable& FlagTable::Set(const std::string& name, bool* out, bool value) {
  return Switch(name, [out, value] { *out = value; });
}

FlagTable& FlagTable::Number(const std::string& name, double* out) {
  return Value(
      name, [out](const std::string& flag, const std::string& v) { *out = ParseNumber(flag, v); });
}

FlagTable& FlagTable::Int(const std::string& name, int* out, int lo, int hi) {
  return Value(name, [out, lo, hi](const std::string& flag, const std::string& v) {
    *out = ParseInt(flag, v, lo, hi);
  });
}

void FlagTable::Parse(int argc, char** argv, std::vector<std::string>* positional) const {
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    const Entry* entry = nullptr;
    for (const Entry& e : entries_) {
      if (e.name == word) entry = &e;
    }
    if (!entry) {
      if (positional && !word.empty() && word[0] != '-') {
        positional->push_back(word);
        continue;
      }
      throw InputError("unknown option '" + word + "' (see --help)");
    }
    if (!entry->takes_value) {
      entry->apply(word, "");
      continue;
    }
    if (i + 1 >= argc) throw InputError(word + " needs a value (see --help)");
    entry->apply(word, argv[++i]);
  }
}

}  // namespace egoexo
