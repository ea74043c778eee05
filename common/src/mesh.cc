#include "egoexo/common/mesh.h"

#include <algorithm>
#include <cmath>

#include "egoexo/common/check.h"

namespace egoexo {

void Mesh::Append(const Mesh& other, const Isometry3& T_this_other) {
  const Eigen::Matrix3f R = T_this_other.linear().cast<float>();
  const Eigen::Vector3f t = T_this_other.translation().cast<float>();
  const int vertex_offset = static_cast<int>(positions.size());
  const uint16_t material_offset = static_cast<uint16_t>(materials.size());
  // Normals: keep them all or none, so per-vertex indexing stays valid.
  const bool keep_normals =
      normals.size() == positions.size() && other.normals.size() == other.positions.size();
  if (!keep_normals) normals.clear();
  for (size_t i = 0; i < other.positions.size(); ++i) {
    positions.push_back(R * other.positions[i] + t);
    if (keep_normals) normals.push_back(R * other.normals[i]);
  }
  if (uvs.size() == static_cast<size_t>(vertex_offset) &&
      other.uvs.size() == other.positions.size()) {
    uvs.insert(uvs.end(), other.uvs.begin(), other.uvs.end());
  } else {
    uvs.clear();
  }
  if (material_ids.empty()) material_ids.assign(triangles.size(), 0);
  for (size_t i = 0; i < other.triangles.size(); ++i) {
    triangles.push_back(other.triangles[i] + Eigen::Vector3i::Constant(vertex_offset));
    material_ids.push_back(material_offset +
                           (other.material_ids.empty() ? 0 : other.material_ids[i]));
  }
  materials.insert(materials.end(), other.materials.begin(), other.materials.end());
}

void Mesh::ComputeVertexNormals() {
  normals.assign(positions.size(), Eigen::Vector3f::Zero());
  for (const auto& tri : triangles) {
    const Eigen::Vector3f n = (positions[tri[1]] - positions[tri[0]])
                                  .cross(positions[tri[2]] - positions[tri[0]]);  // 2 * area
    for (int k = 0; k < 3; ++k) normals[tri[k]] += n;
  }
  for (auto& n : normals) {
    const float len = n.norm();
    n = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::UnitZ();
  }
}

Mesh MakeBox(const Eigen::Vector3f& size_m, const Material& material) {
  Mesh m;
  m.materials = {material};
  const Eigen::Vector3f h = 0.5f * size_m;
  // Four vertices per face so that faces stay flat-shaded.
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign = -1; sign <= 1; sign += 2) {
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      Eigen::Vector3f n = Eigen::Vector3f::Zero();
      n[axis] = static_cast<float>(sign);
      const int base = static_cast<int>(m.positions.size());
      const float su[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
      for (int k = 0; k < 4; ++k) {
        Eigen::Vector3f p;
        p[axis] = sign * h[axis];
        p[a] = su[k] * h[a];
        p[b] = sv[k] * h[b];
        m.positions.push_back(p);
        m.normals.push_back(n);
      }
      // (a, b, axis) is right-handed, so counter-clockwise in (a, b) faces +axis.
      if (sign > 0) {
        m.triangles.emplace_back(base, base + 1, base + 2);
        m.triangles.emplace_back(base, base + 2, base + 3);
      } else {
        m.triangles.emplace_back(base, base + 2, base + 1);
        m.triangles.emplace_back(base, base + 3, base + 2);
      }
    }
  }
  return m;
}

Mesh MakeCylinder(float radius_m, float length_m, int segments, const Material& material) {
  EGOEXO_CHECK(segments >= 3);
  Mesh m;
  m.materials = {material};
  const float hx = 0.5f * length_m;
  for (int i = 0; i < segments; ++i) {  // side: two rings with outward normals
    const float a = 2.0f * static_cast<float>(M_PI) * i / segments;
    const Eigen::Vector3f n(0, std::cos(a), std::sin(a));
    m.positions.emplace_back(-hx, radius_m * n.y(), radius_m * n.z());
    m.positions.emplace_back(hx, radius_m * n.y(), radius_m * n.z());
    m.normals.push_back(n);
    m.normals.push_back(n);
  }
  for (int i = 0; i < segments; ++i) {
    const int j = (i + 1) % segments;
    m.triangles.emplace_back(2 * i, 2 * j, 2 * j + 1);
    m.triangles.emplace_back(2 * i, 2 * j + 1, 2 * i + 1);
  }
  for (int side = -1; side <= 1; side += 2) {  // caps
    const int centre = static_cast<int>(m.positions.size());
    const Eigen::Vector3f n(static_cast<float>(side), 0, 0);
    m.positions.emplace_back(side * hx, 0, 0);
    m.normals.push_back(n);
    for (int i = 0; i < segments; ++i) {
      const float a = 2.0f * static_cast<float>(M_PI) * i / segments;
      m.positions.emplace_back(side * hx, radius_m * std::cos(a), radius_m * std::sin(a));
      m.normals.push_back(n);
    }
    for (int i = 0; i < segments; ++i) {
      const int p = centre + 1 + i, q = centre + 1 + (i + 1) % segments;
      if (side > 0)
        m.triangles.emplace_back(centre, p, q);
      else
        m.triangles.emplace_back(centre, q, p);
    }
  }
  return m;
}

Mesh MakeSphere(float radius_m, int segments, const Material& material) {
  EGOEXO_CHECK(segments >= 3);
  Mesh m;
  m.materials = {material};
  const int rings = segments / 2 + 1;
  for (int r = 0; r <= rings; ++r) {
    const float theta = static_cast<float>(M_PI) * r / rings;  // from +z down to -z
    for (int s = 0; s <= segments; ++s) {
      const float phi = 2.0f * static_cast<float>(M_PI) * s / segments;
      const Eigen::Vector3f n(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                              std::cos(theta));
      m.positions.push_back(radius_m * n);
      m.normals.push_back(n);
    }
  }
  const int row = segments + 1;
  for (int r = 0; r < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const int a = r * row + s, b = a + row;
      m.triangles.emplace_back(a, b, b + 1);
      m.triangles.emplace_back(a, b + 1, a + 1);
    }
  }
  return m;
}

Mesh SamplePointCloud(const Mesh& mesh, int count, float radius_m, uint64_t seed) {
  EGOEXO_CHECK(count > 0 && radius_m > 0 && !mesh.triangles.empty());
  // Cumulative triangle areas, then inverse-CDF sampling with a SplitMix64 stream.
  std::vector<double> cumulative;
  cumulative.reserve(mesh.triangles.size());
  double total = 0;
  for (const auto& t : mesh.triangles) {
    total += 0.5 * (mesh.positions[t[1]] - mesh.positions[t[0]])
                       .cross(mesh.positions[t[2]] - mesh.positions[t[0]])
                       .norm();
    cumulative.push_back(total);
  }
  uint64_t state = seed;
  auto uniform = [&state]() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * (1.0 / 9007199254740992.0);
  };
  Mesh out;
  out.materials = mesh.materials;
  const Eigen::Vector3f axes[6] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                   {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
  static const int kFaces[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                                   {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (int i = 0; i < count; ++i) {
    const size_t t =
        std::min<size_t>(std::lower_bound(cumulative.begin(), cumulative.end(), uniform() * total) -
                             cumulative.begin(),
                         mesh.triangles.size() - 1);
    double a = uniform(), b = uniform();
    if (a + b > 1) a = 1 - a, b = 1 - b;  // uniform on the triangle
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3f p =
        mesh.positions[tri[0]] +
        static_cast<float>(a) * (mesh.positions[tri[1]] - mesh.positions[tri[0]]) +
        static_cast<float>(b) * (mesh.positions[tri[2]] - mesh.positions[tri[0]]);
    const int base = static_cast<int>(out.positions.size());
    for (const auto& axis : axes) {
      out.positions.push_back(p + radius_m * axis);
      out.normals.push_back(axis);
    }
    const uint16_t material = mesh.material_ids.empty() ? 0 : mesh.material_ids[t];
    for (const auto& f : kFaces) {
      out.triangles.emplace_back(base + f[0], base + f[1], base + f[2]);
      out.material_ids.push_back(material);
    }
  }
  return out;
}

Mesh MakeTube(const std::vector<Eigen::Vector3f>& points, float radius_m, int segments,
              const Material& material) {
  EGOEXO_CHECK(points.size() >= 2 && segments >= 3);
  Mesh m;
  m.materials = {material};
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f tangent =
        (points[std::min(i + 1, points.size() - 1)] - points[i > 0 ? i - 1 : 0]).normalized();
    Eigen::Vector3f side = tangent.cross(Eigen::Vector3f::UnitZ());
    if (side.norm() < 1e-6f) side = tangent.cross(Eigen::Vector3f::UnitX());
    side.normalize();
    const Eigen::Vector3f up = side.cross(tangent);
    for (int s = 0; s < segments; ++s) {
      const float a = 2.0f * static_cast<float>(M_PI) * s / segments;
      const Eigen::Vector3f n = std::cos(a) * side + std::sin(a) * up;
      m.positions.push_back(points[i] + radius_m * n);
      m.normals.push_back(n);
    }
  }
  for (size_t i = 0; i + 1 < points.size(); ++i) {
    for (int s = 0; s < segments; ++s) {
      const int a = static_cast<int>(i) * segments + s;
      const int b = static_cast<int>(i) * segments + (s + 1) % segments;
      m.triangles.emplace_back(a, a + segments, b + segments);
      m.triangles.emplace_back(a, b + segments, b);
    }
  }
  return m;
}

Mesh MakeHeightField(int cells_x, int cells_y, float cell_m,
                     const std::function<float(float x_m, float y_m)>& height_m,
                     std::shared_ptr<const Texture> texture, const Material& material) {
  EGOEXO_CHECK(cells_x > 0 && cells_y > 0 && cell_m > 0);
  Mesh m;
  m.materials = {material};
  m.materials[0].textured = texture != nullptr;
  m.texture = std::move(texture);
  const int nx = cells_x + 1, ny = cells_y + 1;
  m.positions.reserve(static_cast<size_t>(nx) * ny);
  m.uvs.reserve(m.positions.capacity());
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const float x = (i - 0.5f * cells_x) * cell_m, y = (j - 0.5f * cells_y) * cell_m;
      m.positions.emplace_back(x, y, height_m(x, y));
      m.uvs.emplace_back(static_cast<float>(i) / cells_x, static_cast<float>(j) / cells_y);
    }
  }
  m.triangles.reserve(2 * static_cast<size_t>(cells_x) * cells_y);
  for (int j = 0; j < cells_y; ++j) {
    for (int i = 0; i < cells_x; ++i) {
      const int a = j * nx + i, b = a + 1, c = a + nx, d = c + 1;
      m.triangles.emplace_back(a, b, d);  // counter-clockwise seen from above (+z)
      m.triangles.emplace_back(a, d, c);
    }
  }
  m.ComputeVertexNormals();
  return m;
}

}  // namespace egoexo
