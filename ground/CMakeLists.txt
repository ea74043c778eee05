# The EgoExo++ ground surface: horizon prior, RANSAC plane, textured 2.5D patches, fused tiles,
# metrics (docs/GROUND.md).
add_library(egoexo_ground src/ground_options.cc src/plane.cc src/patch.cc src/ground_map.cc
  src/ground_fusion.cc)
target_include_directories(egoexo_ground PUBLIC include)
target_link_libraries(egoexo_ground PUBLIC egoexo_common opencv_core
  PRIVATE opencv_imgproc)

# SLAM keyframes as ground input (the tool and the server).
add_library(egoexo_ground_slam src/slam_input.cc)
target_link_libraries(egoexo_ground_slam PUBLIC egoexo_ground egoexo_slam)

egoexo_test(ground_test SOURCES tests/plane_test.cc tests/patch_test.cc tests/ground_map_test.cc
  LIBS egoexo_ground opencv_core)

add_executable(egoexo-ground tools/egoexo_ground.cc)
target_link_libraries(egoexo-ground PRIVATE egoexo_ground_slam egoexo_pipeline egoexo_sim
  nlohmann_json::nlohmann_json)

# The ground needs only common's vocabulary (Mesh): neither its library nor its tests may pull in a
# render backend (Embree, EGL/GLES, assimp, TurboJPEG) (issue 20).
add_test(NAME ground_links_no_render_backend
         COMMAND sh ${PROJECT_SOURCE_DIR}/cmake/check_no_render_backend.sh $<TARGET_FILE:ground_test>)
