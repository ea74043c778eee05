// A replay's bookmarks (issue 23): dive times a pilot or trainer marked with a label, for the
// class to jump to. Kept in the recording's folder (bookmarks.json), so that a class prepared
// the day before finds them again; the file is untrusted input and is checked when read.
//
// Threading: not thread-safe; its owner (ReplayDive) holds its lock around every call.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "egoexo/common/error.h"
#include "egoexo/proto/messages.h"

namespace egoexo::server {

using proto::Bookmark;  // {id, t_s, label, by}

class Bookmarks {
 public:
  static constexpr size_t kMaxBookmarks = 200;
  static constexpr size_t kMaxLabelBytes = 64;

  // Reads `path` when it exists (no bookmarks otherwise). Throws InputError naming the file and
  // the problem when it is not a bookmarks file of a recording `duration_s` long: it is not
  // overwritten then, so a trainer's bookmarks are never lost to a typo.
  Bookmarks(std::filesystem::path path, double duration_s);

  // A new bookmark at `t_s` (within the recording), its id; a label that is empty, too long or
  // not printable, or one too many, is an Error (`bad_field`, `too_many`).
  Expected<int> Add(double t_s, const std::string& label, const std::string& by);
  bool Remove(int id);  // false: no such bookmark
  std::optional<Bookmark> Find(int id) const;
  const std::vector<Bookmark>& list() const { return list_; }  // by time, then id

  // Writes the file (atomically); the problem (the file and the system's error), or none.
  std::optional<std::string> Save() const;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  double duration_s_ = 0;
  std::vector<Bookmark> list_;
  int next_id_ = 1;
};

}  // namespace egoexo::server
