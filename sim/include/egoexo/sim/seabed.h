// The synthetic seabed: a textured height field with relief, sand ripples and rocks, plus a
// guideline (cave line) laid on the floor. World frame: x east, y north, z up, metres; the
// square [-size/2, size/2]^2 centred at the origin. Deterministic from the seed.
//
// Built once (about a second), then immutable: any thread may read it.
#pragma once

#include <memory>
#include <vector>

#include "egoexo/common/mesh.h"

namespace egoexo::sim {

struct SeabedOptions {
  uint32_t seed = 7;
  double size_m = 40.0;       // side of the square seabed
  double grid_step_m = 0.15;  // height-field vertex spacing (40 m: 71k vertices, 142k triangles)
  int texture_px = 2048;      // texture side (40 m: 2 cm per texel)
  double relief_m = 0.8;      // peak-to-peak height of the large-scale relief
  double ripple_m = 0.02;     // sand ripple amplitude
  int num_rocks = 70;         // rocks and boulders scattered over the floor
  double guideline_radius_m = 0.008;
  void Check() const;  // throws InputError
};

struct Rock {
  double x_m, y_m, radius_m, height_m;
};

// Height at (x, y) of a regular height grid triangulated like the seabed mesh (each cell split
// along its (i, j)-(i+1, j+1) diagonal), so it is exactly the drawn surface. Vertex (i, j) is at
// (origin_x + i step, origin_y + j step); `heights` is row-major in j. Clamped at the edges.
double GridHeightAt(const float* heights, int cols, int rows, double origin_x_m, double origin_y_m,
                    double step_m, double x_m, double y_m);

class Seabed {
 public:
  explicit Seabed(const SeabedOptions& options);

  // Height of the rendered surface at (x, y): the mesh's own linear interpolation, so it is the
  // exact ground truth of what the renderer draws. Outside the square: the nearest edge height.
  double HeightAt(double x_m, double y_m) const;
  // The large-scale relief only (no ripples or rocks): what a vehicle path follows.
  double SmoothHeightAt(double x_m, double y_m) const;

  const std::shared_ptr<const Mesh>& mesh() const { return mesh_; }
  const std::shared_ptr<const Mesh>& guideline() const { return guideline_; }
  const std::vector<Rock>& rocks() const { return rocks_; }
  const SeabedOptions& options() const { return options_; }
  // The vertex grid: grid_n() x grid_n() heights, row-major in y, from (-size/2, -size/2).
  int grid_n() const { return n_; }
  double grid_step_m() const { return options_.size_m / (n_ - 1); }
  const std::vector<float>& grid_heights() const { return heights_; }

 private:
  double AnalyticHeight(double x_m, double y_m) const;
  double RockHeight(double x_m, double y_m) const;
  std::shared_ptr<const Texture> MakeTexture() const;

  SeabedOptions options_;
  std::vector<Rock> rocks_;
  int n_ = 0;                   // vertices per side
  std::vector<float> heights_;  // n_ x n_ grid, row-major in y
  std::shared_ptr<const Mesh> mesh_;
  std::shared_ptr<const Mesh> guideline_;
};

}  // namespace egoexo::sim
