#include "egoexo/sim/world.h"

#include <cmath>

#include "egoexo/common/error.h"
#include "egoexo/sim/noise.h"

namespace egoexo::sim {

void WorldOptions::Check() const {
  seabed.Check();
  if (!(pipe_radius_m > 0.01 && pipe_radius_m < 1.0)) throw InputError("pipe radius: 0.01-1 m");
  if (cave) {
    const auto& c = cave_options;
    const double half = 0.5 * seabed.size_m;
    if (!(c.x_begin_m < c.x_end_m && c.x_begin_m >= -half && c.x_end_m <= half)) {
      throw InputError("cave must run within the seabed, begin < end");
    }
    if (!(c.half_width_m > 0.5 && c.height_m > 0.8)) throw InputError("cave too narrow or low");
  }
}

World::World(const WorldOptions& options) : options_(options), seabed_(options.seabed) {
  options_.Check();
  meshes_.push_back(seabed_.mesh());
  meshes_.push_back(seabed_.guideline());
  if (options_.pipeline) meshes_.push_back(MakePipeline());
  if (options_.cave) meshes_.push_back(MakeCave());
}

double World::CaveCentreY(double x) const {
  const auto& c = options_.cave_options;
  return c.meander_m * std::sin(2 * M_PI * x / c.meander_wavelength_m);
}

bool World::InsideCave(double x, double y) const {
  const auto& c = options_.cave_options;
  return options_.cave && x >= c.x_begin_m && x <= c.x_end_m &&
         std::abs(y - CaveCentreY(x)) < c.half_width_m;
}

std::shared_ptr<const Mesh> World::MakePipeline() const {
  // Straight along x at y = -3 m (the lawnmower's first leg), resting on the floor: the pipe's
  // axis sits one radius above the highest floor point under it, so it never sinks in.
  const double y = -3.0, r = options_.pipe_radius_m;
  const double half = 0.45 * options_.seabed.size_m;
  std::vector<Eigen::Vector3f> axis;
  for (double x = -half; x <= half; x += 0.25) {
    double floor = -1e9;
    for (double dy = -r; dy <= r; dy += r / 2) floor = std::max(floor, seabed_.HeightAt(x, y + dy));
    axis.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(floor + r));
  }
  // Smooth the sag between supports a little, as a real pipe would span small dips.
  for (int pass = 0; pass < 3; ++pass) {
    for (size_t i = 1; i + 1 < axis.size(); ++i) {
      axis[i].z() = std::max(axis[i].z(), 0.5f * (axis[i - 1].z() + axis[i + 1].z()));
    }
  }
  Material steel;
  steel.albedo = {0.55f, 0.45f, 0.35f};  // rusty, with marine growth
  return std::make_shared<const Mesh>(MakeTube(axis, static_cast<float>(r), 16, steel));
}

std::shared_ptr<const Mesh> World::MakeCave() const {
  const auto& c = options_.cave_options;
  const uint32_t seed = options_.seabed.seed + 1000;
  // Rock texture: grey-brown, mottled at several scales.
  auto tex = std::make_shared<Texture>();
  tex->width = tex->height = 1024;
  tex->rgb.resize(1024 * 1024 * 3);
  for (int row = 0; row < 1024; ++row) {
    for (int col = 0; col < 1024; ++col) {
      const double u = col / 64.0, v = row / 64.0;
      const double m =
          0.45 + 0.35 * Fbm(u, v, 4, seed) + 0.25 * (ValueNoise(u * 8, v * 8, seed + 1) - 0.5);
      const double vein = std::abs(Fbm(u * 0.5, v * 0.5, 3, seed + 2) - 0.5) < 0.02 ? 0.7 : 1.0;
      uint8_t* p = &tex->rgb[(static_cast<size_t>(row) * 1024 + col) * 3];
      p[0] = static_cast<uint8_t>(std::clamp(0.50 * m * vein, 0.0, 1.0) * 255);
      p[1] = static_cast<uint8_t>(std::clamp(0.46 * m * vein, 0.0, 1.0) * 255);
      p[2] = static_cast<uint8_t>(std::clamp(0.40 * m * vein, 0.0, 1.0) * 255);
    }
  }
  Mesh mesh;
  Material rock;
  rock.albedo = {1, 1, 1};
  rock.textured = true;
  mesh.materials = {rock};
  mesh.texture = tex;
  const double step = 0.15;
  const int nx = static_cast<int>((c.x_end_m - c.x_begin_m) / step) + 1;
  const int ns = 24;  // across a wall's height, or the ceiling's width
  const double length = c.x_end_m - c.x_begin_m;
  // Three sheets: left wall, ceiling, right wall, each a grid (x, s) with s in [0, 1].
  for (int sheet = 0; sheet < 3; ++sheet) {
    const int base = static_cast<int>(mesh.positions.size());
    for (int i = 0; i < nx; ++i) {
      const double x = c.x_begin_m + i * step;
      const double yc = CaveCentreY(x);
      const double floor = seabed_.SmoothHeightAt(x, yc);
      for (int j = 0; j <= ns; ++j) {
        const double s = static_cast<double>(j) / ns;
        const double rough = 0.25 * (Fbm(x / 1.2, s * 3 + sheet * 10, 4, seed + 5) - 0.5);
        Eigen::Vector3d p;
        if (sheet == 1) {  // ceiling, from the left wall to the right wall
          const double y = yc + c.half_width_m * (1 - 2 * s);
          p = {x, y, floor + c.height_m + rough - 0.3 * (1 - std::pow(2 * s - 1, 2))};
        } else {  // walls from below the floor (buried) to the ceiling
          const double side = sheet == 0 ? 1.0 : -1.0;
          const double z = floor - 0.4 + s * (c.height_m + 0.4);
          p = {x, yc + side * (c.half_width_m + rough), z};
        }
        mesh.positions.push_back(p.cast<float>());
        mesh.uvs.emplace_back(static_cast<float>((x - c.x_begin_m) / length),
                              static_cast<float>(s));
      }
    }
    for (int i = 0; i + 1 < nx; ++i) {
      for (int j = 0; j < ns; ++j) {
        const int a = base + i * (ns + 1) + j, b = a + ns + 1;
        mesh.triangles.emplace_back(a, b, b + 1);
        mesh.triangles.emplace_back(a, b + 1, a + 1);
      }
    }
  }
  mesh.ComputeVertexNormals();
  return std::make_shared<const Mesh>(std::move(mesh));
}

}  // namespace egoexo::sim
