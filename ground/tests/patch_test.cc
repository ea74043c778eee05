#include "egoexo/ground/patch.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "egoexo/common/error.h"
#include "test_scene.h"

namespace egoexo::ground {
namespace {

using namespace testing;

const Plane kFloor{Eigen::Vector3d::UnitZ(), 0.0};

TEST(BuildPatch, LinearTerrainIsInterpolatedExactlyInsideTheHull) {
  const Isometry3 T = TestCamera();
  // A gentle slope along y: linear, so linear interpolation reproduces it exactly.
  const auto height = [](double, double y) { return 0.05 * y; };
  const auto points = VisibleSurfacePoints(T, 400, height);
  PatchOptions options;
  const auto patch = BuildPatch(kFloor, T, points, TestProject(), TestImage(), options);
  ASSERT_TRUE(patch);
  EXPECT_GT(patch->triangles.size(), 1000u);
  EXPECT_LE(static_cast<int>(patch->triangles.size()), options.max_triangles);
  const Isometry3 T_cam_world = T.inverse();
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (const auto& p : points) {
    lo = lo.cwiseMin(p.head<2>());
    hi = hi.cwiseMax(p.head<2>());
  }
  for (const Eigen::Vector3i& t : patch->triangles) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d q = patch->VertexWorld(t[k]);
      EXPECT_NEAR(q.z(), height(q.x(), q.y()), 1e-5);
      EXPECT_TRUE(q.x() >= lo.x() - 1e-9 && q.x() <= hi.x() + 1e-9);  // inside the hull's box
      const Eigen::Vector3d p_cam = T_cam_world * q;
      ASSERT_GT(p_cam.z(), 0);
      EXPECT_TRUE(TestImage().Contains(TestProject()(p_cam)));
    }
  }
  // The anchor is the camera's foot on the plane; the basis is orthonormal with n up.
  EXPECT_NEAR((patch->x0_world - Eigen::Vector3d(0, 0, 0)).norm(), 0, 1e-9);
  EXPECT_NEAR(patch->e_u.dot(patch->e_v), 0, 1e-12);
  EXPECT_NEAR(patch->e_u.cross(patch->e_v).dot(patch->n), 1, 1e-12);
}

TEST(BuildPatch, RespectsTheTriangleCapByCoarsening) {
  const Isometry3 T = TestCamera();
  const auto points = VisibleSurfacePoints(T, 300, [](double, double) { return 0.0; });
  PatchOptions options;
  options.max_triangles = 500;
  const auto patch = BuildPatch(kFloor, T, points, TestProject(), TestImage(), options);
  ASSERT_TRUE(patch);
  EXPECT_LE(patch->triangles.size(), 500u);
  EXPECT_GT(patch->cell_u, options.cell_u);
}

TEST(BuildPatch, TheOptionalOutlierFilterRemovesASpike) {
  const Isometry3 T = TestCamera();
  auto points = VisibleSurfacePoints(T, 400, [](double, double) { return 0.0; });
  // Small noise everywhere (a robust scale to measure against), one badly triangulated point.
  for (size_t i = 0; i < points.size(); ++i) points[i].z() = 0.002 * ((i * 7919) % 11 - 5.0) / 5;
  points[200].z() = 0.15;
  PatchOptions options;
  const auto max_height = [&](const GroundPatch& p) {
    float m = 0;
    for (const auto& t : p.triangles)
      for (int k = 0; k < 3; ++k) m = std::max(m, p.h[t[k]]);
    return m;
  };
  const auto kept = BuildPatch(kFloor, T, points, TestProject(), TestImage(), options);
  ASSERT_TRUE(kept);
  EXPECT_GT(max_height(*kept), 0.1f);  // off by default: the spike is interpolated (the paper)
  options.outlier_mads = 3;
  const auto filtered = BuildPatch(kFloor, T, points, TestProject(), TestImage(), options);
  ASSERT_TRUE(filtered);
  EXPECT_LT(max_height(*filtered), 0.01f);
}

TEST(GroundOptions, SetByNameWithClearErrors) {
  GroundOptions o;
  SetOption(&o, "plane.inlier_threshold_u", "0.05");
  SetOption(&o, "fusion.tile_cells", "16");
  EXPECT_DOUBLE_EQ(o.plane.inlier_threshold_u, 0.05);
  EXPECT_EQ(o.fusion.tile_cells, 16);
  EXPECT_THROW(SetOption(&o, "plane.tau", "1"), InputError);
  try {
    SetOption(&o, "plane.tau", "1");
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("plane.inlier_threshold_u"), std::string::npos);
  }
  EXPECT_THROW(SetOption(&o, "fusion.tile_cells", "3.5"), InputError);
  EXPECT_THROW(SetOption(&o, "fusion.cell_u", "wide"), InputError);
  o.fusion.cell_u = -1;
  EXPECT_THROW(o.Check(), InputError);
  EXPECT_EQ(OptionNames().size(), 20u);
  o.fusion.cell_u = 0.04;
  o.fusion.texels_per_cell = 3;  // odd: the texture would start between texels
  EXPECT_THROW(o.Check(), InputError);
}

TEST(BuildPatch, NeedsPointsThatSpanAnArea) {
  const Isometry3 T = TestCamera();
  std::vector<Eigen::Vector3d> line;
  for (int i = 0; i < 50; ++i) line.emplace_back(1.0 + 0.02 * i, 0, 0);
  EXPECT_FALSE(BuildPatch(kFloor, T, line, TestProject(), TestImage(), PatchOptions{}));
  EXPECT_FALSE(BuildPatch(kFloor, T, {}, TestProject(), TestImage(), PatchOptions{}));
}

// Real SLAM samples on which OpenCV's Delaunay point location failed (it threw: the exception
// ended egoexo-ground, and the server's ground worker skipped the keyframe). The camera here puts
// the patch frame on the world axes, so the samples go in as they were.
TEST(BuildPatch, SurvivesSamplesThatOpenCvsDelaunayCannotLocate) {
  const char* src = std::getenv("EGOEXO_SOURCE_DIR");
  const std::string path =
      std::string(src ? src : ".") + "/ground/tests/data/subdiv_locate_failure.txt";
  std::ifstream in(path);
  ASSERT_TRUE(in) << "cannot read " << path;
  std::vector<Eigen::Vector3d> points;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream row(line);
    Eigen::Vector3d p;
    ASSERT_TRUE(row >> p.x() >> p.y() >> p.z()) << line;
    points.push_back(p);
  }
  ASSERT_EQ(points.size(), 409u);
  const Isometry3 T = TestCamera();
  PatchOptions options;
  options.outlier_mads = 0;  // every sample reaches the triangulation
  std::optional<GroundPatch> patch;
  ASSERT_NO_THROW(patch = BuildPatch(kFloor, T, points, TestProject(), TestImage(), options));
  ASSERT_TRUE(patch);
  EXPECT_NEAR((patch->x0_world - Eigen::Vector3d::Zero()).norm(), 0, 1e-12);
  EXPECT_NEAR((patch->e_u - Eigen::Vector3d::UnitX()).norm(), 0, 1e-12);
  EXPECT_GT(patch->triangles.size(), 100u);
}

}  // namespace
}  // namespace egoexo::ground
