// The renderer interface: draws meshes placed in a z-up world from a pinhole camera.
//
// Threading: a Renderer is used by ONE thread at a time (the render thread). Render() itself
// spreads tiles over the renderer's own worker threads (`RendererOptions::num_threads`).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

#include "egoexo/common/camera.h"
#include "egoexo/common/transform.h"
#include "egoexo/renderer/image.h"
#include "egoexo/renderer/mesh.h"

namespace egoexo {

struct RendererOptions {
  int num_threads = 0;  // worker threads for tiles; 0 = all hardware threads
  int tile_px = 16;     // square tiles of this many pixels are the unit of parallel work
  void Check() const;   // throws InputError naming a bad value
};

// Simple lighting for exocentric views: downwelling light plus water attenuation.
// I = albedo * light * e^(-beta d) + water * (1 - e^(-beta d)), d = distance from the camera.
struct Shading {
  Eigen::Vector3f light_dir_world{0.3f, 0.2f, 1.0f};  // toward the light (normalised on use)
  float ambient = 0.35f;                              // light from all directions
  float diffuse = 0.75f;                              // Lambert term weight
  Eigen::Vector3f water_rgb{0.05f, 0.22f, 0.30f};     // backscatter / background colour
  float beta_per_m = 0.06f;                           // attenuation coefficient, 1/m
};

struct RenderCamera {
  Isometry3 T_world_cam = Isometry3::Identity();  // OpenCV camera frame to world
  PinholeIntrinsics K;
};

class Renderer {
 public:
  virtual ~Renderer() = default;

  // Adds a mesh placed by T_world_mesh and returns its handle. The mesh is shared, not copied.
  virtual int AddMesh(std::shared_ptr<const Mesh> mesh, const Isometry3& T_world_mesh) = 0;
  // Moves a mesh (cheap: meshes are instances).
  virtual void SetMeshPose(int handle, const Isometry3& T_world_mesh) = 0;
  // Hidden meshes are skipped by rays (cheap: no rebuild).
  virtual void SetMeshVisible(int handle, bool visible) = 0;
  virtual void SetShading(const Shading& shading) = 0;

  // Renders the scene into `out` (resized to the camera's size).
  virtual void Render(const RenderCamera& camera, ImageRgb8* out) = 0;

  virtual std::string name() const = 0;
};

// Embree 3 ray tracer. Throws InputError if Embree cannot start.
std::unique_ptr<Renderer> CreateEmbreeRenderer(const RendererOptions& options);

}  // namespace egoexo
