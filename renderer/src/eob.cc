#include "egoexo/renderer/eob.h"

#include <cstdio>
#include <string>

namespace egoexo {

std::optional<Eigen::Vector2d> ProjectIntoPastFrame(const CameraModel& camera,
                                                    const Isometry3& T_world_cam_r,
                                                    const Isometry3& T_world_body_c,
                                                    const Eigen::Vector3d& p_body) {
  const Eigen::Vector3d p_world = T_world_body_c * p_body;
  const Eigen::Vector3d p_r =
      T_world_cam_r.linear().transpose() * (p_world - T_world_cam_r.translation());
  if (p_r.z() <= 1e-6) return std::nullopt;
  return camera.Project(p_r);
}

Eigen::Vector3d PaperEq1(const Isometry3& T_world_cam_r, const Isometry3& T_world_cam_c,
                         const Eigen::Vector3d& p_cam_c) {
  return T_world_cam_r.linear().inverse() * T_world_cam_c.linear() * p_cam_c +
         (T_world_cam_c.translation() - T_world_cam_r.translation());
}

EobCompositor::EobCompositor(std::shared_ptr<const Mesh> model_body,
                             const RendererOptions& options) {
  std::string fallback_reason;
  renderer_ = CreateRenderer(options, &fallback_reason);
  if (!fallback_reason.empty()) {
    std::fprintf(stderr, "egoexo: the EOB compositor renders with Embree: %s\n",
                 fallback_reason.c_str());
  }
  model_ =
      renderer_->AddMesh(std::move(model_body), Isometry3::Identity(), Renderer::Motion::kMovable);
  Shading shading;  // clear water: the model must stand out in a dark past frame
  shading.beta_per_m = 0.02f;
  shading.ambient = 0.45f;
  shading.headlight = 0.3f;
  renderer_->SetShading(shading);
}

EobCompositor::~EobCompositor() = default;

void EobCompositor::Compose(const ImageRgb8& past_frame, const CameraModel& camera,
                            const Isometry3& T_world_cam_r, const Isometry3& T_world_body,
                            float opacity, ImageRgb8* out) {
  renderer_->SetMeshPose(model_, T_world_body);
  RenderCamera rc;
  rc.T_world_cam = T_world_cam_r;
  rc.K = camera.K;
  rc.distortion = camera.distortion;
  renderer_->RenderOver(rc, past_frame, opacity, out);
}

}  // namespace egoexo
