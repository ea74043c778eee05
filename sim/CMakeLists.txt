add_library(egoexo_sim src/noise.cc src/seabed.cc src/world.cc src/path.cc src/dive.cc src/output.cc
  src/true_points.cc src/telemetry.cc)
target_include_directories(egoexo_sim PUBLIC include)
target_link_libraries(egoexo_sim PUBLIC egoexo_renderer egoexo_telemetry opencv_core PRIVATE TBB::tbb opencv_imgproc)

add_executable(egoexo-sim tools/egoexo_sim.cc)
target_link_libraries(egoexo-sim PRIVATE egoexo_sim egoexo_slam opencv_imgcodecs opencv_videoio)

egoexo_test(sim_test SOURCES tests/seabed_test.cc tests/dive_test.cc tests/eob_test.cc LIBS egoexo_sim opencv_core)

# EOB reprojection error with SLAM poses against f (issue 5; docs/EOB_REPROJECTION.md).
add_executable(egoexo-eob-eval tools/egoexo_eob_eval.cc)
target_link_libraries(egoexo-eob-eval PRIVATE egoexo_sim egoexo_slam)
