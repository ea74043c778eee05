// The synthetic world of a dive: the seabed (with its guideline), a pipeline laid on it, and
// optionally a cave passage (two walls and a ceiling) so that non-ground surfaces exist.
// World frame: x east, y north, z up, metres. Deterministic from the seed; immutable once built,
// so any thread may read it.
#pragma once

#include <memory>
#include <vector>

#include "egoexo/common/mesh.h"
#include "egoexo/sim/seabed.h"

namespace egoexo::sim {

struct CaveOptions {
  double x_begin_m = -16.0, x_end_m = 16.0;  // the passage runs along x
  double half_width_m = 1.7;                 // centreline to wall
  double height_m = 2.6;                     // floor to ceiling
  double meander_m = 1.5;                    // amplitude of the centreline's sideways swing
  double meander_wavelength_m = 30.0;
};

struct WorldOptions {
  SeabedOptions seabed;
  bool pipeline = true;  // a pipe along the first survey leg (the paper's facility has one)
  double pipe_radius_m = 0.12;
  bool cave = false;  // walls and a ceiling along a passage
  CaveOptions cave_options;
  void Check() const;  // throws InputError
};

class World {
 public:
  explicit World(const WorldOptions& options);

  const Seabed& seabed() const { return seabed_; }
  // Everything to draw (seabed, guideline, pipeline, cave), in the world frame.
  const std::vector<std::shared_ptr<const Mesh>>& meshes() const { return meshes_; }
  const WorldOptions& options() const { return options_; }

  // The cave passage's centreline y at x, and whether (x, y) lies inside the passage.
  double CaveCentreY(double x_m) const;
  bool InsideCave(double x_m, double y_m) const;

 private:
  std::shared_ptr<const Mesh> MakePipeline() const;
  std::shared_ptr<const Mesh> MakeCave() const;

  WorldOptions options_;
  Seabed seabed_;
  std::vector<std::shared_ptr<const Mesh>> meshes_;
};

}  // namespace egoexo::sim
