add_library(egoexo_slam src/trajectory.cc)
target_include_directories(egoexo_slam PUBLIC include)
target_link_libraries(egoexo_slam PUBLIC egoexo_common)

egoexo_test(slam_test SOURCES tests/trajectory_test.cc LIBS egoexo_slam)
