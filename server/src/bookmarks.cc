#include "bookmarks.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

#include "egoexo/common/files.h"

namespace egoexo::server {
namespace {

using json = nlohmann::json;

constexpr uintmax_t kMaxFileBytes = 1 << 20;  // 200 bookmarks take ~30 kB

// UTF-8 is fine; control characters (newlines, escapes) would garble a page or a log.
bool Printable(const std::string& text) {
  return std::none_of(text.begin(), text.end(), [](char c) {
    const auto ch = static_cast<unsigned char>(c);
    return ch < 0x20 || ch == 0x7f;
  });
}

// Why `label` cannot be a bookmark's label, or empty.
std::string LabelProblem(const std::string& label) {
  if (label.empty()) return "a bookmark needs a label";
  if (label.size() > Bookmarks::kMaxLabelBytes)
    return "a bookmark's label has at most " + std::to_string(Bookmarks::kMaxLabelBytes) +
           " bytes, got " + std::to_string(label.size());
  if (!Printable(label)) return "a bookmark's label must be printable text";
  return "";
}

void SortByTime(std::vector<Bookmark>* list) {
  std::stable_sort(list->begin(), list->end(), [](const Bookmark& a, const Bookmark& b) {
    return a.t_s != b.t_s ? a.t_s < b.t_s : a.id < b.id;
  });
}

}  // namespace

Bookmarks::Bookmarks(std::filesystem::path path, double duration_s)
    : path_(std::move(path)), duration_s_(duration_s) {
  std::error_code ec;
  if (!std::filesystem::exists(path_, ec)) return;
  const std::string where = path_.string() + ": ";
  const std::string fix = " (fix or remove it: it is not overwritten while it is unreadable)";
  errno = 0;
  const Expected<std::string> text = ReadSmallFile(path_, kMaxFileBytes);
  if (!text.ok() && text.error().code == "unreadable")
    throw InputError(where + "cannot be read: " + std::strerror(errno));
  if (!text.ok()) throw InputError(where + "not a regular file of at most 1 MiB" + fix);
  const json j = json::parse(text.value(), nullptr, /*allow_exceptions=*/false);
  if (!j.is_object() || !j.contains("bookmarks") || !j["bookmarks"].is_array())
    throw InputError(where + "not a bookmarks file (a JSON object with a 'bookmarks' array)" + fix);
  if (j["bookmarks"].size() > kMaxBookmarks)
    throw InputError(where + "holds more than " + std::to_string(kMaxBookmarks) + " bookmarks" +
                     fix);
  for (size_t i = 0; i < j["bookmarks"].size(); ++i) {
    const json& b = j["bookmarks"][i];
    const std::string which = where + "bookmark " + std::to_string(i + 1) + ": ";
    if (!b.is_object() || !b.contains("id") || !b["id"].is_number_integer() || !b.contains("t_s") ||
        !b["t_s"].is_number() || !b.contains("label") || !b["label"].is_string() ||
        (b.contains("by") && !b["by"].is_string()))
      throw InputError(which + "needs an integer 'id', a number 't_s' and a string 'label'" + fix);
    Bookmark m;
    const int64_t id = b["id"].get<int64_t>();
    m.t_s = b["t_s"].get<double>();
    m.label = b["label"].get<std::string>();
    m.by = b.value("by", std::string());
    if (id < 1 || id > 1000000000) throw InputError(which + "'id' must be within [1, 1e9]" + fix);
    m.id = static_cast<int>(id);
    if (!(m.t_s >= 0 && m.t_s <= duration_s_ + 1e-6))
      throw InputError(which + "'t_s' " + std::to_string(m.t_s) + " is outside the recording (0-" +
                       std::to_string(duration_s_) + " s)" + fix);
    if (const std::string problem = LabelProblem(m.label); !problem.empty())
      throw InputError(which + problem + fix);
    if (m.by.size() > 128 || !Printable(m.by))
      throw InputError(which + "'by' must be printable text of at most 128 bytes" + fix);
    if (Find(m.id)) throw InputError(which + "id " + std::to_string(m.id) + " twice" + fix);
    next_id_ = std::max(next_id_, m.id + 1);
    list_.push_back(std::move(m));
  }
  SortByTime(&list_);
}

Expected<int> Bookmarks::Add(double t_s, const std::string& label, const std::string& by) {
  if (const std::string problem = LabelProblem(label); !problem.empty())
    return Error{"bad_field", problem};
  if (!(t_s >= 0 && t_s <= duration_s_ + 1e-6)) {
    char text[128];
    std::snprintf(text, sizeof(text), "a bookmark at %.3f s: the recording lasts %.3f s", t_s,
                  duration_s_);
    return Error{"bad_field", text};
  }
  if (list_.size() >= kMaxBookmarks)
    return Error{"too_many", "a recording keeps at most " + std::to_string(kMaxBookmarks) +
                                 " bookmarks: remove one first"};
  list_.push_back({next_id_, std::min(t_s, duration_s_), label, by});
  SortByTime(&list_);
  return next_id_++;
}

bool Bookmarks::Remove(int id) {
  const auto it =
      std::find_if(list_.begin(), list_.end(), [id](const Bookmark& b) { return b.id == id; });
  if (it == list_.end()) return false;
  list_.erase(it);
  return true;
}

std::optional<Bookmark> Bookmarks::Find(int id) const {
  for (const Bookmark& b : list_) {
    if (b.id == id) return b;
  }
  return std::nullopt;
}

std::optional<std::string> Bookmarks::Save() const {
  json list = json::array();
  for (const Bookmark& b : list_)
    list.push_back({{"id", b.id}, {"t_s", b.t_s}, {"label", b.label}, {"by", b.by}});
  // Labels were checked printable, but may hold invalid UTF-8: replaced, never a throw.
  const std::string text =
      json{{"bookmarks", list}}.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
  errno = 0;
  if (WriteAtomically(path_, [&text](const std::filesystem::path& tmp) {
        return WriteFileChecked(tmp, text.data(), text.size(), /*sync=*/true);
      }))
    return std::nullopt;
  return path_.string() + ": " + (errno ? std::strerror(errno) : "cannot be written");
}

}  // namespace egoexo::server
