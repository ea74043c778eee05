// The renderer interface: draws meshes placed in a z-up world from a pinhole camera.
//
// Two backends (docs/BENCHMARKS.md "Render backends" compares them): Embree ray tracing on the
// CPU, and OpenGL ES 3 through a headless EGL context (a GPU's EGL device, or Mesa's llvmpipe on
// the CPU). They draw the same images (renderer/tests/egl_renderer_test.cc,
// tests/integration/backends.test.mjs).
//
// Threading: a Renderer is used by ONE thread at a time (any thread, but never two at once).
// Render() itself spreads the work over the backend's own threads (`RendererOptions::
// num_threads`: Embree's tiles, or llvmpipe's rasterizer threads).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "egoexo/common/camera.h"
#include "egoexo/common/image.h"
#include "egoexo/common/mesh.h"
#include "egoexo/common/transform.h"

namespace egoexo {

enum class RendererBackend { kEmbree, kEgl };
// "embree" / "egl"; none for another name.
std::optional<RendererBackend> ParseRendererBackend(const std::string& name);

struct RendererOptions {
  RendererBackend backend = RendererBackend::kEmbree;  // CreateRenderer's choice (--renderer)
  // EGL: "auto" (a GPU's EGL device if any, else Mesa's surfaceless platform), "device",
  // "surfaceless".
  std::string egl_platform = "auto";
  // Worker threads; 0 = all hardware threads. Embree: tiles in parallel. EGL on llvmpipe: its
  // rasterizer threads (LP_NUM_THREADS, fixed by the process's first EGL renderer).
  int num_threads = 0;
  int tile_px = 16;            // square tiles of this many pixels are the unit of parallel work
  bool packet_shading = true;  // shade 16-ray packets together where they hit one mesh (faster;
                               // off: every pixel by the scalar shader, the reference)
  void Check() const;          // throws InputError naming a bad value
};

// A lamp on the vehicle: a spot cone with a smooth edge, inverse-square falloff.
struct SpotLight {
  Eigen::Vector3f position_world = Eigen::Vector3f::Zero();
  Eigen::Vector3f direction_world = Eigen::Vector3f::UnitX();  // cone axis (normalised on use)
  float inner_deg = 25.0f;  // full intensity inside this half-angle
  float outer_deg = 45.0f;  // no light outside this half-angle
  float intensity = 1.0f;   // irradiance on a facing surface 1 m away, in albedo units
};

// Lighting and underwater image formation (the I = J e^(-beta d) +
// B (1 - e^(-beta d)), d = distance from the camera): J is the surface's albedo times the light it
// gets (ambient, downwelling, headlight, lamps, each lamp's light also attenuated on its way).
struct Shading {
  Eigen::Vector3f light_dir_world{0.3f, 0.2f, 1.0f};  // toward the downwelling light
  float ambient = 0.35f;                              // light from all directions
  float diffuse = 0.75f;                              // downwelling Lambert weight
  float headlight = 0.15f;                            // light from the camera itself
  std::vector<SpotLight> spots;                       // vehicle lamps (egocentric frames)
  Eigen::Vector3f water_rgb{0.05f, 0.22f, 0.30f};     // backscatter B and background colour
  float beta_per_m = 0.06f;                           // attenuation coefficient, 1/m
  // Rays stop here and see water (set it where e^(-beta d) is negligible: shorter rays are
  // cheaper). Infinity: no limit.
  float max_distance_m = std::numeric_limits<float>::infinity();
};

// Camera of a render: pose, intrinsics and (optional) radial-tangential distortion.
struct RenderCamera {
  Isometry3 T_world_cam = Isometry3::Identity();  // OpenCV camera frame to world
  PinholeIntrinsics K;
  RadTanDistortion distortion;  // zero: an ideal pinhole
};

class Renderer {
 public:
  virtual ~Renderer() = default;

  // Static meshes are placed once (fastest to trace); movable ones can be moved cheaply later.
  enum class Motion { kStatic, kMovable };

  // Adds a mesh placed by T_world_mesh and returns its handle. The mesh is shared, not copied.
  virtual int AddMesh(std::shared_ptr<const Mesh> mesh, const Isometry3& T_world_mesh,
                      Motion motion) = 0;
  // Moves a movable mesh (cheap: an Embree instance's transform, a GL uniform).
  virtual void SetMeshPose(int handle, const Isometry3& T_world_mesh) = 0;
  // Removes a mesh; its handle may be given to a later AddMesh. Cheap for movable meshes (an
  // instance leaves the top level); a static one makes the next render rebuild the world BVH.
  virtual void RemoveMesh(int handle) = 0;
  // Hidden meshes are skipped by rays (cheap: no rebuild).
  virtual void SetMeshVisible(int handle, bool visible) = 0;
  virtual void SetShading(const Shading& shading) = 0;

  // Distance along the unit ray to the first visible surface, if any (single ray; for picking,
  // altitude and tests, not for images).
  virtual std::optional<float> Intersect(const Eigen::Vector3f& origin_world,
                                         const Eigen::Vector3f& dir_world) = 0;

  // Renders the scene into `out` (resized to the camera's size).
  virtual void Render(const RenderCamera& camera, ImageRgb8* out) = 0;
  // The same, abandoned between tiles once `cancelled()` (called from the render's worker
  // threads: it must be thread-safe and cheap) returns true: then false, and `out` holds a
  // partial image that must not be shown (issue 24: a render whose view has been replaced). The
  // default (EGL: one draw call) renders whole and returns true.
  virtual bool RenderUnless(const RenderCamera& camera, ImageRgb8* out,
                            const std::function<bool()>& cancelled);

  // Draws the scene over `background` (the camera's size): pixels whose ray hits nothing keep
  // the background; hits are blended with it at `opacity` (1: opaque). The EOB composite uses
  // it to draw the ROV into a past camera frame.
  virtual void RenderOver(const RenderCamera& camera, const ImageRgb8& background, float opacity,
                          ImageRgb8* out) = 0;

  // Pipelined Render(): Submit() starts drawing the view and may return before it is done; the
  // next Collect() returns it. In between, the caller may do other work (encode the previous
  // image) or Submit() one more view: at most two are pending, collected in order. Scene changes
  // made after a Submit() do not alter that view. Embree renders in Submit() itself.
  virtual void Submit(const RenderCamera& camera);
  virtual void Collect(ImageRgb8* out);

  virtual std::string name() const = 0;    // "embree" or "egl"
  virtual std::string device() const = 0;  // what draws, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"

 private:
  std::vector<ImageRgb8> submitted_;  // the default Submit()'s images, oldest first
};

// Embree 3 ray tracer. Throws InputError if Embree cannot start.
std::unique_ptr<Renderer> CreateEmbreeRenderer(const RendererOptions& options);

// OpenGL ES 3 rasterizer in a headless EGL context of its own (on `options.egl_platform`).
// Throws InputError naming what is missing (no EGL, no surfaceless platform, no GLES 3 context,
// a shader that does not compile).
std::unique_ptr<Renderer> CreateEglRenderer(const RendererOptions& options);

// The backend `options.backend` names. If EGL cannot start, the Embree backend instead, with the
// reason in `*fallback_reason` (when given); it throws only if Embree cannot start either.
std::unique_ptr<Renderer> CreateRenderer(const RendererOptions& options,
                                         std::string* fallback_reason = nullptr);

}  // namespace egoexo
