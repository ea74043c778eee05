// A one-line progress bar on stderr for the command-line tools ("[####   ] 12/300 frames, ...").
// Call from one thread.
#pragma once

#include <string>

namespace egoexo {

// `total` 0 = unknown (no bar, no estimate). `extra` is appended (e.g. the tracking state).
void PrintProgress(long done, long total, double elapsed_s, const std::string& extra = "");

}  // namespace egoexo
