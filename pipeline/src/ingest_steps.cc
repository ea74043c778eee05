#include "egoexo/pipeline/ingest_steps.h"

#include "egoexo/common/time.h"
#include "egoexo/sim/true_points.h"

namespace egoexo::pipeline {

namespace {

std::shared_ptr<CameraFrame> MakeCameraFrame(std::vector<uint8_t> jpeg, int width, int height,
                                             float encode_ms, const CameraFrameInfo& info) {
  auto encoded = std::make_shared<EncodedFrame>();
  encoded->jpeg = std::move(jpeg);
  encoded->width = width;
  encoded->height = height;
  encoded->quality = info.quality;
  encoded->render_ms = info.render_ms;
  encoded->encode_ms = encode_ms;
  encoded->capture_time_ns = WallClockNs();
  encoded->mode = proto::ViewMode::kEgo;
  auto frame = std::make_shared<CameraFrame>();
  frame->number = info.number;
  frame->t_s = info.t_s;
  frame->pose_valid = info.pose_valid;
  frame->T_world_cam = info.T_world_cam;
  frame->jpeg = std::move(encoded);
  return frame;
}

}  // namespace

std::shared_ptr<const CameraFrame> CameraFrameFromJpeg(std::vector<uint8_t> jpeg, int width,
                                                       int height, const CameraFrameInfo& info) {
  return MakeCameraFrame(std::move(jpeg), width, height, 0, info);
}

std::shared_ptr<const CameraFrame> EncodeCameraFrame(JpegCodec& codec, const ImageRgb8& image,
                                                     const CameraFrameInfo& info) {
  std::vector<uint8_t> jpeg;
  const double t0 = SteadySeconds();
  codec.Encode(image, info.quality, &jpeg);
  const auto encode_ms = static_cast<float>((SteadySeconds() - t0) * 1e3);
  auto frame = MakeCameraFrame(std::move(jpeg), image.width, image.height, encode_ms, info);
  frame->exposure = ClassifyExposure(image);  // a white or black picture is an alarm (issue 23)
  return frame;
}

proto::SceneTracking SceneTrackingOf(slam::TrackingState state) {
  switch (state) {
    case slam::TrackingState::kInitializing:
      return proto::SceneTracking::kInitializing;
    case slam::TrackingState::kTracking:
      return proto::SceneTracking::kTracking;
    case slam::TrackingState::kLost:
      return proto::SceneTracking::kLost;
    case slam::TrackingState::kRelocalized:
      return proto::SceneTracking::kRelocalized;
  }
  return proto::SceneTracking::kLost;
}

std::shared_ptr<const SlamStatus> SlamStatusOf(const slam::FrameResult& result,
                                               const slam::MapSnapshot* map) {
  auto status = std::make_shared<SlamStatus>();
  status->state = slam::ToString(result.state);
  status->map_id = result.map_id;
  if (map && map->map_id == result.map_id) {
    status->keyframes = static_cast<int>(map->keyframes.size());
    status->map_points = static_cast<int>(map->points.size());
  }
  status->tracked_points = result.tracked_points;
  status->track_ms = result.track_ms;
  return status;
}

std::optional<double> AltitudeAboveGround(const ground::GroundSnapshot* ground,
                                          const Eigen::Vector3d& c_world,
                                          std::optional<uint32_t> map_id) {
  if (!ground || !ground->last.success) return std::nullopt;
  if (map_id && ground->last.map_id != *map_id) return std::nullopt;
  return ground->last.plane.SignedDistance(c_world);
}

ground::GroundInput TrueGroundInput(sim::DiveSimulator& sim, const sim::DiveFrame& frame,
                                    const cv::Mat& image_bgr, uint64_t* next_point_id) {
  ground::GroundInput input;
  input.frame_index = static_cast<uint64_t>(frame.index);
  input.t_s = frame.t_s;
  input.image_bgr = image_bgr;
  input.T_world_cam = frame.T_world_cam;
  for (const sim::TruePoint& p : sim::DetectTruePoints(sim, frame))
    input.points.push_back({(*next_point_id)++, p.p_world, 99});
  return input;
}

}  // namespace egoexo::pipeline
