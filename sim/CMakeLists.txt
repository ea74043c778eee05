add_library(egoexo_sim src/noise.cc src/seabed.cc src/path.cc)
target_include_directories(egoexo_sim PUBLIC include)
target_link_libraries(egoexo_sim PUBLIC egoexo_renderer PRIVATE TBB::tbb)

egoexo_test(sim_test SOURCES tests/seabed_test.cc LIBS egoexo_sim)
