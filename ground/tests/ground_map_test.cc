#include "egoexo/ground/ground_map.h"

#include <gtest/gtest.h>

#include "egoexo/ground/ground_fusion.h"
#include "test_scene.h"

namespace egoexo::ground {
namespace {

using namespace testing;

GroundPatch FlatPatch(const Isometry3& T, double z) {
  const auto points = VisibleSurfacePoints(T, 300, [z](double, double) { return z; });
  const Plane plane{Eigen::Vector3d::UnitZ(), -z};
  auto patch = BuildPatch(plane, T, points, TestProject(), TestImage(), PatchOptions{});
  EXPECT_TRUE(patch);
  return *patch;
}

cv::Mat Uniform(uint8_t b, uint8_t g, uint8_t r) {
  return cv::Mat(480, 640, CV_8UC3, cv::Scalar(b, g, r));
}

// One patch's cells drawn at once (min_samples 1), to test the fusion of a single patch.
FusionOptions OnePatchDraws() {
  FusionOptions o;
  o.min_samples = 1;
  return o;
}

TEST(GroundMap, FusesAPatchIntoDrawnCellsAndTexturedTiles) {
  GroundMap map(OnePatchDraws());
  map.SetFrame(Isometry3::Identity());
  const Isometry3 T = TestCamera();
  const IntegrateStats s = map.Integrate(FlatPatch(T, 0.0), Uniform(0, 0, 200), T, TestProject());
  EXPECT_GT(s.cells_updated, 500);
  EXPECT_GT(s.texels_updated, 4 * 500);
  // In view, 2 m ahead: drawn at height 0; behind the camera: never seen.
  ASSERT_TRUE(map.HeightAt(2.0, 0.0));
  EXPECT_NEAR(*map.HeightAt(2.0, 0.0), 0.0, 1e-6);
  EXPECT_FALSE(map.HeightAt(-2.0, 0.0));
  const auto changed = map.TakeChangedTiles();
  ASSERT_FALSE(changed.empty());
  EXPECT_TRUE(map.TakeChangedTiles().empty());  // taken
  int textured = 0;
  for (const TileKey& key : changed) {
    const auto mesh = map.BuildTileMesh(key);
    if (!mesh) continue;
    ++textured;
    ASSERT_TRUE(mesh->texture);
    EXPECT_EQ(mesh->uvs.size(), mesh->positions.size());
    EXPECT_EQ(mesh->normals.size(), mesh->positions.size());
    for (const auto& n : mesh->normals) EXPECT_GT(n.z(), 0.99f);  // flat, facing up
    // Red, as the frame was (RGB order in the texture).
    const auto& rgb = mesh->texture->rgb;
    EXPECT_NEAR(rgb[0], 200, 2);
    EXPECT_NEAR(rgb[1], 0, 2);
  }
  EXPECT_GT(textured, 2);
}

TEST(GroundMap, ByDefaultACellIsDrawnOnlyOnceASecondPatchConfirmsIt) {
  GroundMap map(FusionOptions{});
  ASSERT_EQ(FusionOptions{}.min_samples, 2);
  map.SetFrame(Isometry3::Identity());
  const Isometry3 A = TestCamera(0, 0), B = TestCamera(0.5, 0);
  map.Integrate(FlatPatch(A, 0.0), Uniform(50, 50, 50), A, TestProject());
  EXPECT_FALSE(map.HeightAt(2.5, 0.0));  // one keyframe's heights: not drawn yet
  int drawn = 0;
  for (const auto& cell : map.Cells()) drawn += cell.drawn;
  EXPECT_EQ(drawn, 0);
  map.Integrate(FlatPatch(B, 0.0), Uniform(50, 50, 50), B, TestProject());
  ASSERT_TRUE(map.HeightAt(2.5, 0.0));  // seen by both
  EXPECT_NEAR(*map.HeightAt(2.5, 0.0), 0.0, 1e-6);
  int only_one = 0;
  for (const auto& cell : map.Cells()) only_one += !cell.drawn;
  EXPECT_GT(only_one, 100);  // where only A or only B saw it
}

TEST(GroundMap, AgreeingPatchesAverageAndDisagreeingOnesLeaveHoles) {
  GroundMap map(OnePatchDraws());
  map.SetFrame(Isometry3::Identity());
  const Isometry3 A = TestCamera(0, 0), B = TestCamera(0.5, 0);
  map.Integrate(FlatPatch(A, 0.0), Uniform(50, 50, 50), A, TestProject());
  map.Integrate(FlatPatch(B, 0.01), Uniform(50, 50, 50), B, TestProject());
  ASSERT_TRUE(map.HeightAt(2.5, 0.0));
  EXPECT_GT(*map.HeightAt(2.5, 0.0), 0.0);  // between the two
  EXPECT_LT(*map.HeightAt(2.5, 0.0), 0.01);
  // Something 0.3 u higher seen over the same area (a passing object, a bad plane): a hole.
  const Isometry3 C = TestCamera(0.25, 0, 1.8);
  map.Integrate(FlatPatch(C, 0.3), Uniform(50, 50, 50), C, TestProject());
  EXPECT_FALSE(map.HeightAt(2.5, 0.0));
  int holes = 0, drawn = 0;
  for (const auto& cell : map.Cells()) (cell.drawn ? drawn : holes)++;
  EXPECT_GT(holes, 100);
  EXPECT_GT(drawn, 100);  // where only A or B saw it
}

TEST(GroundMap, OnlyTouchedTilesChangeAndMemoryFollowsArea) {
  GroundMap map(FusionOptions{});
  map.SetFrame(Isometry3::Identity());
  const Isometry3 A = TestCamera(0, 0);
  map.Integrate(FlatPatch(A, 0.0), Uniform(50, 50, 50), A, TestProject());
  const auto first = map.TakeChangedTiles();
  const size_t tiles = map.num_tiles();
  const size_t bytes = map.memory_bytes();
  for (int i = 0; i < 10; ++i)
    map.Integrate(FlatPatch(A, 0.0), Uniform(50, 50, 50), A, TestProject());
  EXPECT_EQ(map.num_tiles(), tiles);  // same area seen again: no growth
  EXPECT_EQ(map.memory_bytes(), bytes);
  map.TakeChangedTiles();
  // Far away: only the new area's tiles change.
  const Isometry3 F = TestCamera(40, 40);
  map.Integrate(FlatPatch(F, 0.0), Uniform(50, 50, 50), F, TestProject());
  const auto changed = map.TakeChangedTiles();
  ASSERT_FALSE(changed.empty());
  for (const TileKey& k : changed) {
    for (const TileKey& old : first) EXPECT_FALSE(k == old);
  }
  EXPECT_GT(map.num_tiles(), tiles);
}

TEST(GroundFusion, FlatFloorFromTruePointsGivesThePlaneAltitudeAndMetrics) {
  GroundFusion fusion(GroundOptions{}, TestProject(), TestImage());
  std::vector<FrameMetrics> metrics;
  for (int k = 0; k < 5; ++k) {
    const Isometry3 T = TestCamera(0.3 * k, 0);
    GroundInput in;
    in.frame_index = k;
    in.image_bgr = Uniform(40, 80, 120);
    in.T_world_cam = T;
    // Floor points, and wall points at x = 5 (on the ground side of the horizon too).
    uint64_t id = 0;
    for (const auto& p : VisibleSurfacePoints(
             T, 300, [](double, double) { return 0.0; }, k + 1))
      in.points.push_back({id++, p, 3});
    for (int i = 0; i < 200; ++i)
      in.points.push_back({id++, Eigen::Vector3d(5, -1 + 0.01 * i, 0.5 + 0.004 * i), 3});
    metrics.push_back(fusion.Process(in));
  }
  for (const FrameMetrics& m : metrics) {
    ASSERT_TRUE(m.success);
    EXPECT_LT(AngleDeg(m.plane.n, Eigen::Vector3d::UnitZ()), 0.1);
    EXPECT_NEAR(m.altitude_u, 1.5, 1e-6);
    EXPECT_GT(m.inlier_fraction, 0.5);
    EXPECT_LT(m.rmse_u, 1e-6);
    EXPECT_GT(m.patch_triangles, 0);
  }
  EXPECT_NEAR(metrics[1].normal_drift_deg, 0, 0.1);
  const auto snap = fusion.Snapshot();
  EXPECT_GT(snap->tiles.size(), 3u);
  EXPECT_GT(snap->version, 0u);
  EXPECT_NEAR(fusion.AltitudeAt(Eigen::Vector3d(2, 0, 1.5)), 1.5, 1e-5);
  EXPECT_DOUBLE_EQ(snap->summary.success_rate, 1.0);
  // Rows for the CSV.
  EXPECT_NE(MetricsCsvRow(metrics[0]).find(",1,"), std::string::npos);
}

// A new SLAM map is a new world frame: the ground starts again there (and only there).
TEST(GroundFusion, ANewSlamMapRestartsTheGround) {
  GroundFusion fusion(GroundOptions{}, TestProject(), TestImage());
  const auto input = [](uint32_t map_id, const Isometry3& T_world_map, uint64_t index) {
    GroundInput in;
    in.frame_index = index;
    in.map_id = map_id;
    in.image_bgr = Uniform(40, 80, 120);
    const Isometry3 T = TestCamera(0.3 * index, 0);
    in.T_world_cam = T_world_map * T;  // the same scene expressed in this map's frame
    uint64_t id = 0;
    for (const auto& p : VisibleSurfacePoints(T, 300, [](double, double) { return 0.0; }))
      in.points.push_back({id++, T_world_map * p, 3});
    return in;
  };
  ASSERT_TRUE(fusion.Process(input(0, Isometry3::Identity(), 0)).success);
  ASSERT_TRUE(fusion.Process(input(0, Isometry3::Identity(), 1)).success);
  const size_t tiles0 = fusion.Snapshot()->tiles.size();
  // Map 1 is rotated 90 deg about x: its "up" is world -y. Without the restart, its points would
  // all lie off the old horizon and no plane would be found.
  Isometry3 R = Isometry3::Identity();
  R.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const FrameMetrics m = fusion.Process(input(1, R, 2));
  EXPECT_TRUE(m.new_map);
  ASSERT_TRUE(m.success);
  EXPECT_LT(AngleDeg(m.plane.n, R.linear() * Eigen::Vector3d::UnitZ()), 0.1);
  EXPECT_TRUE(std::isnan(m.normal_drift_deg));         // no previous plane in this map
  EXPECT_LE(fusion.Snapshot()->tiles.size(), tiles0);  // map 0's tiles are gone
  EXPECT_EQ(fusion.history().size(), 3u);              // the metrics are kept
}

}  // namespace
}  // namespace egoexo::ground
