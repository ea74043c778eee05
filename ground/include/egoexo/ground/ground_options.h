// Every tunable of the ground pipeline (docs/ARCHITECTURE.md "Frames and equations", "Ground
// fusion: beyond the paper"). Defaults are the paper's ("Implementation Details": tau = 0.10, 2000
// iterations,
// >= 50 inliers, stop at 80 %, normal within 60 deg of camera up, band 0.20, grid 0.01, at most
// 20000 triangles per frame). Lengths are in WORLD UNITS (`_u`): metres with true poses, SLAM units
// (initial median depth = 1) with monocular SLAM, as in the paper.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace egoexo::ground {

struct CandidateOptions {
  // Points must lie this far below the orientation-adjusted horizon (degrees of elevation; 0 =
  // anywhere on the ground side). The paper's "bottom band".
  double horizon_margin_deg = 0.0;
  double min_depth_u = 1e-3;  // in front of the camera (z_cam above this)
  int min_observations = 2;   // map points seen by fewer keyframes are too young to trust
  void Check() const;
};

struct PlaneOptions {
  double inlier_threshold_u = 0.10;  // RANSAC tau (point-to-plane distance)
  int max_iterations = 2000;
  int min_inliers = 50;
  double stop_inlier_ratio = 0.80;     // early stop once this fraction of candidates is explained
  double max_normal_angle_deg = 60.0;  // the normal stays within this of the camera's up (-y)
  double ground_band_u = 0.20;         // after the fit: points within this of the plane are ground
  uint64_t seed = 1;                   // RANSAC sampling (deterministic)
  void Check() const;
};

struct PatchOptions {
  double cell_u = 0.01;       // height-grid spacing in the plane frame
  int max_triangles = 20000;  // per frame; the grid is coarsened to stay under it
  // Ground points farther from the camera's foot than this many altitudes are left out of the
  // patch (not of the plane fit): beyond it the floor is seen at under ~18 deg, its texture is
  // smeared and its heights rest on few, badly triangulated points (a SLAM point's depth error
  // grows with the square of its range). Not in the paper (0 = no limit); 3 against 4 cuts the
  // fused height error on SLAM poses by 0.3-1 % of the altitude (docs/GROUND.md).
  double max_range_altitudes = 3.0;
  // And never farther than this (world units; 0 = no limit): bounds the work per keyframe when
  // the camera flies high (texels and tiles grow with the patch's area).
  double max_range_u = 6.0;
  // Points whose height departs from the median of their `outlier_neighbours` nearest
  // neighbours (in the plane) by more than `outlier_mads` robust standard deviations (1.4826
  // MAD over the patch) are left out: linear interpolation passes through every point, so one
  // badly triangulated point would raise a spike. Not in the paper; off by default, because it
  // also flattens objects on the floor such as a pipe (docs/GROUND.md has both measurements).
  double outlier_mads = 0.0;
  int outlier_neighbours = 8;
  void Check() const;
};

struct FusionOptions {
  double cell_u = 0.04;     // fused height-cell spacing in the ground frame
  int texels_per_cell = 2;  // colour resolution: texels per cell side, even (0.02 u texels)
  int tile_cells = 32;      // cells per tile side (a tile is the unit of renderer rebuilds)
  // A cell whose height samples disagree by more than this (weighted standard deviation) is a
  // hole: never drawn wrong.
  double hole_std_u = 0.05;
  // Patches (keyframes) that must cover a cell before it is drawn. 2: a height that a second
  // keyframe has not confirmed is not drawn (it would be drawn wrong where one keyframe's sparse
  // points are off, and a hole cannot be seen as one); the cost is one keyframe's delay at the
  // edge of what was seen. Not in the paper (docs/GROUND.md).
  int min_samples = 2;
  void Check() const;
};

struct GroundOptions {
  CandidateOptions candidates;
  PlaneOptions plane;
  PatchOptions patch;
  FusionOptions fusion;
  void Check() const;  // throws InputError naming the bad value
};

// Sets one option by its dotted name ("plane.inlier_threshold_u", "fusion.cell_u", ...; the
// fields above) from text. Throws InputError for an unknown name (listing the known ones) or a
// value that is not a number. Check() afterwards validates ranges.
void SetOption(GroundOptions* options, const std::string& name, const std::string& value);
// Every name SetOption knows, in declaration order.
std::vector<std::string> OptionNames();
// `options` with every length (`_u`) times `factor`: the paper's SLAM-unit values in a world of
// `factor` scene units per SLAM unit (docs/TELEMETRY.md "One metric world").
GroundOptions ScaledLengths(GroundOptions options, double factor);

}  // namespace egoexo::ground
