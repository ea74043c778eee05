#include "egoexo/ground/ground_options.h"

#include <cmath>
#include <string>
#include <type_traits>

#include "egoexo/common/error.h"
#include "egoexo/common/parse.h"

namespace egoexo::ground {
namespace {

void Require(bool ok, const std::string& what) {
  if (!ok) throw InputError("ground option " + what);
}

}  // namespace

void CandidateOptions::Check() const {
  Require(horizon_margin_deg >= 0 && horizon_margin_deg < 90,
          "candidates.horizon_margin_deg must be within [0, 90)");
  Require(min_depth_u >= 0, "candidates.min_depth_u must be >= 0");
  Require(min_observations >= 0, "candidates.min_observations must be >= 0");
}

void PlaneOptions::Check() const {
  Require(inlier_threshold_u > 0, "plane.inlier_threshold_u must be > 0");
  Require(max_iterations >= 1, "plane.max_iterations must be >= 1");
  Require(min_inliers >= 3, "plane.min_inliers must be >= 3");
  Require(stop_inlier_ratio > 0 && stop_inlier_ratio <= 1,
          "plane.stop_inlier_ratio must be within (0, 1]");
  Require(max_normal_angle_deg > 0 && max_normal_angle_deg <= 90,
          "plane.max_normal_angle_deg must be within (0, 90]");
  Require(ground_band_u > 0, "plane.ground_band_u must be > 0");
}

void PatchOptions::Check() const {
  Require(cell_u > 0, "patch.cell_u must be > 0");
  Require(max_triangles >= 2, "patch.max_triangles must be >= 2");
  Require(max_range_altitudes >= 0, "patch.max_range_altitudes must be >= 0");
  Require(max_range_u >= 0, "patch.max_range_u must be >= 0");
  Require(outlier_mads >= 0, "patch.outlier_mads must be >= 0");
  Require(outlier_neighbours >= 2 && outlier_neighbours <= 64,
          "patch.outlier_neighbours must be 2-64");
}

void FusionOptions::Check() const {
  Require(cell_u > 0, "fusion.cell_u must be > 0");
  // Even: a tile's texture starts half a cell (a whole number of texels) into its first cell.
  Require(texels_per_cell >= 2 && texels_per_cell <= 16 && texels_per_cell % 2 == 0,
          "fusion.texels_per_cell must be even, 2-16");
  Require(tile_cells >= 2 && tile_cells <= 256, "fusion.tile_cells must be 2-256");
  Require(hole_std_u > 0, "fusion.hole_std_u must be > 0");
  Require(min_samples >= 1, "fusion.min_samples must be >= 1");
}

namespace {

template <typename F>
void ForEachField(GroundOptions* o, F&& f) {
  f("candidates.horizon_margin_deg", &o->candidates.horizon_margin_deg);
  f("candidates.min_depth_u", &o->candidates.min_depth_u);
  f("candidates.min_observations", &o->candidates.min_observations);
  f("plane.inlier_threshold_u", &o->plane.inlier_threshold_u);
  f("plane.max_iterations", &o->plane.max_iterations);
  f("plane.min_inliers", &o->plane.min_inliers);
  f("plane.stop_inlier_ratio", &o->plane.stop_inlier_ratio);
  f("plane.max_normal_angle_deg", &o->plane.max_normal_angle_deg);
  f("plane.ground_band_u", &o->plane.ground_band_u);
  f("patch.cell_u", &o->patch.cell_u);
  f("patch.max_triangles", &o->patch.max_triangles);
  f("patch.max_range_altitudes", &o->patch.max_range_altitudes);
  f("patch.max_range_u", &o->patch.max_range_u);
  f("patch.outlier_mads", &o->patch.outlier_mads);
  f("patch.outlier_neighbours", &o->patch.outlier_neighbours);
  f("fusion.cell_u", &o->fusion.cell_u);
  f("fusion.texels_per_cell", &o->fusion.texels_per_cell);
  f("fusion.tile_cells", &o->fusion.tile_cells);
  f("fusion.hole_std_u", &o->fusion.hole_std_u);
  f("fusion.min_samples", &o->fusion.min_samples);
}

}  // namespace

void SetOption(GroundOptions* options, const std::string& name, const std::string& value) {
  bool found = false;
  const auto set = [&](const char* n, auto* field) {
    if (name != n) return;
    found = true;
    const double v = ParseNumber("ground option " + name, value);
    if constexpr (std::is_same_v<std::remove_pointer_t<decltype(field)>, int>) {
      if (v != std::floor(v)) throw InputError("ground option " + name + " must be an integer");
      *field = static_cast<int>(v);
    } else {
      *field = v;
    }
  };
  ForEachField(options, set);
  if (!found) {
    std::string known;
    for (const std::string& n : OptionNames()) known += (known.empty() ? "" : ", ") + n;
    throw InputError("unknown ground option '" + name + "' (known: " + known + ")");
  }
}

std::vector<std::string> OptionNames() {
  std::vector<std::string> names;
  GroundOptions o;
  ForEachField(&o, [&](const char* n, auto*) { names.push_back(n); });
  return names;
}

void GroundOptions::Check() const {
  candidates.Check();
  plane.Check();
  patch.Check();
  fusion.Check();
}

GroundOptions ScaledLengths(GroundOptions o, double factor) {
  o.candidates.min_depth_u *= factor;
  o.plane.inlier_threshold_u *= factor;
  o.plane.ground_band_u *= factor;
  o.patch.cell_u *= factor;
  o.patch.max_range_u *= factor;
  o.fusion.cell_u *= factor;
  o.fusion.hole_std_u *= factor;
  return o;
}

}  // namespace egoexo::ground
