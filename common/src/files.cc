#include "egoexo/common/files.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <system_error>

namespace egoexo {

namespace fs = std::filesystem;

Expected<fs::path> FileInside(const fs::path& dir, const std::string& relative) {
  const fs::path rel(relative);
  if (relative.empty()) return Error{"missing", "no file name"};
  if (rel.is_absolute() || rel.has_root_name() || rel.has_root_directory())
    return Error{"outside_folder", "'" + relative + "' is an absolute path"};
  for (const auto& part : rel)
    if (part == "..") return Error{"outside_folder", "'" + relative + "' leaves the folder (..)"};
  const fs::path path = dir / rel;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) return Error{"missing", "missing " + relative};
  if (!fs::is_regular_file(st)) return Error{"not_a_file", "'" + relative + "' is not a file"};
  if (!ResolvesInside(dir, path))
    return Error{"outside_folder", "'" + relative + "' leads out of the folder (a symlink)"};
  return path;
}

bool ResolvesInside(const fs::path& dir, const fs::path& path) {
  std::error_code ec;
  const fs::path root = fs::canonical(dir, ec);
  if (ec) return false;
  const fs::path real = fs::canonical(path, ec);
  if (ec) return false;
  return std::mismatch(root.begin(), root.end(), real.begin(), real.end()).first == root.end();
}

bool WriteFileChecked(const fs::path& path, const void* data, size_t size, bool sync) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return false;
  int why = 0;  // errno of the first step that failed
  if (std::fwrite(data, 1, size, f) != size || std::fflush(f) != 0) why = errno;
  if (!why && sync && ::fsync(::fileno(f)) != 0) why = errno;
  if (std::fclose(f) != 0 && !why) why = errno;
  if (!why) return true;
  std::error_code ec;
  fs::remove(path, ec);
  errno = why;
  return false;
}

Expected<std::string> ReadSmallFile(const std::filesystem::path& path, uintmax_t max_bytes) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return Error{"not_a_file", path.string() + " is not a regular file"};
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec || size > max_bytes)
    return Error{"too_large", path.string() + " is over " + std::to_string(max_bytes) + " bytes"};
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) return Error{"unreadable", path.string() + " cannot be read"};
  return text.str();
}

}  // namespace egoexo
