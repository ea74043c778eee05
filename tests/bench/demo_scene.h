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

// Adds the scene to `renderer`; the camera is `width` x `height`.
inline DemoScene AddDemoScene(Renderer* renderer, int width, int height) {
  const sim::Seabed& seabed = DemoSeabed();
  DemoScene s;
  renderer->AddMesh(seabed.mesh(), Isometry3::Identity(), Renderer::Motion::kStatic);
  renderer->AddMesh(seabed.guideline(), Isometry3::Identity(), Renderer::Motion::kStatic);
  s.T_world_body = sim::LawnmowerSurvey(seabed, {}).T_world_body(20.0);
  s.rov = renderer->AddMesh(MakeProceduralRov().mesh, s.T_world_body, Renderer::Motion::kMovable);
  OrbitParams orbit;
  orbit.target_world = s.T_world_body.translation();
  orbit.yaw_deg = 200;
  orbit.pitch_deg = 25;
  orbit.distance_m = 2.5;
  s.camera.T_world_cam = OrbitPose(orbit);
  s.camera.K = PinholeIntrinsics::FromVerticalFov(60, width, height);
  return s;
}

}  // namespace egoexo
