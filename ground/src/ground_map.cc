#include "egoexo/ground/ground_map.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "egoexo/common/check.h"

namespace egoexo::ground {
namespace {

int64_t FloorDiv(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// Bilinear BGR sample at pixel (u, v) (inside the image), as linear-ish RGB in [0, 1].
Eigen::Vector3f SampleBgr(const cv::Mat& image, const Eigen::Vector2d& uv) {
  const double x = std::clamp(uv.x(), 0.0, image.cols - 1.0);
  const double y = std::clamp(uv.y(), 0.0, image.rows - 1.0);
  const int x0 = std::min(static_cast<int>(x), image.cols - 2 < 0 ? 0 : image.cols - 2);
  const int y0 = std::min(static_cast<int>(y), image.rows - 2 < 0 ? 0 : image.rows - 2);
  const int x1 = std::min(x0 + 1, image.cols - 1), y1 = std::min(y0 + 1, image.rows - 1);
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const auto* r0 = image.ptr<cv::Vec3b>(y0);
  const auto* r1 = image.ptr<cv::Vec3b>(y1);
  Eigen::Vector3f rgb;
  for (int k = 0; k < 3; ++k) {
    const float top = r0[x0][2 - k] * (1 - fx) + r0[x1][2 - k] * fx;
    const float bottom = r1[x0][2 - k] * (1 - fx) + r1[x1][2 - k] * fx;
    rgb[k] = (top * (1 - fy) + bottom * fy) / 255.0f;
  }
  return rgb;
}

// Visits the points of a regular lattice (spacing s, offset s/2: centres of cells of size s)
// inside triangle (a, b, c) in the xy plane, giving barycentric weights. Each lattice point is
// visited at most once per call thanks to `seen` (a bitmap over the patch's bounding box).
struct Lattice {
  double s;
  int64_t x0, y0;  // lattice index of the bitmap's corner
  int64_t w, h;
  std::vector<uint8_t> seen;
  Lattice(double spacing, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) : s(spacing) {
    x0 = static_cast<int64_t>(std::floor(lo.x() / s)) - 1;
    y0 = static_cast<int64_t>(std::floor(lo.y() / s)) - 1;
    w = static_cast<int64_t>(std::floor(hi.x() / s)) + 2 - x0;
    h = static_cast<int64_t>(std::floor(hi.y() / s)) + 2 - y0;
    seen.assign(static_cast<size_t>(w * h), 0);
  }
  template <typename F>
  void Raster(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
              F&& visit) {
    const double det = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (std::abs(det) < 1e-18) return;
    const double minx = std::min({a.x(), b.x(), c.x()}), maxx = std::max({a.x(), b.x(), c.x()});
    const double miny = std::min({a.y(), b.y(), c.y()}), maxy = std::max({a.y(), b.y(), c.y()});
    const int64_t ix0 = static_cast<int64_t>(std::ceil(minx / s - 0.5));
    const int64_t ix1 = static_cast<int64_t>(std::floor(maxx / s - 0.5));
    const int64_t iy0 = static_cast<int64_t>(std::ceil(miny / s - 0.5));
    const int64_t iy1 = static_cast<int64_t>(std::floor(maxy / s - 0.5));
    for (int64_t iy = iy0; iy <= iy1; ++iy) {
      for (int64_t ix = ix0; ix <= ix1; ++ix) {
        const double px = (ix + 0.5) * s, py = (iy + 0.5) * s;
        const double w1 = ((px - a.x()) * (c.y() - a.y()) - (py - a.y()) * (c.x() - a.x())) / det;
        const double w2 = ((b.x() - a.x()) * (py - a.y()) - (b.y() - a.y()) * (px - a.x())) / det;
        const double w0 = 1 - w1 - w2;
        constexpr double kEps = -1e-9;
        if (w0 < kEps || w1 < kEps || w2 < kEps) continue;
        const int64_t bx = ix - x0, by = iy - y0;
        if (bx < 0 || by < 0 || bx >= w || by >= h) continue;
        uint8_t& mark = seen[static_cast<size_t>(by * w + bx)];
        if (mark) continue;
        mark = 1;
        visit(ix, iy, Eigen::Vector3d(px, py, w0 * a.z() + w1 * b.z() + w2 * c.z()));
      }
    }
  }
};

}  // namespace

GroundMap::GroundMap(const FusionOptions& options) : options_(options) { options_.Check(); }

void GroundMap::SetFrame(const Isometry3& T_world_ground) {
  EGOEXO_CHECK(!has_frame_);
  T_world_ground_ = T_world_ground;
  has_frame_ = true;
}

GroundMap::Tile& GroundMap::TileAt(const TileKey& key) {
  auto [it, inserted] = tiles_.try_emplace(key);
  if (inserted) {
    const size_t n = options_.tile_cells, t = n * options_.texels_per_cell;
    it->second.cells.resize(n * n);
    it->second.texels.resize(t * t);
  }
  return it->second;
}

const GroundMap::Cell* GroundMap::CellAt(int64_t cx, int64_t cy) const {
  const int64_t n = options_.tile_cells;
  const TileKey key{static_cast<int32_t>(FloorDiv(cx, n)), static_cast<int32_t>(FloorDiv(cy, n))};
  const auto it = tiles_.find(key);
  if (it == tiles_.end()) return nullptr;
  return &it->second.cells[static_cast<size_t>((cy - key.ty * n) * n + (cx - key.tx * n))];
}

const GroundMap::Texel* GroundMap::TexelAt(int64_t gx, int64_t gy) const {
  const int64_t t = static_cast<int64_t>(options_.tile_cells) * options_.texels_per_cell;
  const TileKey key{static_cast<int32_t>(FloorDiv(gx, t)), static_cast<int32_t>(FloorDiv(gy, t))};
  const auto it = tiles_.find(key);
  if (it == tiles_.end()) return nullptr;
  return &it->second.texels[static_cast<size_t>((gy - key.ty * t) * t + (gx - key.tx * t))];
}

bool GroundMap::Drawn(const Cell& c) const {
  return c.samples >= options_.min_samples && c.weight > 0 &&
         c.m2 / c.weight <= options_.hole_std_u * options_.hole_std_u;
}

void GroundMap::MarkChanged(const TileKey& key) { changed_.insert(key); }

IntegrateStats GroundMap::Integrate(const GroundPatch& patch, const cv::Mat& image_bgr,
                                    const Isometry3& T_world_cam, const ProjectFn& project) {
  EGOEXO_CHECK(has_frame_);
  EGOEXO_CHECK(image_bgr.type() == CV_8UC3);
  IntegrateStats stats;
  const Isometry3 T_ground_world = T_world_ground_.inverse();
  const Isometry3 T_cam_world = T_world_cam.inverse();
  const Eigen::Vector3d c_world = T_world_cam.translation();
  const Eigen::Vector3d up_world = T_world_ground_.linear().col(2);
  // Patch vertices in the ground frame.
  std::vector<Eigen::Vector3d> g(patch.h.size());
  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  for (const Eigen::Vector3i& t : patch.triangles) {
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d& q = g[t[k]];
      q = T_ground_world * patch.VertexWorld(t[k]);
      lo = lo.cwiseMin(q.head<2>());
      hi = hi.cwiseMax(q.head<2>());
    }
  }
  if (patch.triangles.empty()) return stats;
  // The weight of a sample at p_ground: viewed head-on and close counts most (cos / d^2).
  const auto weight_of = [&](const Eigen::Vector3d& p_world) {
    const Eigen::Vector3d ray = p_world - c_world;
    const double d2 = std::max(ray.squaredNorm(), 1e-12);
    return static_cast<float>(std::abs(ray.dot(up_world)) / std::sqrt(d2) / d2);
  };
  const int64_t n = options_.tile_cells;
  const int64_t tpc = options_.texels_per_cell;
  const int64_t nt = n * tpc;
  std::unordered_set<TileKey, TileKeyHash> touched;
  // Marks the tile of lattice point (ix, iy) (tile side `side` points) and the neighbours whose
  // seam (the first `seam` rows/columns) it lies in. Neighbouring points mostly repeat the last
  // answer, so it is remembered.
  struct Last {
    TileKey key;
    int flags = -1;
    Tile* tile = nullptr;  // unordered_map nodes stay put when others are inserted
  } last_cell, last_texel;
  // `far` rows/columns at the high side matter to the neighbours there too (the vertex normals
  // are central differences across the seam).
  const auto mark = [&](int64_t ix, int64_t iy, int64_t side, int64_t seam, int64_t far,
                        Last* last) {
    const TileKey key{static_cast<int32_t>(FloorDiv(ix, side)),
                      static_cast<int32_t>(FloorDiv(iy, side))};
    const int64_t lx = ix - key.tx * side, ly = iy - key.ty * side;
    const int dx = lx < seam ? -1 : (lx >= side - far ? 1 : 0);
    const int dy = ly < seam ? -1 : (ly >= side - far ? 1 : 0);
    const int flags = (dx + 1) | ((dy + 1) << 2);
    if (last->flags == flags && last->key == key) return key;
    last->key = key;
    last->flags = flags;
    last->tile = &TileAt(key);
    touched.insert(key);
    MarkChanged(key);
    if (dx) MarkChanged({key.tx + dx, key.ty});
    if (dy) MarkChanged({key.tx, key.ty + dy});
    if (dx && dy) MarkChanged({key.tx + dx, key.ty + dy});
    return key;
  };

  Lattice cells(options_.cell_u, lo, hi);
  Lattice texels(options_.cell_u / tpc, lo, hi);
  for (const Eigen::Vector3i& t : patch.triangles) {
    cells.Raster(g[t[0]], g[t[1]], g[t[2]], [&](int64_t ix, int64_t iy, const Eigen::Vector3d& p) {
      const float w = weight_of(T_world_ground_ * p);
      if (!(w > 0)) return;
      const TileKey key = mark(ix, iy, n, 2, 1, &last_cell);
      Cell& c =
          last_cell.tile->cells[static_cast<size_t>((iy - key.ty * n) * n + (ix - key.tx * n))];
      const float z = static_cast<float>(p.z());
      const float w_new = c.weight + w;
      const float delta = z - c.mean;
      c.mean += delta * w / w_new;
      c.m2 += w * delta * (z - c.mean);
      c.weight = w_new;
      if (c.samples < UINT16_MAX) ++c.samples;
      ++stats.cells_updated;
    });
    texels.Raster(g[t[0]], g[t[1]], g[t[2]], [&](int64_t ix, int64_t iy, const Eigen::Vector3d& p) {
      const Eigen::Vector3d p_world = T_world_ground_ * p;
      const Eigen::Vector3d p_cam = T_cam_world * p_world;
      if (p_cam.z() <= 0) return;
      const Eigen::Vector2d uv = project(p_cam);
      if (!(uv.x() >= 0 && uv.y() >= 0 && uv.x() <= image_bgr.cols - 1 &&
            uv.y() <= image_bgr.rows - 1)) {
        return;
      }
      const float w = weight_of(p_world);
      if (!(w > 0)) return;
      const TileKey key = mark(ix, iy, nt, tpc, 0, &last_texel);
      Texel& x = last_texel.tile
                     ->texels[static_cast<size_t>((iy - key.ty * nt) * nt + (ix - key.tx * nt))];
      const Eigen::Vector3f rgb = SampleBgr(image_bgr, uv);
      const float w_new = x.weight + w;
      for (int k = 0; k < 3; ++k) x.rgb[k] += (rgb[k] - x.rgb[k]) * w / w_new;
      x.weight = w_new;
      ++stats.texels_updated;
    });
  }
  stats.tiles_touched = static_cast<int>(touched.size());
  return stats;
}

std::optional<double> GroundMap::HeightAt(double x_g, double y_g) const {
  const Cell* c = CellAt(static_cast<int64_t>(std::floor(x_g / options_.cell_u)),
                         static_cast<int64_t>(std::floor(y_g / options_.cell_u)));
  if (!c || !Drawn(*c)) return std::nullopt;
  return c->mean;
}

std::vector<TileKey> GroundMap::TakeChangedTiles() {
  std::vector<TileKey> out;
  for (const TileKey& k : changed_) {
    if (tiles_.count(k)) out.push_back(k);
  }
  changed_.clear();
  std::sort(out.begin(), out.end(),
            [](const TileKey& a, const TileKey& b) { return a.Packed() < b.Packed(); });
  return out;
}

std::shared_ptr<const Mesh> GroundMap::BuildTileMesh(const TileKey& key) const {
  const int n = options_.tile_cells;
  const int tpc = options_.texels_per_cell;
  const double s = options_.cell_u;
  auto mesh = std::make_shared<Mesh>();
  // Vertices at the centres of cells 0..N of this tile (the last row and column are the
  // neighbours' first: the seam).
  std::vector<int> index((n + 1) * (n + 1), -1);
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const int64_t cx = int64_t(key.tx) * n + i, cy = int64_t(key.ty) * n + j;
      const Cell* c = CellAt(cx, cy);
      if (!c || !Drawn(*c)) continue;
      index[j * (n + 1) + i] = static_cast<int>(mesh->positions.size());
      mesh->positions.emplace_back(static_cast<float>((cx + 0.5) * s),
                                   static_cast<float>((cy + 0.5) * s), c->mean);
      mesh->uvs.emplace_back(static_cast<float>(i) / n, static_cast<float>(j) / n);
    }
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      // The quad's ring, counter-clockwise seen from above: (i,j) (i+1,j) (i+1,j+1) (i,j+1).
      const int ring[4] = {index[j * (n + 1) + i], index[j * (n + 1) + i + 1],
                           index[(j + 1) * (n + 1) + i + 1], index[(j + 1) * (n + 1) + i]};
      const int valid = (ring[0] >= 0) + (ring[1] >= 0) + (ring[2] >= 0) + (ring[3] >= 0);
      if (valid == 4) {
        mesh->triangles.emplace_back(ring[0], ring[1], ring[2]);
        mesh->triangles.emplace_back(ring[0], ring[2], ring[3]);
      } else if (valid == 3) {
        int tri[3], k = 0;
        for (int r = 0; r < 4; ++r) {
          if (ring[r] >= 0) tri[k++] = ring[r];
        }
        mesh->triangles.emplace_back(tri[0], tri[1], tri[2]);
      }
    }
  }
  if (mesh->triangles.empty()) return nullptr;
  // The texture spans cell centre 0 to cell centre N: N * T texels, sampled from the fused
  // texels (which may lie in the neighbour tiles).
  const int side = n * tpc;
  auto texture = std::make_shared<Texture>();
  texture->width = texture->height = side;
  texture->rgb.assign(static_cast<size_t>(side) * side * 3, 0);
  std::vector<float> rgb(static_cast<size_t>(side) * side * 3, 0.0f);
  std::vector<uint8_t> filled(static_cast<size_t>(side) * side, 0);
  const double texel = s / tpc;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int count = 0;
  for (int b = 0; b < side; ++b) {
    for (int a = 0; a < side; ++a) {
      const double x = (int64_t(key.tx) * n + 0.5) * s + (a + 0.5) * texel;
      const double y = (int64_t(key.ty) * n + 0.5) * s + (b + 0.5) * texel;
      const Texel* t = TexelAt(static_cast<int64_t>(std::floor(x / texel)),
                               static_cast<int64_t>(std::floor(y / texel)));
      if (!t || t->weight <= 0) continue;
      const size_t k = static_cast<size_t>(b) * side + a;
      for (int c = 0; c < 3; ++c) rgb[3 * k + c] = t->rgb[c];
      filled[k] = 1;
      sum += Eigen::Vector3d(t->rgb[0], t->rgb[1], t->rgb[2]);
      ++count;
    }
  }
  // Texels no frame saw (at the edges of what was seen) take their neighbours' colour, then the
  // tile's mean: a drawn cell never shows black.
  for (int pass = 0; pass < 3; ++pass) {
    std::vector<uint8_t> next = filled;
    for (int b = 0; b < side; ++b) {
      for (int a = 0; a < side; ++a) {
        const size_t k = static_cast<size_t>(b) * side + a;
        if (filled[k]) continue;
        float acc[3] = {0, 0, 0};
        int m = 0;
        const int da[4] = {1, -1, 0, 0}, db[4] = {0, 0, 1, -1};
        for (int q = 0; q < 4; ++q) {
          const int aa = a + da[q], bb = b + db[q];
          if (aa < 0 || bb < 0 || aa >= side || bb >= side) continue;
          const size_t kk = static_cast<size_t>(bb) * side + aa;
          if (!filled[kk]) continue;
          for (int c = 0; c < 3; ++c) acc[c] += rgb[3 * kk + c];
          ++m;
        }
        if (m == 0) continue;
        for (int c = 0; c < 3; ++c) rgb[3 * k + c] = acc[c] / m;
        next[k] = 1;
      }
    }
    filled.swap(next);
  }
  const Eigen::Vector3d mean =
      count > 0 ? Eigen::Vector3d(sum / count) : Eigen::Vector3d(0.5, 0.5, 0.5);
  for (size_t k = 0; k < filled.size(); ++k) {
    for (int c = 0; c < 3; ++c) {
      const double v = filled[k] ? rgb[3 * k + c] : mean[c];
      texture->rgb[3 * k + c] = static_cast<uint8_t>(std::clamp(v * 255.0 + 0.5, 0.0, 255.0));
    }
  }
  mesh->texture = std::move(texture);
  Material material;
  material.albedo = Eigen::Vector3f::Ones();
  material.textured = true;
  mesh->materials = {material};
  // Normals from the fused height field by central differences, across tile borders, so that
  // both tiles at a seam shade it alike (a per-mesh average would crease every border).
  mesh->normals.resize(mesh->positions.size());
  const auto height = [&](int64_t cx, int64_t cy) -> std::optional<float> {
    const Cell* c = CellAt(cx, cy);
    if (!c || !Drawn(*c)) return std::nullopt;
    return c->mean;
  };
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const int v = index[j * (n + 1) + i];
      if (v < 0) continue;
      const int64_t cx = int64_t(key.tx) * n + i, cy = int64_t(key.ty) * n + j;
      const float z = mesh->positions[v].z();
      const auto slope = [&](std::optional<float> lo, std::optional<float> hi) {
        if (lo && hi) return (*hi - *lo) / static_cast<float>(2 * s);
        if (hi) return (*hi - z) / static_cast<float>(s);
        if (lo) return (z - *lo) / static_cast<float>(s);
        return 0.0f;
      };
      const float gx = slope(height(cx - 1, cy), height(cx + 1, cy));
      const float gy = slope(height(cx, cy - 1), height(cx, cy + 1));
      mesh->normals[v] = Eigen::Vector3f(-gx, -gy, 1.0f).normalized();
    }
  }
  return mesh;
}

std::vector<GroundMap::CellView> GroundMap::Cells() const {
  std::vector<CellView> out;
  const int64_t n = options_.tile_cells;
  for (const auto& [key, tile] : tiles_) {
    for (int64_t j = 0; j < n; ++j) {
      for (int64_t i = 0; i < n; ++i) {
        const Cell& c = tile.cells[static_cast<size_t>(j * n + i)];
        if (c.samples == 0) continue;
        out.push_back({(key.tx * n + i + 0.5) * options_.cell_u,
                       (key.ty * n + j + 0.5) * options_.cell_u, c.mean,
                       std::sqrt(std::max(0.0f, c.m2 / c.weight)), Drawn(c)});
      }
    }
  }
  return out;
}

size_t GroundMap::memory_bytes() const {
  const size_t n = options_.tile_cells, t = n * options_.texels_per_cell;
  return tiles_.size() * (sizeof(Tile) + n * n * sizeof(Cell) + t * t * sizeof(Texel) + 32);
}

}  // namespace egoexo::ground
