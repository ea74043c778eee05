#include "egoexo/sim/seabed.h"

#include <gtest/gtest.h>

#include "egoexo/common/error.h"
#include "egoexo/sim/path.h"

namespace egoexo::sim {
namespace {

SeabedOptions Small(uint32_t seed) {
  SeabedOptions o;
  o.seed = seed;
  o.size_m = 10;
  o.grid_step_m = 0.1;
  o.texture_px = 256;
  o.num_rocks = 10;
  return o;
}

TEST(Seabed, HeightAtMatchesTheMeshAtVerticesAndInsideTriangles) {
  const Seabed seabed(Small(3));
  const Mesh& mesh = *seabed.mesh();
  for (size_t i = 0; i < mesh.positions.size(); i += 97) {
    const auto& p = mesh.positions[i];
    EXPECT_NEAR(seabed.HeightAt(p.x(), p.y()), p.z(), 1e-5);
  }
  // The centroid of a triangle has the mean height of its vertices.
  for (size_t t = 0; t < mesh.triangles.size(); t += 1013) {
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3f c =
        (mesh.positions[tri[0]] + mesh.positions[tri[1]] + mesh.positions[tri[2]]) / 3.0f;
    EXPECT_NEAR(seabed.HeightAt(c.x(), c.y()), c.z(), 1e-5);
  }
}

TEST(Seabed, SameSeedSameWorldOtherSeedOtherWorld) {
  const Seabed a(Small(5)), b(Small(5)), c(Small(6));
  EXPECT_EQ(a.mesh()->texture->rgb, b.mesh()->texture->rgb);
  EXPECT_EQ(a.mesh()->positions, b.mesh()->positions);
  EXPECT_NE(a.mesh()->texture->rgb, c.mesh()->texture->rgb);
}

TEST(Seabed, RejectsBadOptions) {
  SeabedOptions o = Small(1);
  o.texture_px = 3;
  EXPECT_THROW(Seabed{o}, InputError);
}

TEST(LawnmowerSurvey, IsSmoothClosedAndAtTheRequestedAltitudeAndSpeed) {
  const Seabed seabed(Small(3));
  SurveyOptions o;
  const LawnmowerSurvey survey(seabed, o);
  const double dt = 0.05;
  const double period = survey.period_s();
  EXPECT_GT(period, 4 * o.leg_length_m / o.speed_m_s);
  double max_speed = 0, min_speed = 1e9;
  for (double t = 0; t < period; t += dt) {
    const Isometry3 a = survey.T_world_body(t), b = survey.T_world_body(t + dt);
    const double speed = (b.translation() - a.translation()).head<2>().norm() / dt;
    max_speed = std::max(max_speed, speed);
    min_speed = std::min(min_speed, speed);
    EXPECT_NEAR(
        a.translation().z() - seabed.SmoothHeightAt(a.translation().x(), a.translation().y()),
        o.altitude_m, 1e-9);
    EXPECT_NEAR(a.linear().determinant(), 1.0, 1e-9);
  }
  EXPECT_NEAR(max_speed, o.speed_m_s, 0.02);
  EXPECT_NEAR(min_speed, o.speed_m_s, 0.05);
  EXPECT_NEAR(
      (survey.T_world_body(0).translation() - survey.T_world_body(period).translation()).norm(), 0,
      1e-6);
}

}  // namespace
}  // namespace egoexo::sim
