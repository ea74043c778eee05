#include "egoexo/renderer/mesh_file.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <assimp/Importer.hpp>
#include <cmath>
#include <filesystem>

#include "egoexo/common/error.h"

namespace egoexo {

void MeshFileOptions::Check() const {
  if (!(scale > 0 && scale < 1e6)) throw InputError("model scale must be > 0");
  if (!rotate_deg.allFinite()) throw InputError("model rotation must be finite");
}

Mesh LoadMeshFile(const std::string& path, const MeshFileOptions& options) {
  options.Check();
  if (!std::filesystem::is_regular_file(path)) {
    throw InputError("model file '" + path + "' does not exist");
  }
  Assimp::Importer importer;
  // Flatten the node hierarchy into world-space meshes of triangles with normals.
  const aiScene* scene = importer.ReadFile(
      path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_GenSmoothNormals |
                aiProcess_PreTransformVertices | aiProcess_SortByPType);
  if (!scene || !scene->mRootNode) {
    throw InputError("cannot read model '" + path + "': " + importer.GetErrorString());
  }
  constexpr double kDeg = M_PI / 180.0;
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(options.rotate_deg.z() * kDeg, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(options.rotate_deg.y() * kDeg, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(options.rotate_deg.x() * kDeg, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  Mesh out;
  out.materials.clear();
  for (unsigned m = 0; m < scene->mNumMaterials; ++m) {
    Material mat;
    mat.albedo = options.default_rgb;
    aiColor4D c;
    if (scene->mMaterials[m]->Get(AI_MATKEY_BASE_COLOR, c) == AI_SUCCESS ||
        scene->mMaterials[m]->Get(AI_MATKEY_COLOR_DIFFUSE, c) == AI_SUCCESS) {
      mat.albedo = {c.r, c.g, c.b};
    }
    out.materials.push_back(mat);
  }
  if (out.materials.empty()) out.materials.push_back(Material{options.default_rgb});
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
    const aiMesh* mesh = scene->mMeshes[i];
    if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;  // points, lines
    const int base = static_cast<int>(out.positions.size());
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D& p = mesh->mVertices[v];
      out.positions.push_back((R * Eigen::Vector3d(p.x, p.y, p.z) * options.scale).cast<float>());
      const aiVector3D n = mesh->HasNormals() ? mesh->mNormals[v] : aiVector3D(0, 0, 1);
      out.normals.push_back((R * Eigen::Vector3d(n.x, n.y, n.z)).normalized().cast<float>());
    }
    const uint16_t material =
        static_cast<uint16_t>(std::min<unsigned>(mesh->mMaterialIndex, out.materials.size() - 1));
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;
      out.triangles.emplace_back(base + static_cast<int>(face.mIndices[0]),
                                 base + static_cast<int>(face.mIndices[1]),
                                 base + static_cast<int>(face.mIndices[2]));
      out.material_ids.push_back(material);
    }
  }
  if (out.triangles.empty()) throw InputError("model '" + path + "' has no triangles");
  for (const auto& n : out.normals) {
    if (!n.allFinite()) {
      // Degenerate normals from the file: fall back to computed ones.
      out.ComputeVertexNormals();
      break;
    }
  }
  if (options.center) {
    Eigen::Vector3f lo = out.positions[0], hi = lo;
    for (const auto& p : out.positions) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const Eigen::Vector3f centre = 0.5f * (lo + hi);
    for (auto& p : out.positions) p -= centre;
  }
  return out;
}

}  // namespace egoexo
