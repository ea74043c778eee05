// One table of command-line flags per tool, parsed in one place, so that every tool refuses an
// unknown flag and a missing value with the same message ("unknown option '--x' (see --help)",
// "--out needs a value (see --help)") and a tool's flags read as a list.
//
// Threading: build and parse on one thread (main's).
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace egoexo {

class FlagTable {
 public:
  // A flag that takes a value: `apply(flag, value)` stores it, throwing InputError (naming the
  // flag) for a bad one.
  FlagTable& Value(const std::string& name,
                   std::function<void(const std::string& flag, const std::string& value)> apply);
  // A flag without a value.
  FlagTable& Switch(const std::string& name, std::function<void()> apply);

  // --help and -h: print `usage` on stdout and exit(0) (a command-line tool's main only).
  FlagTable& Help(const char* usage);

  // Shorthands for the common kinds.
  FlagTable& Text(const std::string& name, std::string* out);
  FlagTable& Set(const std::string& name, bool* out, bool value = true);  // a switch
  FlagTable& Number(const std::string& name, double* out);                // finite
  FlagTable& Int(const std::string& name, int* out, int lo, int hi);      // within [lo, hi]

  // Applies argv[1 .. argc) in order. A word that is not a flag goes to `positional` when given,
  // else it is an unknown option. Throws InputError.
  void Parse(int argc, char** argv, std::vector<std::string>* positional = nullptr) const;

 private:
  struct Entry {
    std::string name;
    bool takes_value = false;
    std::function<void(const std::string&, const std::string&)> apply;
  };
  std::vector<Entry> entries_;
};

}  // namespace egoexo
