#include "egoexo/sim/true_points.h"

#include <opencv2/imgproc.hpp>

#include "egoexo/sim/output.h"

namespace egoexo::sim {

std::vector<TruePoint> DetectTruePoints(DiveSimulator& sim, const DiveFrame& frame,
                                        const TruePointOptions& options) {
  cv::Mat grey;
  cv::cvtColor(ToBgr(frame.image), grey, cv::COLOR_BGR2GRAY);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(grey, corners, options.max_points, options.quality,
                          options.min_distance_px);
  const CameraModel camera = sim.camera();
  const Eigen::Vector3f origin = frame.T_world_cam.translation().cast<float>();
  std::vector<TruePoint> out;
  out.reserve(corners.size());
  for (const cv::Point2f& c : corners) {
    const Eigen::Vector2d uv(c.x, c.y);
    const Eigen::Vector3d ray_world = frame.T_world_cam.linear() * camera.Unproject(uv);
    const auto t = sim.renderer().Intersect(origin, ray_world.cast<float>());
    if (!t || *t > options.max_range_m) continue;
    out.push_back({frame.T_world_cam.translation() + ray_world.normalized() * double(*t), uv});
  }
  return out;
}

}  // namespace egoexo::sim
