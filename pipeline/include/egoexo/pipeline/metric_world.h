// A metric, level world for a monocular SLAM map from the vehicle's own sensors (issue 21;
// docs/TELEMETRY.md "Gravity and scale"): world up along gravity from the attitude through the
// camera mount, and metres per SLAM unit from the altimeter's range against the SLAM ground plane,
// from depth changes against the SLAM path's vertical motion, or from a fixed camera height.
// Robust (medians, Huber weights), with a confidence and the number of samples, re-estimated for
// each new SLAM map by a new estimator.
//
// Frames: SLAM world `_slam` (the map's first keyframe camera, OpenCV axes, SLAM units); scene
// world `_world` (z up along gravity; metres once the scale is known); body FLU; camera OpenCV.
// Pure geometry, no I/O. Threading: an estimator belongs to one thread (the ingest thread).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "egoexo/common/transform.h"
#include "egoexo/ground/plane.h"

namespace egoexo::pipeline {

enum class ScaleSource { kNone, kManual, kAltimeter, kDepth, kCameraHeight };
enum class UpSource { kCamera, kBody, kAttitude };
const char* ToString(
    ScaleSource source);                // "none", "manual", "altimeter", "depth", "camera_height"
const char* ToString(UpSource source);  // "camera", "body", "attitude"

struct MetricWorldOptions {
  // The sensors on the vehicle (body FLU, metres): the altimeter looks straight down (body -z).
  Eigen::Vector3d altimeter_position_body_m{0.0, 0.0, -0.1};
  // A ground robot's camera height above the floor (m; TurtleBot4 preset: 0.32, its OAK-D's
  // optical centre). 0: not a ground robot.
  double camera_height_m = 0.0;
  int min_altimeter_samples = 8;      // keyframes before an altimeter scale is trusted
  double max_relative_spread = 0.05;  // 1.4826 MAD / median of the samples to call it converged
  double min_beam_incidence = 0.5;    // |n·u|: beam within 60° of the ground normal
  // Depth: the keyframes' depths must span this much (m) for the vertical motion to say anything.
  double min_depth_span_m = 0.5;
  double depth_huber_m = 0.05;       // Huber threshold of the depth residuals (m)
  int min_depth_samples = 10;        // keyframes with a depth
  double gravity_outlier_deg = 5.0;  // keyframes whose attitude disagrees by more are left out
  bool heading_from_compass = true;  // world x east, y north (else x along the first camera)
  void Check() const;                // throws InputError
};

// One keyframe as the estimator sees it: its SLAM pose, its ground points (SLAM world) and the
// telemetry interpolated to its time (none where the sensor had nothing).
struct MetricKeyframe {
  double t_s = 0;
  Isometry3 T_slam_cam = Isometry3::Identity();
  std::vector<Eigen::Vector3d> points_slam;  // map points the keyframe sees (or nearby)
  std::optional<Eigen::Quaterniond> q_world_body;
  std::optional<double> depth_m;
  std::optional<double> range_m;
};

struct ScaleEstimate {
  double metres_per_unit = 1.0;  // s: p_world = s R_world_slam p_slam
  ScaleSource source = ScaleSource::kNone;
  double confidence = 0;  // 0..1
  int samples = 0;
  bool converged = false;  // enough consistent samples to fix the world
  // Why not (or not yet) metric, for a person; empty when converged.
  std::string note;
};

struct MetricWorld {
  Eigen::Matrix3d R_world_slam = Eigen::Matrix3d::Identity();
  UpSource up_source = UpSource::kCamera;
  bool heading_from_compass = false;
  ScaleEstimate scale;
  // SLAM pose -> scene pose (rigid in metres), SLAM point -> scene point.
  Isometry3 ToWorld(const Isometry3& T_slam_cam) const;
  Eigen::Vector3d ToWorld(const Eigen::Vector3d& p_slam) const;
};

// --- The pure pieces (tested one by one against the truth) ---

// The rotation taking SLAM axes to the scene's from keyframes' SLAM rotations and their world
// rotations (attitude through the mount): the chordal L2 mean of R_world_cam,k R_slam_cam,kᵀ,
// refined once without the keyframes more than `outlier_deg` from it. Nothing for no keyframes.
std::optional<Eigen::Matrix3d> RotationWorldSlam(const std::vector<Eigen::Matrix3d>& R_slam_cam,
                                                 const std::vector<Eigen::Matrix3d>& R_world_cam,
                                                 double outlier_deg);
// A level rotation with z along `up_slam` and x along `forward_slam` projected on the horizontal.
Eigen::Matrix3d LevelRotation(const Eigen::Vector3d& up_slam, const Eigen::Vector3d& forward_slam);

// One altimeter sample: metres per SLAM unit from a downward range `range_m` measured at a
// keyframe, against the plane under the beam (SLAM units, normal up). `offset_slam_m` is the
// altimeter's position relative to the camera centre, in SLAM axes and metres; the beam runs
// along `beam_slam` (unit). Solves n·(c + o/s + (r/s) u) + d = 0 for s. Nothing when the beam
// grazes the plane (|n·u| < min_incidence) or the camera is not above it.
std::optional<double> AltimeterScale(const ground::Plane& plane_slam,
                                     const Eigen::Vector3d& camera_slam,
                                     const Eigen::Vector3d& offset_slam_m,
                                     const Eigen::Vector3d& beam_slam, double range_m,
                                     double min_incidence);
// The plane under the beam: a least-squares fit to the points within `radius` (SLAM units) of
// the beam's footprint on `guess`, or `guess` itself when fewer than 12 are there.
ground::Plane PlaneUnderBeam(const ground::Plane& guess, const std::vector<Eigen::Vector3d>& points,
                             const Eigen::Vector3d& camera_slam, const Eigen::Vector3d& beam_slam,
                             double radius);

struct RobustStats {
  double median = 0;
  double relative_spread = 0;  // 1.4826 MAD / |median|
  int n = 0;
};
RobustStats Robust(std::vector<double> samples);

// Scale from depth: depth_k = a - s h_k with h_k = up_slamᵀ p_k (SLAM units), by iteratively
// reweighted least squares (Huber, `huber_m`). `span_m` is the depths' range: the observability.
struct DepthFit {
  double s = 0, a = 0;
  double standard_error = INFINITY;  // of s
  double span_m = 0;
  int n = 0;
};
std::optional<DepthFit> DepthScale(const std::vector<double>& depth_m,
                                   const std::vector<double>& height_slam, double huber_m);

// --- The estimator of one SLAM map ---

class MetricWorldEstimator {
 public:
  // `T_body_cam`: the camera mount. `manual_scale`: --map-scale when given (it wins over every
  // sensor); else 0.
  MetricWorldEstimator(const MetricWorldOptions& options, const Isometry3& T_body_cam,
                       double manual_scale = 0);
  void Add(MetricKeyframe keyframe);
  // The current estimate over every keyframe added.
  MetricWorld Estimate() const;
  int keyframes() const { return static_cast<int>(keyframes_.size()); }

 private:
  Eigen::Matrix3d Rotation(UpSource* source, bool* compass) const;
  ScaleEstimate FromAltimeter() const;
  ScaleEstimate FromDepth(const Eigen::Vector3d& up_slam) const;
  ScaleEstimate FromCameraHeight(const Eigen::Vector3d& up_slam) const;
  // The median of per-keyframe scale samples, its confidence and whether it converged; `none`
  // is the note without samples, `what` (null: none) names the samples in the not-yet note.
  ScaleEstimate FromSamples(ScaleSource source, const std::vector<double>& samples,
                            const char* none, const char* what) const;
  // The altimeter's sample at the newest keyframe (it depends only on keyframes up to it).
  std::optional<double> AltimeterSample() const;

  MetricWorldOptions options_;
  Isometry3 T_body_cam_;
  double manual_scale_;
  struct Stored {
    MetricKeyframe keyframe;
    std::optional<ground::Plane> plane;     // the keyframe's ground plane (SLAM units)
    std::optional<double> altimeter_scale;  // its altimeter sample, computed once at Add()
  };
  std::vector<Stored> keyframes_;
};

}  // namespace egoexo::pipeline
