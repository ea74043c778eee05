#include "recording_control.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace egoexo::server {
namespace {

namespace fs = std::filesystem;

CameraModel Camera() {
  CameraModel c;
  c.K = {400, 400, 320, 240, 640, 480};
  return c;
}

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / name;
  fs::remove_all(dir);
  return dir;
}

TEST(RecordingControl, StartsANewFolderPerRecordingSaysWhoAndStops) {
  const fs::path root = FreshDir("recording_control_root");
  RecordingControl control(root.string(), "test", Camera());
  EXPECT_TRUE(control.can_start());
  EXPECT_FALSE(control.Status().has_value());
  EXPECT_EQ(control.Stop().error().code, "not_recording");
  ASSERT_FALSE(control.Start("", "pilot Bo").has_value());
  const auto status = control.Status();
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(status->by, "pilot Bo");
  EXPECT_TRUE(status->writing);
  EXPECT_GE(status->elapsed_s, 0);
  EXPECT_TRUE(fs::exists(root / status->folder / "meta.json")) << status->folder;
  // One at a time: a second start names the first and who started it.
  const auto busy = control.Start("", "trainer Ana");
  ASSERT_TRUE(busy.has_value());
  EXPECT_EQ(busy->code, "busy");
  EXPECT_NE(busy->message.find("pilot Bo"), std::string::npos) << busy->message;
  const auto stopped = control.Stop();
  ASSERT_TRUE(stopped.ok());
  EXPECT_FALSE(control.Status().has_value());
  // The next one within the same second gets a folder of its own: nothing is overwritten.
  ASSERT_FALSE(control.Start("", "trainer Ana").has_value());
  EXPECT_NE(control.Status()->folder, status->folder);
  ASSERT_TRUE(control.Stop().ok());
  size_t folders = 0;
  for (const auto& entry : fs::directory_iterator(root)) folders += entry.is_directory();
  EXPECT_EQ(folders, 2u);
}

TEST(RecordingControl, AFolderThatCannotBeRecordedIntoIsAnErrorAndNoRecordingsDirIsUnsupported) {
  const fs::path full = FreshDir("recording_control_full");
  fs::create_directories(full);
  std::ofstream(full / "keep.txt") << "already here";
  RecordingControl control("", "test", Camera());
  EXPECT_FALSE(control.can_start());
  const auto error = control.Start(full.string(), "--record");
  ASSERT_TRUE(error.has_value());
  EXPECT_EQ(error->code, "io_error");
  EXPECT_NE(error->message.find("not an empty folder"), std::string::npos) << error->message;
  EXPECT_TRUE(fs::exists(full / "keep.txt"));
  EXPECT_EQ(control.Start("", "pilot Bo")->code, "unsupported");
  control.Submit(std::make_shared<SceneState>());  // nothing recording: ignored
}

}  // namespace
}  // namespace egoexo::server
