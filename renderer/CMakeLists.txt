add_library(egoexo_renderer src/renderer.cc src/embree_renderer.cc src/texture_sampler.cc
  src/packet_shader.cc src/procedural_rov.cc src/jpeg.cc src/eob.cc src/mesh_file.cc
  src/egl_context.cc src/egl_renderer.cc src/gl_shaders.cc src/ray_table.cc)
target_include_directories(egoexo_renderer PUBLIC include)
# No errno from sqrt, no FP traps (never enabled here): lets the per-lane loops vectorise.
target_compile_options(egoexo_renderer PRIVATE -fno-math-errno -fno-trapping-math)
target_link_libraries(egoexo_renderer PUBLIC egoexo_common PRIVATE embree TBB::tbb PkgConfig::TURBOJPEG assimp::assimp
  PkgConfig::EGL PkgConfig::GLES)

egoexo_test(renderer_test SOURCES tests/renderer_test.cc tests/eob_test.cc tests/mesh_file_test.cc
  tests/egl_renderer_test.cc LIBS egoexo_renderer)
