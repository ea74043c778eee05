#include "egoexo/sim/seabed.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "egoexo/common/error.h"
#include "egoexo/sim/noise.h"

namespace egoexo::sim {

void SeabedOptions::Check() const {
  if (!(size_m >= 2 && size_m <= 2000)) throw InputError("seabed size must be in [2, 2000] m");
  if (!(grid_step_m >= 0.01 && grid_step_m <= size_m / 4)) {
    throw InputError("seabed grid step must be in [0.01 m, size/4]");
  }
  if (size_m / grid_step_m > 4000) throw InputError("seabed grid over 4000 x 4000 vertices");
  if (texture_px < 16 || texture_px > 8192) throw InputError("seabed texture must be 16-8192 px");
  if (num_rocks < 0 || num_rocks > 10000) throw InputError("seabed rocks must be 0-10000");
}

namespace {
double SmoothStep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}
}  // namespace

Seabed::Seabed(const SeabedOptions& options) : options_(options) {
  options_.Check();
  Rng rng(options_.seed * 7919ull + 1);
  const double half = 0.5 * options_.size_m;
  for (int i = 0; i < options_.num_rocks; ++i) {
    Rock r;
    r.x_m = rng.Uniform(-half * 0.95, half * 0.95);
    r.y_m = rng.Uniform(-half * 0.95, half * 0.95);
    // Mostly small stones, a few boulders.
    const double size = rng.Uniform(0, 1);
    r.radius_m = 0.12 + 0.9 * size * size * size;
    r.height_m = r.radius_m * rng.Uniform(0.35, 0.7);
    rocks_.push_back(r);
  }

  // Height grid. Vertex (i, j) sits at x = -half + i * step, y = -half + j * step.
  n_ = static_cast<int>(std::round(options_.size_m / options_.grid_step_m)) + 1;
  const double step = options_.size_m / (n_ - 1);
  heights_.resize(static_cast<size_t>(n_) * n_);
  tbb::parallel_for(0, n_, [&](int j) {
    for (int i = 0; i < n_; ++i) {
      heights_[static_cast<size_t>(j) * n_ + i] =
          static_cast<float>(AnalyticHeight(-half + i * step, -half + j * step));
    }
  });

  Mesh mesh;
  Material sand;
  sand.albedo = {1, 1, 1};
  sand.textured = true;
  mesh.materials = {sand};
  mesh.positions.reserve(heights_.size());
  mesh.uvs.reserve(heights_.size());
  for (int j = 0; j < n_; ++j) {
    for (int i = 0; i < n_; ++i) {
      mesh.positions.emplace_back(static_cast<float>(-half + i * step),
                                  static_cast<float>(-half + j * step),
                                  heights_[static_cast<size_t>(j) * n_ + i]);
      mesh.uvs.emplace_back(static_cast<float>(i) / (n_ - 1), static_cast<float>(j) / (n_ - 1));
    }
  }
  // Each cell split along the diagonal from (i, j) to (i + 1, j + 1): HeightAt uses the same split.
  for (int j = 0; j + 1 < n_; ++j) {
    for (int i = 0; i + 1 < n_; ++i) {
      const int a = j * n_ + i, b = a + 1, c = a + n_, d = c + 1;
      mesh.triangles.emplace_back(a, b, d);
      mesh.triangles.emplace_back(a, d, c);
    }
  }
  mesh.ComputeVertexNormals();
  mesh.texture = MakeTexture();
  mesh_ = std::make_shared<const Mesh>(std::move(mesh));

  // The guideline: a gently curving cord along x, resting on the floor.
  std::vector<Eigen::Vector3f> line;
  for (double x = -half * 0.8; x <= half * 0.8; x += 0.1) {
    const double y = 0.6 * std::sin(x / 4.0) + 0.3 * std::sin(x / 1.7);
    line.emplace_back(static_cast<float>(x), static_cast<float>(y),
                      static_cast<float>(HeightAt(x, y) + options_.guideline_radius_m));
  }
  Material cord;
  cord.albedo = {0.95f, 0.85f, 0.15f};
  guideline_ = std::make_shared<const Mesh>(
      MakeTube(line, static_cast<float>(options_.guideline_radius_m), 6, cord));
}

double Seabed::RockHeight(double x, double y) const {
  double h = 0;
  for (const Rock& r : rocks_) {
    const double dx = x - r.x_m, dy = y - r.y_m;
    const double d2 = dx * dx + dy * dy;
    if (d2 >= r.radius_m * r.radius_m * 1.44) continue;
    // A rounded dome with a lumpy outline: the radius wobbles with the angle.
    const double wobble =
        0.8 + 0.4 * ValueNoise(std::atan2(dy, dx) * 1.5 + 10, r.x_m, options_.seed + 3);
    const double rr = r.radius_m * wobble;
    const double t = std::sqrt(d2) / rr;
    if (t < 1) h = std::max(h, r.height_m * std::sqrt(1 - t * t));
  }
  return h;
}

double Seabed::SmoothHeightAt(double x, double y) const {
  return options_.relief_m * (Fbm(x / 9.0, y / 9.0, 3, options_.seed) - 0.5) + 0.04 * x - 0.02 * y;
}

double Seabed::AnalyticHeight(double x, double y) const {
  // Ripples: crests across a slowly turning direction, wavelength ~0.7 m.
  const double dir = 0.5 + 0.6 * (Fbm(x / 15.0, y / 15.0, 2, options_.seed + 11) - 0.5);
  const double phase = (x * std::cos(dir) + y * std::sin(dir)) * (2 * M_PI / 0.7) +
                       4.0 * Fbm(x / 3.0, y / 3.0, 2, options_.seed + 12);
  const double ripples = options_.ripple_m * std::sin(phase);
  const double rough = 0.03 * (Fbm(x / 0.8, y / 0.8, 3, options_.seed + 13) - 0.5);
  return SmoothHeightAt(x, y) + ripples + rough + RockHeight(x, y);
}

double GridHeightAt(const float* heights, int cols, int rows, double origin_x, double origin_y,
                    double step, double x, double y) {
  const double gx = std::clamp((x - origin_x) / step, 0.0, cols - 1.0);
  const double gy = std::clamp((y - origin_y) / step, 0.0, rows - 1.0);
  const int i = std::min(static_cast<int>(gx), cols - 2),
            j = std::min(static_cast<int>(gy), rows - 2);
  const double fx = gx - i, fy = gy - j;
  auto h = [&](int ii, int jj) {
    return static_cast<double>(heights[static_cast<size_t>(jj) * cols + ii]);
  };
  // Triangles (a, b, d) below the diagonal (fx >= fy) and (a, d, c) above it.
  if (fx >= fy)
    return h(i, j) + fx * (h(i + 1, j) - h(i, j)) + fy * (h(i + 1, j + 1) - h(i + 1, j));
  return h(i, j) + fy * (h(i, j + 1) - h(i, j)) + fx * (h(i + 1, j + 1) - h(i, j + 1));
}

double Seabed::HeightAt(double x, double y) const {
  const double half = 0.5 * options_.size_m;
  return GridHeightAt(heights_.data(), n_, n_, -half, -half, grid_step_m(), x, y);
}

std::shared_ptr<const Texture> Seabed::MakeTexture() const {
  auto tex = std::make_shared<Texture>();
  const int n = options_.texture_px;
  tex->width = tex->height = n;
  tex->rgb.resize(static_cast<size_t>(n) * n * 3);
  const double half = 0.5 * options_.size_m;
  const uint32_t s = options_.seed;
  tbb::parallel_for(0, n, [&](int row) {
    for (int col = 0; col < n; ++col) {
      // Texel centre in world coordinates (uv = (i + 0.5) / n maps to x = -half + u * size).
      const double x = -half + (col + 0.5) / n * options_.size_m;
      const double y = -half + (row + 0.5) / n * options_.size_m;
      // Sand: several scales of variation, darker in the ripple troughs.
      const double large = Fbm(x / 6.0, y / 6.0, 3, s + 21);
      const double medium = Fbm(x / 0.6, y / 0.6, 3, s + 22);
      const double fine = Fbm(x / 0.06, y / 0.06, 2, s + 23);
      double shade = 0.55 + 0.35 * large + 0.25 * (medium - 0.5) + 0.25 * (fine - 0.5);
      double r = 0.78 * shade, g = 0.70 * shade, b = 0.52 * shade;
      // Pebbles and shells: sparse dark or bright specks of a few centimetres.
      const double speck = ValueNoise(x / 0.04, y / 0.04, s + 24);
      if (speck > 0.93) r *= 0.55, g *= 0.55, b *= 0.6;
      if (speck < 0.04)
        r = std::min(1.0, r * 1.35), g = std::min(1.0, g * 1.3), b = std::min(1.0, b * 1.25);
      // Algae patches: greenish-brown stains.
      const double algae = SmoothStep(0.62, 0.75, Fbm(x / 2.5, y / 2.5, 3, s + 25));
      r = r * (1 - 0.5 * algae) + 0.20 * 0.5 * algae;
      g = g * (1 - 0.5 * algae) + 0.30 * 0.5 * algae;
      b = b * (1 - 0.5 * algae) + 0.12 * 0.5 * algae;
      // Rocks: grey-brown, mottled.
      const double rock = RockHeight(x, y);
      if (rock > 0.005) {
        const double m = 0.5 + 0.5 * Fbm(x / 0.15, y / 0.15, 3, s + 26);
        const double k = SmoothStep(0.005, 0.03, rock);
        r = r * (1 - k) + k * 0.42 * m;
        g = g * (1 - k) + k * 0.40 * m;
        b = b * (1 - k) + k * 0.36 * m;
      }
      uint8_t* p = &tex->rgb[(static_cast<size_t>(row) * n + col) * 3];
      p[0] = static_cast<uint8_t>(std::clamp(r, 0.0, 1.0) * 255 + 0.5);
      p[1] = static_cast<uint8_t>(std::clamp(g, 0.0, 1.0) * 255 + 0.5);
      p[2] = static_cast<uint8_t>(std::clamp(b, 0.0, 1.0) * 255 + 0.5);
    }
  });
  return tex;
}

}  // namespace egoexo::sim
