#include "egoexo/common/files.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

namespace egoexo {
namespace {

namespace fs = std::filesystem;

TEST(FileInside, OnlyRegularFilesThatStayInTheFolder) {
  const fs::path dir = fs::temp_directory_path() / ("egoexo_files_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "sub");
  std::ofstream(dir / "sub" / "a.txt") << "a";
  std::ofstream(dir.string() + "_out.txt") << "out";
  fs::create_symlink(dir / "sub" / "a.txt", dir / "in.txt");
  fs::create_symlink(dir.string() + "_out.txt", dir / "out.txt");
  fs::create_symlink("/dev/null", dir / "null.txt");
  const auto code = [&](const std::string& rel) {
    const auto r = FileInside(dir, rel);
    return r.ok() ? std::string("ok") : r.error().code;
  };
  EXPECT_EQ(code("sub/a.txt"), "ok");
  EXPECT_EQ(FileInside(dir, "sub/a.txt").value(), dir / "sub" / "a.txt");
  EXPECT_EQ(code("in.txt"), "ok");  // a symlink within the folder
  EXPECT_EQ(code("out.txt"), "outside_folder");
  EXPECT_EQ(code("/etc/passwd"), "outside_folder");
  EXPECT_EQ(code("sub/../sub/a.txt"), "outside_folder");  // no "..", even one that comes back
  EXPECT_EQ(code("null.txt"), "not_a_file");
  EXPECT_EQ(code("sub"), "not_a_file");
  EXPECT_EQ(code("none.txt"), "missing");
  EXPECT_EQ(code(""), "missing");
  fs::remove_all(dir);
  fs::remove(dir.string() + "_out.txt");
}

}  // namespace
}  // namespace egoexo
