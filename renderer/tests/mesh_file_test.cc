// Real vehicle models from ../shared/data (see its README): the BlueROV2 (OBJ and Draco GLB) and
// the TurtleBot 4's Create 3 base (DAE).
#include "egoexo/renderer/mesh_file.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "egoexo/common/error.h"

namespace egoexo {
namespace {

std::string DataPath(const std::string& relative) {
  const char* source = std::getenv("EGOEXO_SOURCE_DIR");
  EXPECT_NE(source, nullptr) << "EGOEXO_SOURCE_DIR is set by ctest";
  const auto p = std::filesystem::path(source ? source : ".") / ".." / "shared" / "data" / relative;
  EXPECT_TRUE(std::filesystem::exists(p)) << "missing test data " << p;
  return p.string();
}

Eigen::Vector3f Size(const Mesh& m) {
  Eigen::Vector3f lo = m.positions[0], hi = lo;
  for (const auto& p : m.positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return hi - lo;
}

TEST(LoadMeshFile, BlueRov2ObjHasTheVehiclesSize) {
  const Mesh m = LoadMeshFile(DataPath("bluerov2/bluerov2_phy.obj"), {});
  EXPECT_EQ(m.triangles.size(), 2888u);  // the README's face count
  const Eigen::Vector3f s = Size(m);
  // 0.45 x 0.35 x 0.26 m, in some axis order.
  std::vector<float> dims{s.x(), s.y(), s.z()};
  std::sort(dims.begin(), dims.end());
  EXPECT_NEAR(dims[2], 0.45, 0.03);
  EXPECT_NEAR(dims[1], 0.35, 0.03);
  EXPECT_NEAR(dims[0], 0.26, 0.03);
}

TEST(LoadMeshFile, ReadsDracoGlbAndDae) {
  const Mesh rov = LoadMeshFile(DataPath("bluerov2/VECTORED.glb"), {});
  EXPECT_GT(rov.triangles.size(), 300000u);  // 326k triangles
  EXPECT_GT(rov.materials.size(), 1u);
  const Mesh base = LoadMeshFile(DataPath("turtlebot4/create3_body_visual.dae"), {});
  EXPECT_GT(base.triangles.size(), 1000u);
  for (const auto& n : base.normals) ASSERT_TRUE(n.allFinite());
}

TEST(LoadMeshFile, ScaleRotationAndErrors) {
  MeshFileOptions o;
  o.scale = 2.0;
  o.rotate_deg = {0, 0, 90};
  const Mesh plain = LoadMeshFile(DataPath("bluerov2/bluerov2_phy.obj"), {});
  const Mesh turned = LoadMeshFile(DataPath("bluerov2/bluerov2_phy.obj"), o);
  EXPECT_NEAR(Size(turned).x(), 2 * Size(plain).y(), 1e-4);
  EXPECT_NEAR(Size(turned).y(), 2 * Size(plain).x(), 1e-4);
  EXPECT_THROW(LoadMeshFile("/no/such/model.glb", {}), InputError);
  o.scale = -1;
  EXPECT_THROW(LoadMeshFile(DataPath("bluerov2/bluerov2_phy.obj"), o), InputError);
}

}  // namespace
}  // namespace egoexo
