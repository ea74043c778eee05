// Paths from untrusted files (recordings, frame lists) confined to the folder they describe
// (issue 22: a recording's `file` of /etc/passwd or ../x used to be read and sent to clients).
//
// Threading: free functions; any thread.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <system_error>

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

// The whole of a small untrusted file (a token file, a replay's bookmarks): its text, or an
// Error whose code says why not: "not_a_file" (missing, a folder, a device), "too_large" (over
// `max_bytes`) or "unreadable"; the message names `path`.
Expected<std::string> ReadSmallFile(const std::filesystem::path& path, uintmax_t max_bytes);

// `size` bytes into `path`, every step checked (a full disk often fails only at the flush or
// the close); a failed file is removed. errno says why. `sync`: also fsync before closing, for
// the small files a person made and cannot make again (bookmarks, tokens): with WriteAtomically,
// a power cut then leaves the old file or the new one, never an empty one.
bool WriteFileChecked(const std::filesystem::path& path, const void* data, size_t size,
                      bool sync = false);

// Writes `path` through a temporary file (`write(tmp)` returns whether it succeeded) and a
// rename: a reader never sees half a file, and a failed write leaves no temporary behind
// (issue 22: a full disk left .tmp files).
template <typename F>
bool WriteAtomically(const std::filesystem::path& path, F&& write) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  std::error_code ec;
  if (!write(tmp)) {
    std::filesystem::remove(tmp, ec);
    return false;
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) std::filesystem::remove(tmp, ec);
  return !ec;
}

}  // namespace egoexo
