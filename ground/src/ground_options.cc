#include "egoexo/ground/ground_options.h"

#include <cmath>
#include <string>

#include "egoexo/common/error.h"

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
}

void FusionOptions::Check() const {
  Require(cell_u > 0, "fusion.cell_u must be > 0");
  Require(texels_per_cell >= 1 && texels_per_cell <= 16, "fusion.texels_per_cell must be 1-16");
  Require(tile_cells >= 2 && tile_cells <= 256, "fusion.tile_cells must be 2-256");
  Require(hole_std_u > 0, "fusion.hole_std_u must be > 0");
  Require(min_samples >= 1, "fusion.min_samples must be >= 1");
}

void GroundOptions::Check() const {
  candidates.Check();
  plane.Check();
  patch.Check();
  fusion.Check();
}

}  // namespace egoexo::ground
