#include "egoexo/renderer/renderer.h"

#include <gtest/gtest.h>

#include <atomic>

#include "egoexo/common/error.h"
#include "egoexo/renderer/procedural_rov.h"
#include "test_util.h"

namespace egoexo {
namespace {

RenderCamera CameraLookingAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  RenderCamera cam;
  cam.T_world_cam = LookAt(eye, target, Eigen::Vector3d::UnitZ());
  cam.K = PinholeIntrinsics::FromVerticalFov(50, 320, 240);
  return cam;
}

// Centroid of the pixels that differ from the background render.
Eigen::Vector2d Centroid(const ImageRgb8& img, const ImageRgb8& background) {
  const auto c = ChangedPixelCentroid(img, background, 30);
  EXPECT_TRUE(c.has_value()) << "nothing drawn";
  return c.value_or(Eigen::Vector2d::Zero());
}

TEST(EmbreeRenderer, SphereAppearsWhereThePinholeModelProjectsIt) {
  auto renderer = CreateEmbreeRenderer({});
  const Eigen::Vector3d centre_world(2.0, 0.7, -0.4);
  const RenderCamera cam = CameraLookingAt({-3, -1, 1.5}, {0, 0, 0});
  ImageRgb8 empty, with_sphere;
  renderer->Render(cam, &empty);
  Material white;
  white.albedo = {1, 1, 1};
  white.emission = 1.0f;  // flat colour: the silhouette is symmetric, so its centroid is exact
  renderer->AddMesh(std::make_shared<const Mesh>(MakeSphere(0.15f, 64, white)), At(centre_world),
                    Renderer::Motion::kStatic);
  renderer->Render(cam, &with_sphere);
  const Eigen::Vector2d expected = cam.K.Project(cam.T_world_cam.inverse() * centre_world);
  // A sphere's image is an ellipse whose centre lies slightly off the projected centre; at this
  // size and distance the offset is far below a pixel.
  EXPECT_NEAR((Centroid(with_sphere, empty) - expected).norm(), 0.0, 0.5);
}

TEST(EmbreeRenderer, MovingAMeshMovesItsImage) {
  auto renderer = CreateEmbreeRenderer({});
  const RenderCamera cam = CameraLookingAt({0, -4, 0}, {0, 0, 0});
  ImageRgb8 empty, a, b;
  renderer->Render(cam, &empty);
  const int h = renderer->AddMesh(std::make_shared<const Mesh>(MakeBox({0.3f, 0.3f, 0.3f}, {})),
                                  At({-0.5, 0, 0}), Renderer::Motion::kMovable);
  renderer->Render(cam, &a);
  renderer->SetMeshPose(h, At({0.5, 0, 0}));
  renderer->Render(cam, &b);
  // World +x is image right for a camera looking along +y with z up.
  EXPECT_LT(Centroid(a, empty).x(), cam.K.cx - 10);
  EXPECT_GT(Centroid(b, empty).x(), cam.K.cx + 10);
}

TEST(EmbreeRenderer, OneAndTwoThreadsGiveIdenticalImages) {
  RendererOptions one, two;
  one.num_threads = 1;
  two.num_threads = 2;
  const RenderCamera cam = CameraLookingAt({1.5, -1.2, 0.8}, {0, 0, 0});
  ImageRgb8 a, b;
  for (auto* opts : {&one, &two}) {
    auto renderer = CreateEmbreeRenderer(*opts);
    renderer->AddMesh(MakeProceduralRov().mesh, Isometry3::Identity(), Renderer::Motion::kMovable);
    renderer->Render(cam, opts == &one ? &a : &b);
  }
  EXPECT_EQ(a.rgb, b.rgb);
}

TEST(EmbreeRenderer, ARenderStopsBetweenTilesWhenCancelledAndIsWholeOtherwise) {
  auto renderer = CreateEmbreeRenderer({});
  renderer->AddMesh(MakeProceduralRov().mesh, Isometry3::Identity(), Renderer::Motion::kMovable);
  const RenderCamera cam = CameraLookingAt({1.5, -1.2, 0.8}, {0, 0, 0});
  ImageRgb8 whole, unless, cancelled;
  renderer->Render(cam, &whole);
  std::atomic<int> asked{0};
  EXPECT_TRUE(renderer->RenderUnless(cam, &unless, [&asked] {
    ++asked;
    return false;
  }));
  EXPECT_EQ(unless.rgb, whole.rgb);
  EXPECT_GT(asked.load(), 1);  // once per tile
  // Cancelled after the third tile: the rest is skipped, and the caller is told.
  std::atomic<int> tiles{0};
  EXPECT_FALSE(renderer->RenderUnless(cam, &cancelled, [&tiles] { return ++tiles > 3; }));
  EXPECT_LT(tiles.load(), asked.load());
}

TEST(EmbreeRenderer, RejectsBadOptions) {
  RendererOptions bad;
  bad.tile_px = 6;
  EXPECT_THROW(CreateEmbreeRenderer(bad), InputError);
}

TEST(ProceduralRov, HasBlueRov2Dimensions) {
  const RovModel rov = MakeProceduralRov();
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9f), hi = -lo;
  for (const auto& p : rov.mesh->positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3f size = hi - lo;
  EXPECT_NEAR(size.x(), 0.46, 0.03);  // BlueROV2: 457 x 338 x 254 mm
  EXPECT_NEAR(size.y(), 0.34, 0.03);
  EXPECT_NEAR(size.z(), 0.25, 0.04);
  // The camera looks forward (body x) with image down = body -z.
  EXPECT_NEAR(
      (rov.T_body_cam.linear() * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitX()).norm(), 0,
      1e-12);
  EXPECT_NEAR(
      (rov.T_body_cam.linear() * Eigen::Vector3d::UnitY() + Eigen::Vector3d::UnitZ()).norm(), 0,
      1e-12);
}

}  // namespace
}  // namespace egoexo

namespace egoexo {
namespace {
TEST(EmbreeRenderer, HiddenMeshesAreNotDrawn) {
  auto renderer = CreateEmbreeRenderer({});
  const RenderCamera cam = CameraLookingAt({0, -4, 0}, {0, 0, 0});
  ImageRgb8 empty, shown, hidden;
  renderer->Render(cam, &empty);
  const int h = renderer->AddMesh(std::make_shared<const Mesh>(MakeBox({1, 1, 1}, {})),
                                  Isometry3::Identity(), Renderer::Motion::kStatic);
  renderer->Render(cam, &shown);
  renderer->SetMeshVisible(h, false);
  renderer->Render(cam, &hidden);
  EXPECT_NE(shown.rgb, empty.rgb);
  EXPECT_EQ(hidden.rgb, empty.rgb);
}

// Ground tiles come and go: removed meshes vanish, their slots are reused, others stay.
TEST(EmbreeRenderer, RemovedMeshesVanishAndTheirHandlesAreReused) {
  auto renderer = CreateEmbreeRenderer({});
  const RenderCamera cam = CameraLookingAt({0, -4, 0}, {0, 0, 0});
  ImageRgb8 empty, both, one, again;
  renderer->Render(cam, &empty);
  const auto box = std::make_shared<const Mesh>(MakeBox({0.5f, 0.5f, 0.5f}, {}));
  Isometry3 left = Isometry3::Identity(), right = Isometry3::Identity();
  left.translation().x() = -0.6;
  right.translation().x() = 0.6;
  const int a = renderer->AddMesh(box, left, Renderer::Motion::kMovable);
  const int b = renderer->AddMesh(box, right, Renderer::Motion::kStatic);
  renderer->Render(cam, &both);
  renderer->RemoveMesh(a);
  renderer->Render(cam, &one);
  EXPECT_NE(one.rgb, both.rgb);
  EXPECT_NE(one.rgb, empty.rgb);  // b is still there
  const int c = renderer->AddMesh(box, left, Renderer::Motion::kMovable);
  EXPECT_EQ(c, a);
  renderer->Render(cam, &again);
  EXPECT_EQ(again.rgb, both.rgb);
  renderer->RemoveMesh(b);
  renderer->RemoveMesh(c);
  renderer->Render(cam, &again);
  EXPECT_EQ(again.rgb, empty.rgb);
}
}  // namespace
}  // namespace egoexo

namespace egoexo {
namespace {
// `mesh` alone, by the scalar shader (images[0]) and the packet shader (images[1]).
void RenderScalarAndPacket(const std::shared_ptr<const Mesh>& mesh, Renderer::Motion motion,
                           const Shading& shading, const RenderCamera& cam, ImageRgb8 images[2]) {
  for (int packet = 0; packet < 2; ++packet) {
    RendererOptions o;
    o.packet_shading = packet == 1;
    auto r = CreateEmbreeRenderer(o);
    r->AddMesh(mesh, Isometry3::Identity(), motion);
    r->SetShading(shading);
    r->Render(cam, &images[packet]);
  }
}

// The packet shader and the scalar one implement the same equations: on a textured, lit,
// foggy scene (a terrain-like sheet, lamps) they agree to a level or two of 255.
TEST(EmbreeRenderer, PacketShadingMatchesTheScalarReference) {
  Mesh sheet;
  const int n = 60;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const float x = -3 + 6.0f * i / n, y = -3 + 6.0f * j / n;
      sheet.positions.emplace_back(x, y, 0.2f * std::sin(2 * x) * std::cos(3 * y));
      sheet.uvs.emplace_back(static_cast<float>(i) / n, static_cast<float>(j) / n);
    }
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i;
      sheet.triangles.emplace_back(a, a + 1, a + n + 2);
      sheet.triangles.emplace_back(a, a + n + 2, a + n + 1);
    }
  }
  sheet.ComputeVertexNormals();
  auto tex = std::make_shared<Texture>();
  tex->width = tex->height = 256;
  for (int k = 0; k < 256 * 256; ++k) {
    tex->rgb.push_back(static_cast<uint8_t>((k * 7) % 256));
    tex->rgb.push_back(static_cast<uint8_t>((k / 256 * 3) % 256));
    tex->rgb.push_back(static_cast<uint8_t>(((k % 256) ^ (k / 256)) & 0xFF));
  }
  sheet.texture = tex;
  sheet.materials[0].textured = true;
  const auto mesh = std::make_shared<const Mesh>(std::move(sheet));
  Shading shading;
  shading.beta_per_m = 0.2f;
  SpotLight lamp;
  lamp.position_world = {0, -2, 1.5f};
  lamp.direction_world = {0, 1, -0.8f};
  lamp.intensity = 2.0f;
  shading.spots = {lamp, lamp};
  shading.spots[1].position_world.x() = 0.5f;
  const RenderCamera cam = CameraLookingAt({0, -3, 1.8}, {0, 0, 0});
  ImageRgb8 images[2];
  RenderScalarAndPacket(mesh, Renderer::Motion::kStatic, shading, cam, images);
  double sum = 0;
  int max_diff = 0;
  for (size_t i = 0; i < images[0].rgb.size(); ++i) {
    const int d = std::abs(images[0].rgb[i] - images[1].rgb[i]);
    sum += d;
    max_diff = std::max(max_diff, d);
  }
  EXPECT_LT(sum / images[0].rgb.size(), 0.2);
  EXPECT_LE(max_diff, 2);
}
}  // namespace
}  // namespace egoexo

namespace egoexo {
namespace {
TEST(SamplePointCloud, PointsLieOnTheSurfaceDeterministically) {
  const Mesh box = MakeBox({1.0f, 0.5f, 0.25f}, {});
  const Mesh a = SamplePointCloud(box, 1000, 0.002f, 7), b = SamplePointCloud(box, 1000, 0.002f, 7);
  EXPECT_EQ(a.triangles.size(), 8000u);  // an octahedron per point
  EXPECT_EQ(a.positions, b.positions);
  // Each octahedron's centre lies on the box's surface: one coordinate at its half extent.
  for (size_t i = 0; i < a.positions.size(); i += 6) {
    const Eigen::Vector3f c = 0.5f * (a.positions[i] + a.positions[i + 1]);
    const Eigen::Vector3f half(0.5f, 0.25f, 0.125f);
    const Eigen::Vector3f gap = (c.cwiseAbs() - half).cwiseAbs();
    EXPECT_LT(gap.minCoeff(), 1e-5) << c.transpose();
    EXPECT_TRUE((c.cwiseAbs().array() <= half.array() + 1e-5f).all());
  }
}
}  // namespace
}  // namespace egoexo

namespace egoexo {
namespace {

// Pixels whose channels differ by more than `threshold` between two images of one size.
int PixelsDiffering(const ImageRgb8& a, const ImageRgb8& b, int threshold) {
  int n = 0;
  for (size_t i = 0; i < a.rgb.size(); i += 3) {
    int d = 0;
    for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(a.rgb[i + k] - b.rgb[i + k]));
    n += d > threshold;
  }
  return n;
}

// Movable meshes are traced only in the packets their box projects to. Wherever the ROV is (in
// view, across the image's edge, straddling the camera's plane, behind it, filling the view), a
// movable ROV must look as the same ROV placed as a static mesh, which every ray traces.
TEST(EmbreeRenderer, MovableMeshesAreDrawnWhereverTheyAreOnScreen) {
  const std::shared_ptr<const Mesh> rov = MakeProceduralRov().mesh;
  const auto floor = std::make_shared<const Mesh>(MakeBox({8, 8, 0.1f}, {}));
  const RenderCamera cam = CameraLookingAt({0, -2, 0.5}, {0, 0, 0});
  const Eigen::Vector3d eye = cam.T_world_cam.translation();
  const Eigen::Vector3d forward = cam.T_world_cam.linear().col(2);
  const Eigen::Vector3d right = cam.T_world_cam.linear().col(0);
  const std::vector<Eigen::Vector3d> places = {
      {0, 0, 0},                           // in the middle
      eye + 1.2 * forward + 0.75 * right,  // across the right edge
      eye + 0.1 * forward,                 // around the camera: fills the view
      eye + 0.05 * forward + 0.2 * right,  // straddling the camera's plane
      eye - 1.0 * forward,                 // behind the camera
  };
  for (size_t i = 0; i < places.size(); ++i) {
    ImageRgb8 image[2];
    for (int movable = 0; movable < 2; ++movable) {
      auto renderer = CreateEmbreeRenderer({});
      renderer->AddMesh(floor, At({0, 0, -0.3}), Renderer::Motion::kStatic);
      renderer->AddMesh(rov, At(places[i]),
                        movable ? Renderer::Motion::kMovable : Renderer::Motion::kStatic);
      renderer->Render(cam, &image[movable]);
    }
    // An instance and baked vertices round differently: a few silhouette pixels may differ; a
    // skipped packet would differ in blocks of 16.
    EXPECT_LE(PixelsDiffering(image[0], image[1], 8), 12) << "place " << i;
  }
}

// The packet shader takes meshes of several plain materials, self-lit ones included (the
// ROV and its lamps): it agrees with the scalar reference.
TEST(EmbreeRenderer, PacketShadingOfTheRovMatchesTheScalarReference) {
  const std::shared_ptr<const Mesh> rov = MakeProceduralRov().mesh;
  const RenderCamera cam = CameraLookingAt({0.6, -0.9, 0.4}, {0, 0, 0});
  ImageRgb8 image[2];
  RenderScalarAndPacket(rov, Renderer::Motion::kMovable, Shading{}, cam, image);
  ImageRgb8 water;
  CreateEmbreeRenderer({})->Render(cam, &water);
  EXPECT_GT(PixelsDiffering(image[0], water, 8), 320 * 240 / 10);  // the ROV fills the view
  EXPECT_EQ(PixelsDiffering(image[0], image[1], 2), 0);
}

}  // namespace
}  // namespace egoexo
