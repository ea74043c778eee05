// Paths from untrusted files (recordings, frame lists) confined to the folder they describe
// (issue 22: a recording's `file` of /etc/passwd or ../x used to be read and sent to clients).
//
// Threading: free functions; any thread.
#pragma once

#include <filesystem>
#include <string>

#include "egoexo/common/error.h"

namespace egoexo {

// `relative` as a file inside `dir`: a relative path without "..", naming a regular file (not a
// device, a FIFO or a folder) that, symlinks resolved, is still inside `dir` (a symlink within
// the folder is fine). The path (dir / relative), or an Error ("outside_folder", "not_a_file",
// "missing") whose message names `relative` and the problem.
Expected<std::filesystem::path> FileInside(const std::filesystem::path& dir,
                                           const std::string& relative);

// Whether `path`, symlinks resolved, exists and lies inside `dir` (symlinks resolved too).
bool ResolvesInside(const std::filesystem::path& dir, const std::filesystem::path& path);

}  // namespace egoexo
