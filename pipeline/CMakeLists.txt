# The ingest half's shared vocabulary and steps (docs/ARCHITECTURE.md "Data flow"): the camera
# frame as the scene keeps it, and the steps between a frame and a scene snapshot that every
# source takes (encode the camera frame, SLAM status, altitude above the ground, true ground
# input). Between slam/ground/sim and server.
add_library(egoexo_pipeline src/ingest.cc src/ingest_steps.cc src/frame_source.cc src/pose_source.cc
  src/live_capture.cc src/metric_world.cc src/telemetry_source.cc
  src/scene_world.cc src/exposure.cc)
target_include_directories(egoexo_pipeline PUBLIC include)
target_link_libraries(egoexo_pipeline PUBLIC egoexo_common egoexo_proto egoexo_renderer egoexo_sim
  egoexo_slam egoexo_ground egoexo_ground_slam egoexo_telemetry opencv_core PRIVATE opencv_videoio opencv_imgcodecs)

egoexo_test(pipeline_test SOURCES tests/ingest_steps_test.cc tests/sources_test.cc
  tests/metric_world_test.cc tests/exposure_test.cc
  LIBS egoexo_pipeline opencv_imgcodecs)
