// bench_render's demo scene, shared by the render benchmarks: the simulator's 40 m seabed (142k
// triangles, 2048² texture), its guideline and the procedural ROV (movable), seen from the
// default orbit camera 2.5 m behind and 25° above the ROV.
#pragma once

#include "egoexo/renderer/procedural_rov.h"
#include "egoexo/renderer/renderer.h"
#include "egoexo/sim/path.h"
#include "egoexo/sim/seabed.h"

namespace egoexo {

inline const sim::Seabed& DemoSeabed() {
  static const sim::Seabed seabed{sim::SeabedOptions{}};
  return seabed;
}

struct DemoScene {
  Isometry3 T_world_body;  // where the ROV is
  int rov = -1;            // its handle
  RenderCamera camera;
};

// The default orbit camera: 2.5 m from `target_world`, 25° above it, at `yaw_deg`; 60° tall.
inline RenderCamera OrbitBenchCamera(const Eigen::Vector3d& target_world, int width, int height,
                                     double yaw_deg = 200) {
  OrbitParams orbit;
  orbit.target_world = target_world;
  orbit.yaw_deg = yaw_deg;
  orbit.pitch_deg = 25;
  orbit.distance_m = 2.5;
  RenderCamera camera;
  camera.T_world_cam = OrbitPose(orbit);
  camera.K = PinholeIntrinsics::FromVerticalFov(60, width, height);
  return camera;
}

// Adds the scene to `renderer`; the camera is `width` x `height`.
inline DemoScene AddDemoScene(Renderer* renderer, int width, int height) {
  const sim::Seabed& seabed = DemoSeabed();
  DemoScene s;
  renderer->AddMesh(seabed.mesh(), Isometry3::Identity(), Renderer::Motion::kStatic);
  renderer->AddMesh(seabed.guideline(), Isometry3::Identity(), Renderer::Motion::kStatic);
  s.T_world_body = sim::LawnmowerSurvey(seabed, {}).T_world_body(20.0);
  s.rov = renderer->AddMesh(MakeProceduralRov().mesh, s.T_world_body, Renderer::Motion::kMovable);
  s.camera = OrbitBenchCamera(s.T_world_body.translation(), width, height);
  return s;
}

}  // namespace egoexo
