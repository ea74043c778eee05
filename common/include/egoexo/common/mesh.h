// Triangle meshes with materials and an optional texture: what every renderer backend draws.
// Immutable once built; shared between threads as shared_ptr<const Mesh>.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "egoexo/common/transform.h"

namespace egoexo {

struct Texture {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // row-major RGB8; row 0 is v = 0
};

struct Material {
  Eigen::Vector3f albedo{0.7f, 0.7f, 0.7f};  // linear RGB in [0, 1]
  float emission = 0.0f;                     // > 0: drawn self-lit (lamps), unaffected by light
  bool textured = false;                     // albedo multiplies the mesh texture at the uv
};

struct Mesh {
  std::vector<Eigen::Vector3f> positions;  // mesh frame, metres
  std::vector<Eigen::Vector3f> normals;    // per vertex (optional: empty = flat shading)
  std::vector<Eigen::Vector2f> uvs;        // per vertex (needed by textured materials)
  std::vector<Eigen::Vector3i> triangles;  // vertex indices, counter-clockwise seen from outside
  std::vector<uint16_t> material_ids;      // per triangle (empty = material 0)
  std::vector<Material> materials{Material{}};
  std::shared_ptr<const Texture> texture;  // used by materials with `textured`

  size_t num_triangles() const { return triangles.size(); }
  // Appends `other` transformed by T_this_other, remapping its materials after ours.
  void Append(const Mesh& other, const Isometry3& T_this_other);
  // Per-vertex normals as area-weighted averages of the triangle normals.
  void ComputeVertexNormals();
};

// Builders for simple solids in their own frame, one material each (used by the procedural ROV
// and the synthetic world).
Mesh MakeBox(const Eigen::Vector3f& size_m, const Material& material);
// Cylinder along its local x axis, centred at the origin, capped.
Mesh MakeCylinder(float radius_m, float length_m, int segments, const Material& material);
Mesh MakeSphere(float radius_m, int segments, const Material& material);
// Tube of radius `radius_m` through `points` (a polyline), open ends.
// `count` points sampled on `mesh`'s surface (area-weighted, deterministic from `seed`), each
// drawn as a small octahedron of radius `radius_m` in its triangle's material: the paper's
// point-cloud ROV (it samples 10,000 points).
Mesh SamplePointCloud(const Mesh& mesh, int count, float radius_m, uint64_t seed = 1);

Mesh MakeTube(const std::vector<Eigen::Vector3f>& points, float radius_m, int segments,
              const Material& material);

// A terrain of `cells_x` x `cells_y` square cells of `cell_m` metres (2 triangles each), centred
// on the origin, z = height_m(x, y); uvs span [0, 1] over it, vertex normals; textured with
// `texture` when given (the material then has `textured`). Benchmarks and backend tests use it.
Mesh MakeHeightField(int cells_x, int cells_y, float cell_m,
                     const std::function<float(float x_m, float y_m)>& height_m,
                     std::shared_ptr<const Texture> texture, const Material& material);

}  // namespace egoexo
