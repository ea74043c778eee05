add_library(egoexo_common src/transform.cc src/camera.cc src/progress.cc src/parse.cc src/flags.cc src/mesh.cc
  src/image.cc src/files.cc)
target_include_directories(egoexo_common PUBLIC include)
target_link_libraries(egoexo_common PUBLIC Eigen3::Eigen Threads::Threads)

egoexo_test(common_test SOURCES tests/camera_test.cc tests/queue_test.cc tests/flags_test.cc
  tests/files_test.cc
  LIBS egoexo_common)
