// The fused ground (docs/ARCHITECTURE.md "Ground fusion: beyond the paper"): a sparse map of
// fixed-size tiles in a ground frame (z up). Each height cell keeps a weighted mean height, its
// variance and its weight; each texel a weighted mean colour. A patch updates only the cells it
// covers, weighted by viewing distance and angle; a cell whose heights disagree is a hole, never
// drawn wrong. Changed tiles are listed so that only they are rebuilt for the renderer; memory
// grows with the area seen, not with time.
//
// Threading: one thread (the ground thread) mutates a GroundMap; the meshes it builds are
// immutable and may go to any thread.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "egoexo/common/mesh.h"
#include "egoexo/ground/ground_options.h"
#include "egoexo/ground/patch.h"

namespace egoexo::ground {

// A tile's position in the ground frame: tile (tx, ty) covers cells [tx N, (tx + 1) N) x ...
struct TileKey {
  int32_t tx = 0, ty = 0;
  bool operator==(const TileKey&) const = default;
  int64_t Packed() const { return (static_cast<int64_t>(tx) << 32) | static_cast<uint32_t>(ty); }
};
struct TileKeyHash {
  size_t operator()(const TileKey& k) const { return std::hash<int64_t>()(k.Packed()); }
};

struct IntegrateStats {
  int cells_updated = 0;
  int texels_updated = 0;
  int tiles_touched = 0;
};

class GroundMap {
 public:
  explicit GroundMap(const FusionOptions& options);

  // The ground frame is fixed once, from the first plane (z = its normal).
  bool has_frame() const { return has_frame_; }
  void SetFrame(const Isometry3& T_world_ground);
  const Isometry3& T_world_ground() const { return T_world_ground_; }

  // Fuses `patch`, seen from T_world_cam in `image_bgr` (8-bit BGR, sampled bilinearly).
  IntegrateStats Integrate(const GroundPatch& patch, const cv::Mat& image_bgr,
                           const Isometry3& T_world_cam, const ProjectFn& project);

  // The fused height (ground frame z) at ground-frame (x, y), if that cell is drawn.
  std::optional<double> HeightAt(double x_g, double y_g) const;
  // Tiles changed since the last call (including neighbours whose seams changed).
  std::vector<TileKey> TakeChangedTiles();
  // The tile's textured mesh in the GROUND frame (place it with T_world_ground); null when the
  // tile has no drawable cell.
  std::shared_ptr<const Mesh> BuildTileMesh(const TileKey& key) const;

  struct CellView {  // one cell, for evaluation
    double x_g, y_g, z_g, std_u;
    bool drawn;
  };
  std::vector<CellView> Cells() const;  // every cell with at least one sample
  size_t num_tiles() const { return tiles_.size(); }
  size_t memory_bytes() const;
  const FusionOptions& options() const { return options_; }

 private:
  struct Cell {
    float weight = 0, mean = 0, m2 = 0;  // weighted Welford: variance = m2 / weight
    uint16_t samples = 0;
  };
  struct Texel {
    float weight = 0;
    float rgb[3] = {0, 0, 0};
  };
  struct Tile {
    std::vector<Cell> cells;    // N x N, row-major in y
    std::vector<Texel> texels;  // (N T) x (N T)
  };
  Tile& TileAt(const TileKey& key);
  const Cell* CellAt(int64_t cx, int64_t cy) const;    // global cell index
  const Texel* TexelAt(int64_t gx, int64_t gy) const;  // global texel index
  bool Drawn(const Cell& c) const;
  void MarkChanged(const TileKey& key);

  FusionOptions options_;
  bool has_frame_ = false;
  Isometry3 T_world_ground_ = Isometry3::Identity();
  std::unordered_map<TileKey, Tile, TileKeyHash> tiles_;
  std::unordered_set<TileKey, TileKeyHash> changed_;
};

}  // namespace egoexo::ground
