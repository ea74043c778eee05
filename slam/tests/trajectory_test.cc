#include "egoexo/slam/trajectory.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace egoexo::slam {
namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("egoexo_" + name)).string();
}

TEST(TumTrajectory, RoundTripsPoses) {
  std::vector<StampedPose> poses(2);
  poses[0].t_s = 1.5;
  poses[1].t_s = 1.6;
  poses[1].T_world_cam.linear() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  poses[1].T_world_cam.translation() = Eigen::Vector3d(0.1, -2, 3);
  const std::string path = TempPath("roundtrip.txt");
  WriteTumTrajectory(path, poses);
  const auto read = ReadTumTrajectory(path);
  ASSERT_EQ(read.size(), 2u);
  EXPECT_DOUBLE_EQ(read[1].t_s, 1.6);
  EXPECT_TRUE(read[1].T_world_cam.isApprox(poses[1].T_world_cam, 1e-8));
}

TEST(TumTrajectory, ReadsNanosecondTimesAsOrbSlam3WritesThemForEuroc) {
  // SaveTrajectoryEuRoC: fixed, 6 decimals of 1e9 t, then the camera's position and quaternion.
  const std::string path = TempPath("nanoseconds.txt");
  std::ofstream(path) << "1403636579763555584.000000 0.1 0.2 0.3 0 0 0 1\n"
                         "1403636579813555456.000000 0.2 0.2 0.3 0 0 0 1\n";
  const auto read = ReadTumTrajectory(path);
  ASSERT_EQ(read.size(), 2u);
  EXPECT_NEAR(read[0].t_s, 1403636579.763555584, 1e-6);
  EXPECT_NEAR(read[1].t_s - read[0].t_s, 0.05, 1e-6);
  // Seconds stay seconds, however late (a Unix time, or a long dive counted from 0).
  std::ofstream(path, std::ios::trunc) << "1403636579.763555 0 0 0 0 0 0 1\n";
  EXPECT_DOUBLE_EQ(ReadTumTrajectory(path)[0].t_s, 1403636579.763555);
}

TEST(TumTrajectory, ReadsTheSharedEurocGroundTruth) {
  // The shared data sits beside the checkout (../shared/data, see its README).
  const char* source = std::getenv("EGOEXO_SOURCE_DIR");
  ASSERT_NE(source, nullptr) << "EGOEXO_SOURCE_DIR is set by ctest";
  const std::filesystem::path root = std::filesystem::path(source) / ".." / "shared" / "data" /
                                     "euroc-v101-micro" / "gt_orbslam3_left_cam";
  ASSERT_TRUE(std::filesystem::exists(root)) << "missing test data " << root;
  const auto poses = ReadTumTrajectory((root / "micro_subset_tum.txt").string());
  EXPECT_GT(poses.size(), 50u);
}

TEST(TumTrajectory, NamesTheFileAndLineOfBadInput) {
  const std::string path = TempPath("bad.txt");
  std::ofstream(path) << "# header\n1.0 0 0 0 0 0 0 1\n2.0 0 0 zero 0 0 0 1\n";
  try {
    ReadTumTrajectory(path);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ":3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadTumTrajectory(TempPath("does_not_exist.txt")), InputError);
}

}  // namespace
}  // namespace egoexo::slam
