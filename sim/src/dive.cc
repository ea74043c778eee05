#include "egoexo/sim/dive.h"

#include <cmath>

#include "egoexo/common/error.h"
#include "egoexo/renderer/procedural_rov.h"
#include "egoexo/sim/noise.h"

namespace egoexo::sim {

void CameraOptions::Check() const {
  if (width < 16 || height < 16 || width > 4096 || height > 4096) {
    throw InputError("camera size must be within 16-4096 px, got " + std::to_string(width) + "x" +
                     std::to_string(height));
  }
  if (!(hfov_deg > 10 && hfov_deg < 170)) throw InputError("camera hfov must be in (10, 170) deg");
  if (!(fps > 0 && fps <= 240)) throw InputError("camera fps must be in (0, 240]");
  if (!(std::abs(tilt_down_deg) <= 90)) throw InputError("camera tilt must be within ±90 deg");
  if (!position_body_m.allFinite() || position_body_m.norm() > 10) {
    throw InputError("camera position in the body frame must be within 10 m of its centre");
  }
}

void DiveOptions::Check() const {
  world.Check();
  camera.Check();
  if (render_threads < 0) throw InputError("render threads must be >= 0");
  bool known = false;
  for (const auto& n : PathNames()) known = known || n == path;
  if (!known) throw InputError("unknown path '" + path + "' (lawnmower, cave, hover or dive)");
}

DiveSimulator::DiveSimulator(const DiveOptions& options) : options_(options) {
  if (options_.path == "cave") options_.world.cave = true;  // the cave path needs its passage
  options_.Check();
  world_ = std::make_unique<World>(options_.world);
  path_ = MakePath(options_.path, *world_);
  RendererOptions ropts;
  ropts.num_threads = options_.render_threads;
  renderer_ = CreateEmbreeRenderer(ropts);
  for (const auto& mesh : world_->meshes())
    renderer_->AddMesh(mesh, Isometry3::Identity(), Renderer::Motion::kStatic);
  // The camera at the ROV's nose (procedural_rov.h's body frame), tilted down in its mount.
  T_body_cam_ = NoseCameraMount(options_.camera.position_body_m, options_.camera.tilt_down_deg);

  noise_table_ = MakeNoiseTable(options_.image, options_.world.seabed.seed);
  const auto& c = options_.camera;
  vignetting_.resize(static_cast<size_t>(c.width) * c.height, 1.0f);
  if (options_.image.vignetting) {
    // Gain falling with the squared distance from the centre, normalised to the corner.
    const double cx = 0.5 * (c.width - 1), cy = 0.5 * (c.height - 1);
    const double r2_max = cx * cx + cy * cy;
    for (int y = 0; y < c.height; ++y) {
      for (int x = 0; x < c.width; ++x) {
        const double r2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / r2_max;
        vignetting_[static_cast<size_t>(y) * c.width + x] =
            static_cast<float>(1.0 - options_.image.vignetting_strength * r2);
      }
    }
  }
}

DiveSimulator::~DiveSimulator() = default;

std::vector<float> DiveSimulator::MakeNoiseTable(const ImageFormationOptions& im, uint32_t seed) {
  // 2^20 Gaussian samples (Box-Muller), sigma in 8-bit levels; zeros when noise is off.
  std::vector<float> table(1 << 20, 0.0f);
  if (!im.noise) return table;
  Rng rng(seed * 0x2545F4914F6CDD1Dull + 17);
  for (size_t i = 0; i < table.size(); i += 2) {
    const double u1 = std::max(rng.Uniform(0, 1), 1e-12), u2 = rng.Uniform(0, 1);
    const double r = std::sqrt(-2 * std::log(u1));
    table[i] = static_cast<float>(im.noise_sigma * r * std::cos(2 * M_PI * u2));
    table[i + 1] = static_cast<float>(im.noise_sigma * r * std::sin(2 * M_PI * u2));
  }
  return table;
}

CameraModel DiveSimulator::camera() const {
  const auto& c = options_.camera;
  return {PinholeIntrinsics::FromHorizontalFov(c.hfov_deg, c.width, c.height), c.distortion};
}

void DiveSimulator::AddMesh(std::shared_ptr<const Mesh> mesh, const Isometry3& T_world_mesh) {
  renderer_->AddMesh(std::move(mesh), T_world_mesh, Renderer::Motion::kStatic);
}

DiveFrame DiveSimulator::Pose(int index) const {
  DiveFrame f;
  f.index = index;
  f.t_s = index / options_.camera.fps;
  f.T_world_body = path_->T_world_body(f.t_s);
  f.T_world_cam = f.T_world_body * T_body_cam_;
  const Eigen::Vector3d c = f.T_world_cam.translation();
  f.altitude_m = c.z() - world_->seabed().HeightAt(c.x(), c.y());
  return f;
}

DiveFrame DiveSimulator::Render(int index) {
  DiveFrame f = Pose(index);
  const auto& im = options_.image;
  Shading shading;
  shading.headlight = 0;
  shading.ambient = im.ambient;
  shading.diffuse = im.downwelling;
  shading.light_dir_world = {0.1f, 0.05f, 1.0f};
  if (im.lamps) {
    // Two lamps beside the camera, pointing along the camera's axis (procedural_rov.h places
    // them at y = ±0.11 m, z = 0.085 m in the body frame).
    for (int side = -1; side <= 1; side += 2) {
      SpotLight lamp;
      lamp.position_world =
          (f.T_world_body * Eigen::Vector3d(0.23, side * 0.11, 0.085)).cast<float>();
      lamp.direction_world = (f.T_world_cam.linear() * Eigen::Vector3d::UnitZ()).cast<float>();
      lamp.inner_deg = 30;
      lamp.outer_deg = 55;
      lamp.intensity = im.lamp_intensity;
      shading.spots.push_back(lamp);
    }
  }
  if (im.water) {
    shading.water_rgb = im.backscatter_rgb;
    shading.beta_per_m = im.beta_per_m;
    // Beyond this distance less than 1/512 of the light comes back: black water, cheaper rays.
    shading.max_distance_m = std::log(512.0f) / im.beta_per_m;
  } else {
    shading.water_rgb = {0, 0, 0};
    shading.beta_per_m = 0;
  }
  renderer_->SetShading(shading);
  RenderCamera camera;
  camera.T_world_cam = f.T_world_cam;
  const CameraModel model = this->camera();
  camera.K = model.K;
  camera.distortion = model.distortion;
  renderer_->Render(camera, &f.image);
  PostProcess(index, &f.image);
  return f;
}

void DiveSimulator::PostProcess(int index, ImageRgb8* image) const {
  const auto& im = options_.image;
  if (!im.vignetting && !im.noise) return;
  // Sensor noise: a window of a fixed table of Gaussian samples, at an offset drawn per (world
  // seed, frame), so the same dive gives the same noise and the loop is a plain vectorisable
  // add (a generator call per sample cost several ms a frame).
  Rng rng((static_cast<uint64_t>(options_.world.seabed.seed) << 32) ^
          (static_cast<uint64_t>(index) * 0x9E3779B97F4A7C15ull));
  const size_t n = static_cast<size_t>(image->width) * image->height * 3;
  const size_t mask = noise_table_.size() - 1;
  const size_t offset = static_cast<size_t>(rng.Next()) & mask;
  uint8_t* px = image->rgb.data();
  const float* gain = vignetting_.data();
  const float* noise = noise_table_.data();
  for (size_t i = 0; i < n; ++i) {
    const float v = px[i] * gain[i / 3] + noise[(offset + i) & mask] + 0.5f;
    px[i] = static_cast<uint8_t>(v < 0.0f ? 0.0f : (v > 255.0f ? 255.0f : v));
  }
}

}  // namespace egoexo::sim
