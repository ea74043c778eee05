# Inputs and evaluation (calibration, image sources, external poses, trajectories, ATE/RPE).
add_library(egoexo_slam_io
  src/trajectory.cc
  src/calibration.cc
  src/image_source.cc
  src/external_poses.cc
  src/evaluation.cc
)
target_include_directories(egoexo_slam_io PUBLIC include)
target_link_libraries(egoexo_slam_io PUBLIC egoexo_common opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_videoio)

# Monocular SLAM (features, initialisation, tracking, local mapping, relocalisation).
add_library(egoexo_slam
  src/map_types.cc
  src/orb_extractor.cc
  src/geometry.cc
  src/matcher.cc
  src/bundle_adjustment.cc
  src/local_mapper.cc
  src/slam_system.cc
  src/slam_initialize.cc
  src/slam_tracking.cc
  src/slam_given_poses.cc
  src/slam_bridging.cc
  src/gap_bridge.cc
)
target_include_directories(egoexo_slam PUBLIC include)
target_link_libraries(egoexo_slam PUBLIC egoexo_slam_io
  PRIVATE opencv_core opencv_imgproc opencv_features2d opencv_calib3d Ceres::ceres Threads::Threads)

add_executable(egoexo-eval tools/egoexo_eval.cc)
target_link_libraries(egoexo-eval PRIVATE egoexo_slam_io nlohmann_json::nlohmann_json)

egoexo_test(slam_io_test SOURCES
  tests/trajectory_test.cc
  tests/calibration_test.cc
  tests/image_source_test.cc
  tests/external_poses_test.cc
  tests/evaluation_test.cc
  LIBS egoexo_slam_io opencv_core opencv_imgcodecs opencv_videoio)

add_executable(egoexo-slam tools/egoexo_slam.cc)
target_link_libraries(egoexo-slam PRIVATE egoexo_slam opencv_core)

egoexo_test(slam_core_test SOURCES tests/geometry_test.cc tests/orb_extractor_test.cc
  tests/gap_bridge_test.cc
  LIBS egoexo_slam opencv_core opencv_imgproc)
