// Command-line values for the tools: a number or an InputError naming the flag and the text.
#pragma once

#include <string>

namespace egoexo {

// `text` as a finite number (all of it); else InputError "FLAG expects a number, got 'TEXT'".
double ParseNumber(const std::string& flag, const std::string& text);

}  // namespace egoexo
