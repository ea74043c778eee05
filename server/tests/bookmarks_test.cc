#include "bookmarks.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace egoexo::server {
namespace {

std::filesystem::path TempFile(const std::string& name, const std::string& text = "") {
  const auto path = std::filesystem::temp_directory_path() / name;
  std::filesystem::remove(path);
  if (!text.empty()) std::ofstream(path) << text;
  return path;
}

std::string LoadError(const std::string& text) {
  try {
    Bookmarks b(TempFile("bookmarks_bad.json", text), 60.0);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Bookmarks, AddedOnesAreKeptByTimeSavedAndReadBack) {
  const auto path = TempFile("bookmarks_roundtrip.json");
  Bookmarks b(path, 60.0);
  EXPECT_TRUE(b.list().empty());  // no file: none
  const auto late = b.Add(42.5, "the pipeline's end", "trainer Ana");
  const auto early = b.Add(3.0, "descent", "pilot Bo");
  ASSERT_TRUE(late.ok() && early.ok());
  EXPECT_NE(late.value(), early.value());
  ASSERT_EQ(b.list().size(), 2u);
  EXPECT_EQ(b.list()[0].label, "descent");  // by time
  EXPECT_EQ(b.Find(late.value())->t_s, 42.5);
  ASSERT_FALSE(b.Save().has_value());
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".tmp"));

  Bookmarks again(path, 60.0);
  ASSERT_EQ(again.list().size(), 2u);
  EXPECT_EQ(again.list()[1].label, "the pipeline's end");
  EXPECT_EQ(again.list()[1].by, "trainer Ana");
  // New ids continue after the file's: a removed id is never reused for another bookmark.
  EXPECT_TRUE(again.Remove(late.value()));
  EXPECT_FALSE(again.Remove(late.value()));
  const auto next = again.Add(10, "next", "");
  ASSERT_TRUE(next.ok());
  EXPECT_GT(next.value(), late.value());
}

TEST(Bookmarks, BadRequestsAreErrorsAndTheListHasALimit) {
  Bookmarks b(TempFile("bookmarks_limits.json"), 60.0);
  EXPECT_EQ(b.Add(1, "", "").error().code, "bad_field");
  EXPECT_NE(b.Add(1, std::string(65, 'x'), "").error().message.find("at most 64"),
            std::string::npos);
  EXPECT_NE(b.Add(1, "two\nlines", "").error().message.find("printable"), std::string::npos);
  EXPECT_NE(b.Add(61, "after the end", "").error().message.find("lasts 60.000 s"),
            std::string::npos);
  EXPECT_EQ(b.Add(0, "ünïcode is fine", "").ok(), true);
  for (size_t i = 1; i < Bookmarks::kMaxBookmarks; ++i) ASSERT_TRUE(b.Add(1, "x", "").ok());
  EXPECT_EQ(b.Add(1, "one too many", "").error().code, "too_many");
}

TEST(Bookmarks, ABadFileIsRefusedWithItsProblemAndNotOverwritten) {
  EXPECT_NE(LoadError("not json").find("not a bookmarks file"), std::string::npos);
  EXPECT_NE(LoadError(R"({"bookmarks": [{"id": 1, "t_s": 99, "label": "x"}]})")
                .find("outside the recording"),
            std::string::npos);
  EXPECT_NE(LoadError(R"({"bookmarks": [{"id": 1, "t_s": 1}]})").find("'label'"),
            std::string::npos);
  EXPECT_NE(LoadError(R"({"bookmarks": [{"id": 1, "t_s": 1, "label": "a"},
                                        {"id": 1, "t_s": 2, "label": "b"}]})")
                .find("id 1 twice"),
            std::string::npos);
  EXPECT_NE(LoadError(R"({"bookmarks": [{"id": 0, "t_s": 1, "label": "a"}]})").find("'id'"),
            std::string::npos);
  const std::string message = LoadError("[]");
  EXPECT_NE(message.find("bookmarks_bad.json"), std::string::npos) << message;
  EXPECT_NE(message.find("not overwritten"), std::string::npos) << message;
}

TEST(Bookmarks, AnUnwritableFolderIsAProblemNamingTheFileNotAThrow) {
  Bookmarks b("/proc/no/such/folder/bookmarks.json", 60.0);
  ASSERT_TRUE(b.Add(1, "kept in memory", "").ok());
  const auto problem = b.Save();
  ASSERT_TRUE(problem.has_value());
  EXPECT_NE(problem->find("/proc/no/such/folder/bookmarks.json"), std::string::npos) << *problem;
}

}  // namespace
}  // namespace egoexo::server
