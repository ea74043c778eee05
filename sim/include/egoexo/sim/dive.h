// The synthetic dive: what the ROV's own camera sees along a scripted path, rendered by the
// project's renderer with underwater image formation, with the ground truth of every frame.
//
// Threading: one DiveSimulator per thread (it owns a renderer). Frames are a pure function of
// (options, frame index): the same seed gives byte-identical frames.
#pragma once

#include <memory>
#include <string>

#include "egoexo/common/camera.h"
#include "egoexo/common/image.h"
#include "egoexo/renderer/renderer.h"
#include "egoexo/sim/path.h"
#include "egoexo/sim/world.h"

namespace egoexo::sim {

struct CameraOptions {
  int width = 640, height = 480;  // pixels
  double hfov_deg = 80.0;         // horizontal field of view (of the pinhole part)
  RadTanDistortion distortion;    // zero by default; the renderer applies it exactly
  double fps = 30.0;              // frame rate; frame k is at t = k / fps
  double tilt_down_deg = 20.0;    // camera pitched down in its mount at the ROV's nose
  // Camera centre in the body frame (FLU, metres): the procedural ROV's nose.
  Eigen::Vector3d position_body_m{0.225, 0.0, 0.02};
  void Check() const;
};

// Each effect can be switched off (tests of pure geometry turn them all off).
struct ImageFormationOptions {
  bool lamps = true;            // the ROV's two spot lamps
  float lamp_intensity = 2.4f;  // irradiance 1 m in front of each lamp, albedo units
  float ambient = 0.12f;        // dim downwelling light from all directions
  float downwelling = 0.18f;    // from the surface (Lambert)
  bool water = true;            // attenuation and backscatter
  float beta_per_m = 0.18f;     // attenuation (coastal water: visibility of a few metres)
  Eigen::Vector3f backscatter_rgb{0.03f, 0.13f, 0.16f};  // B, the veiling light
  bool vignetting = true;
  float vignetting_strength = 0.35f;  // brightness loss at the image corners
  bool noise = true;
  float noise_sigma = 2.0f;  // sensor noise, 8-bit levels (Gaussian, seeded per frame)
};

struct DiveOptions {
  WorldOptions world;
  std::string path = "lawnmower";  // lawnmower, cave, hover, dive
  CameraOptions camera;
  ImageFormationOptions image;
  int render_threads = 1;
  void Check() const;  // throws InputError
};

struct DiveFrame {
  int index = 0;
  double t_s = 0;          // time since the start of the dive
  Isometry3 T_world_body;  // the ROV
  Isometry3 T_world_cam;   // its camera: p_world = T_world_cam p_cam
  double altitude_m = 0;   // camera centre above the seabed, vertically
  ImageRgb8 image;
};

class DiveSimulator {
 public:
  explicit DiveSimulator(const DiveOptions& options);  // builds the world (about a second)
  ~DiveSimulator();

  // Pose and ground truth only (cheap), or the rendered frame too.
  DiveFrame Pose(int index) const;
  DiveFrame Render(int index);

  const World& world() const { return *world_; }
  const VehiclePath& path() const { return *path_; }
  const DiveOptions& options() const { return options_; }
  CameraModel camera() const;  // intrinsics and distortion of the frames
  const Isometry3& T_body_cam() const { return T_body_cam_; }
  // Renders an extra mesh into every following frame (tests place markers with it).
  void AddMesh(std::shared_ptr<const Mesh> mesh, const Isometry3& T_world_mesh);
  Renderer& renderer() { return *renderer_; }

 private:
  void PostProcess(int index, ImageRgb8* image) const;

  DiveOptions options_;
  std::unique_ptr<World> world_;
  std::unique_ptr<VehiclePath> path_;
  std::unique_ptr<Renderer> renderer_;
  Isometry3 T_body_cam_;
  static std::vector<float> MakeNoiseTable(const ImageFormationOptions& image, uint32_t seed);

  std::vector<float> vignetting_;   // per pixel gain (1 without vignetting)
  std::vector<float> noise_table_;  // Gaussian sensor noise samples, 8-bit levels
};

}  // namespace egoexo::sim
