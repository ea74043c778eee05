// The benchmarks' synthetic dive: 240 frames of the demo's lawnmower survey at 15 fps, with the
// simulator's true poses, the true points of every 5th frame as ground keyframes and the
// simulated sensors. Built once per process (about 10 s).
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "egoexo/common/camera.h"
#include "egoexo/common/image.h"
#include "egoexo/ground/ground_fusion.h"
#include "egoexo/sim/dive.h"
#include "egoexo/sim/output.h"
#include "egoexo/sim/telemetry.h"
#include "egoexo/sim/true_points.h"

namespace egoexo {

struct Dive {
  CameraModel camera;
  std::vector<ground::GroundInput> keyframes;  // true poses and points, every 5th frame
  std::vector<cv::Mat> frames;                 // every frame (for SLAM)
  std::vector<double> t_s;
  std::vector<Isometry3> T_world_cam, T_world_body;  // truth, every frame
  ImageRgb8 past;                                    // a camera frame to draw the ROV into
  std::vector<telemetry::TelemetryRow> telemetry;    // the simulated sensors, every frame
  Isometry3 T_body_cam;
};

inline const Dive& MakeDive() {
  static Dive dive = [] {
    sim::DiveOptions o;
    o.render_threads = 0;
    o.camera.fps = 15;
    sim::DiveSimulator sim(o);
    Dive d;
    d.camera = sim.camera();
    d.T_body_cam = sim.T_body_cam();
    const sim::SimulatedTelemetry telemetry(sim.world(), sim.path(), sim::SimTelemetryOptions{});
    for (int k = 0; k < 240; ++k) {
      d.telemetry.push_back(telemetry.At(sim.Pose(k).t_s));
      const sim::DiveFrame f = sim.Render(k);
      d.frames.push_back(sim::ToBgr(f.image));
      d.t_s.push_back(f.t_s);
      d.T_world_cam.push_back(f.T_world_cam);
      d.T_world_body.push_back(f.T_world_body);
      if (k == 0) d.past = f.image;
      if (k % 5 != 0) continue;
      ground::GroundInput in;
      in.frame_index = k;
      in.t_s = f.t_s;
      in.image_bgr = d.frames.back();
      in.T_world_cam = f.T_world_cam;
      uint64_t id = 0;
      for (const auto& p : sim::DetectTruePoints(sim, f))
        in.points.push_back({id++, p.p_world, 99});
      d.keyframes.push_back(std::move(in));
    }
    return d;
  }();
  return dive;
}

}  // namespace egoexo
