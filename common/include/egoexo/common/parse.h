// Command-line values for the tools: a number or an InputError naming the flag and the text.
#pragma once

#include <string>

namespace egoexo {

// `text` as a finite number (all of it); else InputError "FLAG expects a number, got 'TEXT'".
double ParseNumber(const std::string& flag, const std::string& text);
// `text` as an integer within [lo, hi] (all of it); else InputError
// "FLAG expects an integer within [LO, HI], got 'TEXT'".
int ParseInt(const std::string& flag, const std::string& text, int lo, int hi);

}  // namespace egoexo
