// The EGL backend against the Embree backend on the same scenes (issue: "the same scenes rendered
// by both backends agree"). These run on llvmpipe wherever Mesa is installed (CI included): a
// missing EGL is a failure here, not a skip.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <tuple>

#include "egoexo/common/error.h"
#include "egoexo/renderer/eob.h"
#include "egoexo/renderer/procedural_rov.h"
#include "egoexo/renderer/renderer.h"
#include "test_util.h"

namespace egoexo {
namespace {

// A smooth, colourful texture (sand ripples and stones): mip levels matter, edges are soft.
std::shared_ptr<const Texture> SeabedTexture(int size) {
  auto tex = std::make_shared<Texture>();
  tex->width = tex->height = size;
  tex->rgb.resize(static_cast<size_t>(size) * size * 3);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const float u = static_cast<float>(x) / size, v = static_cast<float>(y) / size;
      const float ripple = 0.5f + 0.5f * std::sin(40.0f * u + 6.0f * std::sin(9.0f * v));
      const float patch = 0.5f + 0.5f * std::sin(7.0f * u) * std::cos(5.0f * v);
      uint8_t* p = &tex->rgb[(static_cast<size_t>(y) * size + x) * 3];
      p[0] = static_cast<uint8_t>(120 + 90 * ripple * patch);
      p[1] = static_cast<uint8_t>(110 + 70 * ripple);
      p[2] = static_cast<uint8_t>(70 + 60 * patch);
    }
  }
  return tex;
}

std::shared_ptr<const Mesh> Terrain(int cells) {
  return std::make_shared<const Mesh>(MakeHeightField(
      cells, cells, 8.0f / cells,
      [](float x, float y) { return 0.15f * std::sin(0.9f * x) * std::cos(0.7f * y); },
      SeabedTexture(256), Material{}));
}

struct Comparison {
  double psnr_db = 0;       // over the whole image
  double mad_interior = 0;  // mean absolute difference (0..255) away from edges
  double interior_fraction = 0;
};

// Edges: pixels whose 3x3 neighbourhood in the reference varies by more than `edge_step` in some
// channel (silhouettes, and the few sharp texture steps), grown by one pixel.
Comparison Compare(const ImageRgb8& ref, const ImageRgb8& img, int edge_step = 24) {
  EXPECT_EQ(ref.width, img.width);
  EXPECT_EQ(ref.height, img.height);
  const int w = ref.width, h = ref.height;
  std::vector<uint8_t> edge(static_cast<size_t>(w) * h, 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int k = 0; k < 3 && !edge[y * w + x]; ++k) {
        int lo = 255, hi = 0;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = std::clamp(x + dx, 0, w - 1), yy = std::clamp(y + dy, 0, h - 1);
            const int v = ref.Pixel(xx, yy)[k];
            lo = std::min(lo, v);
            hi = std::max(hi, v);
          }
        }
        if (hi - lo > edge_step) edge[y * w + x] = 1;
      }
    }
  }
  double se = 0, ad = 0;
  size_t interior = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      bool near_edge = false;
      for (int dy = -1; dy <= 1 && !near_edge; ++dy) {
        for (int dx = -1; dx <= 1 && !near_edge; ++dx) {
          near_edge = edge[std::clamp(y + dy, 0, h - 1) * w + std::clamp(x + dx, 0, w - 1)];
        }
      }
      for (int k = 0; k < 3; ++k) {
        const double d = static_cast<double>(ref.Pixel(x, y)[k]) - img.Pixel(x, y)[k];
        se += d * d;
        if (!near_edge) ad += std::abs(d);
      }
      interior += !near_edge;
    }
  }
  Comparison c;
  const double mse = se / (3.0 * w * h);
  c.psnr_db = mse > 0 ? 10 * std::log10(255.0 * 255.0 / mse) : 99.0;
  c.mad_interior = interior ? ad / (3.0 * interior) : 0;
  c.interior_fraction = static_cast<double>(interior) / (w * h);
  return c;
}

// The bar: PSNR of at least 35 dB, or at most 2/255 away from silhouette edges.
void ExpectAgree(const ImageRgb8& embree, const ImageRgb8& egl, const char* what) {
  if (const char* dir = std::getenv("EGOEXO_TEST_IMAGES")) {  // to look at them: PPM files
    for (const auto& [img, backend] : {std::pair{&embree, "embree"}, std::pair{&egl, "egl"}}) {
      const std::string path = std::string(dir) + "/" + what + " " + backend + ".ppm";
      if (FILE* f = std::fopen(path.c_str(), "wb")) {
        std::fprintf(f, "P6 %d %d 255\n", img->width, img->height);
        std::fwrite(img->rgb.data(), 1, img->rgb.size(), f);
        std::fclose(f);
      }
    }
  }
  const Comparison c = Compare(embree, egl);
  std::printf("[%s] PSNR %.1f dB, mean |diff| away from edges %.2f/255 over %.0f %% of pixels\n",
              what, c.psnr_db, c.mad_interior, 100 * c.interior_fraction);
  EXPECT_GE(c.psnr_db, 35.0) << what;
  EXPECT_LE(c.mad_interior, 2.0) << what;
  EXPECT_GT(c.interior_fraction, 0.5) << what;  // the comparison covers most of the image
}

std::unique_ptr<Renderer> Egl() {
  RendererOptions options;
  options.backend = RendererBackend::kEgl;
  std::string why;
  auto r = CreateRenderer(options, &why);
  EXPECT_EQ(r->name(), "egl") << "EGL backend did not start: " << why;
  return r;
}

// The orbit scene of the server: fused ground, the ROV, its path, the map points, lamps.
struct OrbitScene {
  std::shared_ptr<const Mesh> terrain = Terrain(160);
  RovModel rov = MakeProceduralRov();
  int rov_handle = -1;
  Shading shading;

  void Populate(Renderer* r) {
    r->AddMesh(terrain, At({0, 0, -1.0}), Renderer::Motion::kMovable);
    rov_handle = r->AddMesh(rov.mesh, At({0.3, 0.2, -0.4}), Renderer::Motion::kMovable);
    Material line;
    line.albedo = {1.0f, 0.8f, 0.2f};
    line.emission = 1.0f;
    r->AddMesh(
        std::make_shared<const Mesh>(MakeTube(
            {{-2.0f, -1.0f, -0.5f}, {-1.0f, -0.5f, -0.45f}, {0.3f, 0.2f, -0.4f}}, 0.015f, 6, line)),
        Isometry3::Identity(), Renderer::Motion::kStatic);
    Mesh points;
    for (int i = 0; i < 60; ++i) {
      Material m;
      m.albedo = {0.2f, 1.0f, 0.4f};
      points.Append(MakeSphere(0.02f, 6, m), At({-2.0 + 0.07 * i, 1.0 - 0.03 * i, -0.9}));
    }
    r->AddMesh(std::make_shared<const Mesh>(points), Isometry3::Identity(),
               Renderer::Motion::kStatic);
    SpotLight lamp;
    lamp.position_world = {0.5f, 0.2f, -0.4f};
    lamp.direction_world = {1.0f, 0.0f, -0.5f};
    lamp.intensity = 0.6f;
    shading.spots = {lamp};
    r->SetShading(shading);
  }
};

// The orbit scene in both backends: renderers[0] Embree, renderers[1] EGL.
struct BothOrbitScenes {
  std::pair<std::unique_ptr<Renderer>, std::unique_ptr<Renderer>> renderers{
      CreateEmbreeRenderer({}), Egl()};
  OrbitScene scenes[2];
  BothOrbitScenes() {
    scenes[0].Populate(renderers.first.get());
    scenes[1].Populate(renderers.second.get());
  }
};

RenderCamera OrbitCamera(int width, int height) {
  RenderCamera cam;
  cam.T_world_cam = LookAt({-1.8, -1.4, 0.6}, {0.3, 0.2, -0.6}, Eigen::Vector3d::UnitZ());
  cam.K = PinholeIntrinsics::FromVerticalFov(55, width, height);
  return cam;
}

TEST(EglRenderer, StartsHeadlessAndSaysWhatDraws) {
  auto egl = Egl();
  // On a machine without a GPU driver this is Mesa's llvmpipe; on one with, the GPU's name.
  EXPECT_NE(egl->device().find("EGL"), std::string::npos) << egl->device();
  std::printf("EGL backend device: %s\n", egl->device().c_str());
}

TEST(EglRenderer, OrbitViewAgreesWithEmbree) {
  for (const auto& [w, h] : {std::pair{640, 480}, std::pair{320, 200}}) {
    BothOrbitScenes both;
    auto& [embree, egl] = both.renderers;
    ImageRgb8 ie, ig;
    embree->Render(OrbitCamera(w, h), &ie);
    egl->Render(OrbitCamera(w, h), &ig);
    ExpectAgree(ie, ig, w == 640 ? "orbit 640x480" : "orbit 320x200");
  }
}

TEST(EglRenderer, FarAndGrazingTextureLevelsAgree) {
  // Looking along the terrain: footprints span many mip levels; the water takes the far part.
  auto embree = CreateEmbreeRenderer({});
  auto egl = Egl();
  Shading murky;
  murky.beta_per_m = 0.25f;
  for (Renderer* r : {embree.get(), egl.get()}) {
    r->AddMesh(Terrain(200), Isometry3::Identity(), Renderer::Motion::kStatic);
    r->SetShading(murky);
  }
  RenderCamera cam;
  cam.T_world_cam = LookAt({-3.9, -3.9, 0.5}, {2, 2, -0.3}, Eigen::Vector3d::UnitZ());
  cam.K = PinholeIntrinsics::FromVerticalFov(60, 480, 320);
  ImageRgb8 ie, ig;
  embree->Render(cam, &ie);
  egl->Render(cam, &ig);
  ExpectAgree(ie, ig, "grazing terrain");
  // Rays that stop at 5 m: the far terrain is water in both.
  murky.max_distance_m = 5.0f;
  for (Renderer* r : {embree.get(), egl.get()}) r->SetShading(murky);
  ImageRgb8 ce, cg;
  embree->Render(cam, &ce);
  egl->Render(cam, &cg);
  ExpectAgree(ce, cg, "grazing terrain, 5 m rays");
  EXPECT_NE(ce.rgb, ie.rgb);
}

TEST(EglRenderer, SceneUpdatesShowInBothBackends) {
  // Move the ROV, hide the path, remove the points, add a tile: both backends change alike.
  BothOrbitScenes both;
  auto& [embree, egl] = both.renderers;
  const RenderCamera cam = OrbitCamera(400, 300);
  ImageRgb8 before_e, before_g, after_e, after_g;
  embree->Render(cam, &before_e);
  egl->Render(cam, &before_g);
  const Isometry3 moved = At({0.9, -0.3, -0.5});
  embree->SetMeshPose(both.scenes[0].rov_handle, moved);
  egl->SetMeshPose(both.scenes[1].rov_handle, moved);
  for (Renderer* r : {embree.get(), egl.get()}) {
    r->SetMeshVisible(2, false);  // the path
    r->RemoveMesh(3);             // the points
    Material red;
    red.albedo = {0.9f, 0.1f, 0.1f};
    r->AddMesh(std::make_shared<const Mesh>(MakeBox({0.4f, 0.4f, 0.2f}, red)),
               At({-0.5, 0.8, -0.85}), Renderer::Motion::kMovable);
  }
  embree->Render(cam, &after_e);
  egl->Render(cam, &after_g);
  ExpectAgree(after_e, after_g, "after scene update");
  const auto changed_e = ChangedPixelCentroid(before_e, after_e, 40);
  const auto changed_g = ChangedPixelCentroid(before_g, after_g, 40);
  ASSERT_TRUE(changed_e && changed_g);
  EXPECT_LT((*changed_e - *changed_g).norm(), 2.0);
}

TEST(EglRenderer, EobCompositeWithDistortionAgreesWithEmbree) {
  // The ROV drawn into a past frame of a distorted camera (the EOB view), half transparent.
  const RovModel rov = MakeProceduralRov();
  CameraModel camera;
  camera.K = PinholeIntrinsics::FromHorizontalFov(80, 640, 480);
  camera.distortion.k1 = -0.28;
  camera.distortion.k2 = 0.07;
  camera.distortion.p1 = 0.001;
  camera.distortion.p2 = -0.0007;
  ImageRgb8 past(640, 480);
  for (int y = 0; y < 480; ++y) {
    for (int x = 0; x < 640; ++x) {
      uint8_t* p = past.Pixel(x, y);
      p[0] = static_cast<uint8_t>(20 + x / 8);
      p[1] = static_cast<uint8_t>(60 + y / 6);
      p[2] = static_cast<uint8_t>(90 + (x + y) % 40);
    }
  }
  // The past camera 1.2 m behind and above the ROV, looking at it.
  const Isometry3 T_world_body = At({0, 0, 0});
  const Isometry3 T_world_cam_r = LookAt({-1.2, 0.25, 0.45}, {0, 0, 0}, Eigen::Vector3d::UnitZ());
  RendererOptions embree_options, egl_options;
  egl_options.backend = RendererBackend::kEgl;
  EobCompositor embree(rov.mesh, embree_options), egl(rov.mesh, egl_options);
  // Off centre, where the distortion bends the model most (about 25 px here).
  const Isometry3 T_world_body_corner = At({0.1, 0.75, 0.55});
  ImageRgb8 ie, ig;
  for (const auto& [opacity, T_world_body_now, what] :
       {std::tuple{1.0f, T_world_body, "EOB opaque"}, std::tuple{0.6f, T_world_body, "EOB 0.6"},
        std::tuple{1.0f, T_world_body_corner, "EOB corner"}}) {
    embree.Compose(past, camera, T_world_cam_r, T_world_body_now, opacity, &ie);
    egl.Compose(past, camera, T_world_cam_r, T_world_body_now, opacity, &ig);
    ExpectAgree(ie, ig, what);
    const auto drawn = ChangedPixelCentroid(past, ig, 30);
    ASSERT_TRUE(drawn.has_value()) << what;  // the model is in the picture
    const auto expected = ProjectIntoPastFrame(camera, T_world_cam_r, T_world_body_now, {0, 0, 0});
    ASSERT_TRUE(expected.has_value());
    EXPECT_LT((*drawn - *expected).norm(), 25.0) << what;
    // Where nothing is drawn, the past frame is kept exactly.
    EXPECT_EQ(0, std::memcmp(ig.Pixel(0, 0), past.Pixel(0, 0), 3));
  }
}

TEST(EglRenderer, DistortedCloseUpAgreesWithEmbree) {
  // The model fills the frame of a strongly distorted camera: long edges curve, some triangles
  // cross the camera plane, and the corners lie beyond the distortion's fold (no ray there).
  const RovModel rov = MakeProceduralRov();
  CameraModel camera;
  camera.K = PinholeIntrinsics::FromHorizontalFov(80, 640, 480);
  camera.distortion.k1 = -0.28;
  const ImageRgb8 past(640, 480);
  RendererOptions egl_options;
  egl_options.backend = RendererBackend::kEgl;
  EobCompositor embree(rov.mesh, {}), egl(rov.mesh, egl_options);
  for (double back_m : {0.3, 0.5}) {
    const Isometry3 T_world_cam_r =
        LookAt({-back_m, 0.0, 0.02}, {1, 0, 0}, Eigen::Vector3d::UnitZ());
    ImageRgb8 ie, ig;
    embree.Compose(past, camera, T_world_cam_r, Isometry3::Identity(), 1.0f, &ie);
    egl.Compose(past, camera, T_world_cam_r, Isometry3::Identity(), 1.0f, &ig);
    ExpectAgree(ie, ig, back_m == 0.3 ? "EOB close-up 0.3 m" : "EOB close-up 0.5 m");
  }
}

TEST(EglRenderer, RepeatedRendersAreIdentical) {
  // Nothing left over from one frame changes the next (depth, bindings, pixel buffers).
  for (const bool distorted : {false, true}) {
    RendererOptions options;
    options.backend = RendererBackend::kEgl;
    auto egl = CreateRenderer(options);
    OrbitScene s;
    s.Populate(egl.get());
    RenderCamera cam = OrbitCamera(320, 240);
    if (distorted) cam.distortion.k1 = -0.2;
    const ImageRgb8 background(320, 240);
    ImageRgb8 a, b, c, d;
    egl->Render(cam, &a);
    egl->RenderOver(cam, background, 0.7f, &b);
    egl->Render(cam, &c);
    egl->RenderOver(cam, background, 0.7f, &d);
    EXPECT_EQ(a.rgb, c.rgb) << distorted;
    EXPECT_EQ(b.rgb, d.rgb) << distorted;
    EXPECT_NE(a.rgb, b.rgb) << distorted;
    // Views of another size in between (two clients) change neither.
    RenderCamera small = OrbitCamera(200, 150);
    small.distortion = cam.distortion;
    ImageRgb8 s1, s2, e;
    egl->Render(small, &s1);
    egl->Render(cam, &e);
    egl->Render(small, &s2);
    EXPECT_EQ(e.rgb, a.rgb) << distorted;
    EXPECT_EQ(s1.rgb, s2.rgb) << distorted;
    EXPECT_EQ(s1.width, 200);
  }
}

TEST(EglRenderer, IntersectAgreesWithEmbree) {
  BothOrbitScenes both;
  auto& [embree, egl] = both.renderers;
  int hits = 0;
  for (int i = 0; i < 40; ++i) {
    const Eigen::Vector3f origin(-1.5f + 0.08f * i, -0.3f + 0.02f * i, 0.5f);
    const Eigen::Vector3f dir = Eigen::Vector3f(0.1f, 0.05f * (i % 5), -1.0f).normalized();
    const auto de = embree->Intersect(origin, dir);
    const auto dg = egl->Intersect(origin, dir);
    ASSERT_EQ(de.has_value(), dg.has_value()) << i;
    if (de) {
      EXPECT_NEAR(*de, *dg, 2e-3f) << i;
      ++hits;
    }
  }
  EXPECT_GT(hits, 30);
  EXPECT_FALSE(egl->Intersect({0, 0, 0.5f}, {0, 0, 1}).has_value());  // up: the open water
}

TEST(EglRenderer, PipelinedSubmitsKeepTheirOwnScene) {
  // Two views in flight; a change between them shows only in the second, in both backends.
  for (RendererBackend backend : {RendererBackend::kEmbree, RendererBackend::kEgl}) {
    RendererOptions options;
    options.backend = backend;
    auto r = CreateRenderer(options);
    OrbitScene s;
    s.Populate(r.get());
    const RenderCamera cam = OrbitCamera(320, 240);
    ImageRgb8 reference_before, reference_after, first, second;
    r->Render(cam, &reference_before);
    r->Submit(cam);
    r->SetMeshVisible(s.rov_handle, false);
    r->Submit(cam);
    r->Collect(&first);
    r->Collect(&second);
    r->Render(cam, &reference_after);
    EXPECT_EQ(first.rgb, reference_before.rgb) << r->name();
    EXPECT_EQ(second.rgb, reference_after.rgb) << r->name();
    EXPECT_NE(first.rgb, second.rgb) << r->name();
  }
}

TEST(EglRenderer, UnavailablePlatformFallsBackToEmbreeWithAReason) {
  RendererOptions options;
  options.backend = RendererBackend::kEgl;
  options.egl_platform = "device";  // hardware only: none on a machine without a GPU driver
  std::string why;
  auto r = CreateRenderer(options, &why);
  if (r->name() == "egl") {
    EXPECT_EQ(r->device().find("llvmpipe"), std::string::npos) << r->device();
  } else {
    EXPECT_EQ(r->name(), "embree");
    EXPECT_NE(why.find("EGL"), std::string::npos) << why;
    std::printf("fell back: %s\n", why.c_str());
    ImageRgb8 img;
    r->Render(OrbitCamera(64, 48), &img);  // and it renders
    EXPECT_EQ(img.width, 64);
  }
  RendererOptions bad;
  bad.egl_platform = "x11";
  EXPECT_THROW(bad.Check(), InputError);
}

}  // namespace
}  // namespace egoexo
