#include "egoexo/slam/external_poses.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace egoexo::slam {
namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("egoexo_external_" + name)).string();
}

std::string WriteText(const std::string& name, const std::string& text) {
  const std::string path = TempPath(name);
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

template <typename T>
void Append(std::string* bytes, T value) {
  char raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));  // little-endian host, as the reader assumes
  bytes->append(raw, sizeof(T));
}

std::string WriteTrajectory() {
  std::vector<StampedPose> poses(3);
  for (int i = 0; i < 3; ++i) {
    poses[i].t_s = 10.0 + 0.1 * i;
    poses[i].T_world_cam.translation() = Eigen::Vector3d(i, 2.0 * i, -1.0);
  }
  const std::string path = TempPath("trajectory.txt");
  WriteTumTrajectory(path, poses);
  return path;
}

TEST(ExternalPoses, LooksUpTheNearestPoseWithinMaxDt) {
  const auto poses = ExternalPoses::Load(WriteTrajectory());
  ASSERT_EQ(poses.poses().size(), 3u);
  EXPECT_TRUE(poses.points_world().empty());
  const auto at = [&](double t_s, double max_dt_s) { return poses.PoseAt(t_s, max_dt_s); };
  ASSERT_TRUE(at(10.0, 0.001).has_value());
  EXPECT_DOUBLE_EQ(at(10.0, 0.001)->translation().x(), 0);
  EXPECT_DOUBLE_EQ(at(10.14, 0.05)->translation().x(), 1);  // nearer 10.1
  EXPECT_DOUBLE_EQ(at(10.16, 0.05)->translation().x(), 2);  // nearer 10.2
  EXPECT_DOUBLE_EQ(at(10.23, 0.05)->translation().y(), 4);  // after the last, within max_dt
  EXPECT_DOUBLE_EQ(at(9.98, 0.05)->translation().x(), 0);   // before the first, within max_dt
  EXPECT_FALSE(at(10.05, 0.01).has_value());                // between poses, too far from both
  EXPECT_FALSE(at(9.0, 0.5).has_value());                   // before the trajectory
  EXPECT_FALSE(at(11.0, 0.5).has_value());                  // after the trajectory
}

TEST(ExternalPoses, ReadsAsciiPlyIgnoringOtherPropertiesAndElements) {
  const std::string ply = WriteText("ascii.ply",
                                    "ply\r\n"
                                    "format ascii 1.0\r\n"
                                    "comment written by a test\r\n"
                                    "element vertex 3\r\n"
                                    "property float x\r\n"
                                    "property float y\r\n"
                                    "property float z\r\n"
                                    "property uchar red\r\n"
                                    "property list uchar int observations\r\n"
                                    "element face 1\r\n"
                                    "property list uchar int vertex_indices\r\n"
                                    "end_header\r\n"
                                    "1 2 3 255 2 7 8\r\n"
                                    "-1.5 0.25 1e3 0 0\r\n"
                                    "0 0 0 128 1 4\r\n"
                                    "3 0 1 2\r\n");
  const auto poses = ExternalPoses::Load(WriteTrajectory(), ply);
  ASSERT_EQ(poses.points_world().size(), 3u);
  EXPECT_EQ(poses.points_world()[0], Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(poses.points_world()[1], Eigen::Vector3d(-1.5, 0.25, 1000));
  EXPECT_EQ(poses.points_world()[2], Eigen::Vector3d(0, 0, 0));
}

TEST(ExternalPoses, ReadsBinaryLittleEndianPlyOfFloatsAndDoubles) {
  // A camera element before the vertices, doubles for x y z, an extra float property.
  std::string header =
      "ply\n"
      "format binary_little_endian 1.0\n"
      "element camera 1\n"
      "property int id\n"
      "property list uchar float values\n"
      "element vertex 2\n"
      "property double x\n"
      "property double y\n"
      "property float confidence\n"
      "property double z\n"
      "end_header\n";
  std::string body;
  Append<int32_t>(&body, 7);
  Append<uint8_t>(&body, 2);
  Append<float>(&body, 1.f);
  Append<float>(&body, 2.f);
  const double xyz[2][3] = {{0.1, -0.2, 12.5}, {1e-3, 4.0, -7.25}};
  for (const auto& p : xyz) {
    Append<double>(&body, p[0]);
    Append<double>(&body, p[1]);
    Append<float>(&body, 0.9f);
    Append<double>(&body, p[2]);
  }
  const auto points = ReadPlyPoints(WriteText("binary_double.ply", header + body));
  ASSERT_EQ(points.size(), 2u);
  EXPECT_EQ(points[0], Eigen::Vector3d(0.1, -0.2, 12.5));
  EXPECT_EQ(points[1], Eigen::Vector3d(1e-3, 4.0, -7.25));

  std::string float_body;
  Append<float>(&float_body, 1.5f);
  Append<float>(&float_body, -2.f);
  Append<float>(&float_body, 3.25f);
  const auto float_points = ReadPlyPoints(
      WriteText("binary_float.ply",
                "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float32 x\n"
                "property float32 y\nproperty float32 z\nend_header\n" +
                    float_body));
  ASSERT_EQ(float_points.size(), 1u);
  EXPECT_EQ(float_points[0], Eigen::Vector3d(1.5, -2, 3.25));
}

void ExpectPlyError(const std::string& name, const std::string& text,
                    const std::string& must_mention) {
  const std::string path = WriteText(name, text);
  try {
    ReadPlyPoints(path);
    ADD_FAILURE() << "expected InputError for " << name;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(must_mention), std::string::npos) << e.what();
  }
}

TEST(ExternalPoses, MalformedPlyThrowsNamingTheFile) {
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  ExpectPlyError("not_ply.ply", "solid cube\nfacet normal 0 0 1\n", "PLY");
  ExpectPlyError("big_endian.ply",
                 "ply\nformat binary_big_endian 1.0\nelement vertex 1\n" + xyz + "end_header\n",
                 "binary_big_endian");
  ExpectPlyError("no_end.ply", "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz, "end_header");
  ExpectPlyError("no_z.ply",
                 "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                 "property float y\nend_header\n1 2\n",
                 "x, y, z");
  ExpectPlyError("int_xyz.ply",
                 "ply\nformat ascii 1.0\nelement vertex 1\nproperty int x\nproperty int y\n"
                 "property int z\nend_header\n1 2 3\n",
                 "float or double");
  ExpectPlyError("short_ascii.ply",
                 "ply\nformat ascii 1.0\nelement vertex 2\n" + xyz + "end_header\n1 2 3\n",
                 "1 of 2");
  ExpectPlyError("bad_number.ply",
                 "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz + "end_header\n1 two 3\n",
                 "line");
  ExpectPlyError("truncated_binary.ply",
                 "ply\nformat binary_little_endian 1.0\nelement vertex 1000\n" + xyz +
                     "end_header\n" + std::string(20, '\0'),
                 "more than the file holds");
  ExpectPlyError("bad_type.ply",
                 "ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n1\n",
                 "header line 4");
  EXPECT_THROW(ExternalPoses::Load(WriteTrajectory(), TempPath("no_such.ply")), InputError);
  EXPECT_THROW(ExternalPoses::Load(TempPath("no_such_trajectory.txt")), InputError);
  EXPECT_THROW(ExternalPoses::Load(WriteText("empty_trajectory.txt", "# nothing\n")), InputError);
}

}  // namespace
}  // namespace egoexo::slam
