// A scratch path for a fuzz target that must give its input to a reader as a file: one per
// process (the pid in its name), removed with everything under it when the process ends.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace egoexo::fuzz {

class ScratchPath {
 public:
  explicit ScratchPath(const std::string& stem)
      : path_(std::filesystem::temp_directory_path() / (stem + "_" + std::to_string(getpid()))) {}
  ~ScratchPath() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace egoexo::fuzz
