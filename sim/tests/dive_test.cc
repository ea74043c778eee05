#include "egoexo/sim/dive.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "egoexo/common/error.h"
#include "egoexo/sim/output.h"

namespace egoexo::sim {
namespace {

DiveOptions SmallDive(const std::string& path = "lawnmower") {
  DiveOptions o;
  o.path = path;
  o.world.seabed.texture_px = 1024;
  o.camera.width = 320;
  o.camera.height = 240;
  return o;
}

DiveOptions GeometryOnly(DiveOptions o) {
  o.image.lamps = false;
  o.image.water = false;
  o.image.vignetting = false;
  o.image.noise = false;
  return o;
}

// A world point projected with the true pose and intrinsics (and distortion) lands where the
// renderer drew a marker at that point: within 0.5 px, for several frames and paths.
void CheckMarkerProjection(DiveOptions options, const RadTanDistortion& distortion) {
  options.camera.distortion = distortion;
  DiveSimulator sim(GeometryOnly(options));
  for (int frame : {0, 45, 120}) {
    const DiveFrame pose = sim.Pose(frame);
    // A point in front of the camera, off-axis, in free water: pulled toward the camera until
    // nothing (seabed, rock, pipe, wall) is between them.
    Eigen::Vector3d p_cam(0.35, 0.2, 2.5);
    const Eigen::Vector3f eye = pose.T_world_cam.translation().cast<float>();
    const Eigen::Vector3f ray = (pose.T_world_cam.linear() * p_cam).cast<float>();
    const auto hit = sim.renderer().Intersect(eye, ray);
    if (hit && *hit < p_cam.norm() + 0.1) p_cam *= 0.7 * *hit / p_cam.norm();
    const Eigen::Vector3d p_world = pose.T_world_cam * p_cam;
    DiveSimulator with_marker(GeometryOnly(options));
    Material glow;
    glow.albedo = {1, 0, 1};
    glow.emission = 1.0f;  // flat colour: a symmetric blob whose centroid is its centre
    Isometry3 T = Isometry3::Identity();
    T.translation() = p_world;
    with_marker.AddMesh(std::make_shared<const Mesh>(MakeSphere(0.02f, 48, glow)), T);
    const DiveFrame plain = sim.Render(frame);
    const DiveFrame marked = with_marker.Render(frame);
    const auto centroid = ChangedPixelCentroid(marked.image, plain.image, 60);
    ASSERT_TRUE(centroid.has_value()) << "marker not drawn in frame " << frame;
    const Eigen::Vector2d expected = sim.camera().Project(p_cam);
    EXPECT_LT((*centroid - expected).norm(), 0.5)
        << "frame " << frame << ": drawn at " << centroid->transpose() << ", projects to "
        << expected.transpose();
  }
}

TEST(DiveSimulator, MarkerLandsWhereThePinholeModelProjectsIt) {
  CheckMarkerProjection(SmallDive(), {});
}

TEST(DiveSimulator, MarkerLandsWhereTheDistortedModelProjectsIt) {
  CheckMarkerProjection(SmallDive("cave"), {-0.30, 0.09, 0.001, -0.0008, 0.0});
}

TEST(DiveSimulator, AltitudeMatchesARayCastStraightDown) {
  DiveOptions o = SmallDive();
  o.world.pipeline = false;  // the survey flies right over it: the ray would stop on the pipe
  DiveSimulator sim(o);
  for (int frame : {0, 100, 500, 1500}) {
    const DiveFrame f = sim.Pose(frame);
    const auto hit = sim.renderer().Intersect(f.T_world_cam.translation().cast<float>(),
                                              -Eigen::Vector3f::UnitZ());
    ASSERT_TRUE(hit.has_value());
    EXPECT_NEAR(*hit, f.altitude_m, 2e-4) << "frame " << frame;  // float ray vs double grid
    EXPECT_GT(f.altitude_m, 0.3);
  }
}

TEST(DiveSimulator, SameSeedGivesByteIdenticalFrames) {
  DiveSimulator a(SmallDive()), b(SmallDive());
  DiveOptions other = SmallDive();
  other.world.seabed.seed = 8;
  DiveSimulator c(other);
  const DiveFrame fa = a.Render(30), fb = b.Render(30), fc = c.Render(30);
  EXPECT_EQ(fa.image.rgb, fb.image.rgb);
  EXPECT_NE(fa.image.rgb, fc.image.rgb);
  // Noise differs from frame to frame (not a fixed pattern).
  EXPECT_NE(a.Render(31).image.rgb, fa.image.rgb);
}

TEST(DiveSimulator, EveryPathMovesAtRealisticSpeedsAndStaysAboveTheFloor) {
  for (const std::string& name : PathNames()) {
    DiveSimulator sim(SmallDive(name));
    const double fps = sim.options().camera.fps;
    double max_speed = 0;
    for (int k = 0; k + 1 < 600; ++k) {
      const DiveFrame a = sim.Pose(k), b = sim.Pose(k + 1);
      max_speed = std::max(
          max_speed, (b.T_world_body.translation() - a.T_world_body.translation()).norm() * fps);
      ASSERT_GT(a.altitude_m, 0.05) << name << " frame " << k;
      ASSERT_NEAR(a.T_world_cam.linear().determinant(), 1.0, 1e-9);
    }
    EXPECT_LE(max_speed, 0.5 + 1e-6) << name;
    if (name != "hover") {
      EXPECT_GE(max_speed, 0.2) << name;
    }
  }
}

TEST(DiveSimulator, CavePathHasPitchAndRoll) {
  DiveSimulator sim(SmallDive("cave"));
  double max_roll = 0, max_pitch = 0;
  for (int k = 0; k < 900; k += 10) {
    const Eigen::Matrix3d R = sim.Pose(k).T_world_body.linear();
    max_pitch = std::max(max_pitch, std::abs(std::asin(R(2, 0))));  // body x's z component
    max_roll = std::max(max_roll, std::abs(std::asin(R(2, 1))));    // body y's z component
  }
  EXPECT_GT(max_pitch * 180 / M_PI, 5);
  EXPECT_GT(max_roll * 180 / M_PI, 5);
}

TEST(DiveSimulator, DiveEndsCloseToTheFloor) {
  DiveSimulator sim(SmallDive("dive"));
  const DiveFrame start = sim.Pose(0);
  const DiveFrame end =
      sim.Pose(static_cast<int>(sim.path().duration_s() * sim.options().camera.fps));
  EXPECT_GT(start.altitude_m, 2.0);
  EXPECT_LT(end.altitude_m, 0.4);
}

TEST(DiveSimulator, BadOptionsNameTheProblem) {
  DiveOptions o = SmallDive("spiral");
  try {
    DiveSimulator sim(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown path 'spiral'"), std::string::npos);
  }
  o = SmallDive();
  o.camera.width = 5;
  EXPECT_THROW(DiveSimulator{o}, InputError);
}

TEST(HeightMap, WrittenMapReadsBackAsTheSeabed) {
  const DiveSimulator sim(SmallDive());
  const std::string path =
      (std::filesystem::temp_directory_path() / "egoexo_heightmap.yaml").string();
  WriteHeightMap(path, sim.world().seabed());
  const HeightMap map = ReadHeightMap(path);
  for (double x = -15; x <= 15; x += 3.7) {
    for (double y = -15; y <= 15; y += 2.9) {
      EXPECT_NEAR(map.At(x, y), sim.world().seabed().HeightAt(x, y), 1e-5);
    }
  }
  EXPECT_THROW(ReadHeightMap("/no/such/heightmap.yaml"), InputError);
}

}  // namespace
}  // namespace egoexo::sim
