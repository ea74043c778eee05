// EOB ("eye on the back", the paper's EgoExo view): the ROV drawn into the camera frame it took
// `f` frames ago, as if a second camera had followed it. docs/ARCHITECTURE.md "Frames and
// equations":
//   P_w = T_world_body(c) P_b             (the ROV's current pose; P_b in the FLU body frame)
//   P_r = R_r^T (P_w - t_r)               (T_world_cam(r) = [R_r | t_r], the past camera)
//   u   = project(P_r) with the calibration's distortion; points with z <= 0 are not drawn.
// The paper's Eq. 1, P_r = (R_r^-1 R_c) P + (t_c - t_r), is only right when R_r = I: not used.
#pragma once

#include <memory>
#include <optional>

#include "egoexo/common/camera.h"
#include "egoexo/common/image.h"
#include "egoexo/common/mesh.h"
#include "egoexo/common/transform.h"
#include "egoexo/renderer/renderer.h"

namespace egoexo {

// Pixel of a body point in the past frame r, or none if it is behind that camera. Pure geometry.
std::optional<Eigen::Vector2d> ProjectIntoPastFrame(const CameraModel& camera,
                                                    const Isometry3& T_world_cam_r,
                                                    const Isometry3& T_world_body_c,
                                                    const Eigen::Vector3d& p_body);

// The paper's Eq. 1 as printed, for the test that documents its error: p_cam_c (a point in the
// current camera frame) mapped to the reference camera frame as (R_r^-1 R_c) p + (t_c - t_r).
Eigen::Vector3d PaperEq1(const Isometry3& T_world_cam_r, const Isometry3& T_world_cam_c,
                         const Eigen::Vector3d& p_cam_c);

// Draws a vehicle model into past frames. Owns a ray tracer holding only the model, so the
// picture's own content is never re-rendered. Threading: one thread at a time.
class EobCompositor {
 public:
  EobCompositor(std::shared_ptr<const Mesh> model_body, const RendererOptions& options);
  ~EobCompositor();

  // `past_frame` was taken by `camera` at T_world_cam_r; the model is drawn at T_world_body,
  // z-buffered (ray traced), lit simply, blended at `opacity`.
  void Compose(const ImageRgb8& past_frame, const CameraModel& camera,
               const Isometry3& T_world_cam_r, const Isometry3& T_world_body, float opacity,
               ImageRgb8* out);

 private:
  std::unique_ptr<Renderer> renderer_;
  int model_ = -1;
};

}  // namespace egoexo
