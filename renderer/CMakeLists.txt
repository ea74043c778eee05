add_library(egoexo_renderer src/renderer.cc src/embree_renderer.cc src/texture_sampler.cc
  src/packet_shader.cc src/primary_packet.cc src/procedural_rov.cc src/jpeg.cc src/eob.cc src/mesh_file.cc
  src/egl_context.cc src/egl_renderer.cc src/gl_shaders.cc src/ray_table.cc)
target_include_directories(egoexo_renderer PUBLIC include)
# No errno from sqrt, no FP traps (never enabled here): lets the per-lane loops vectorise. No
# contraction into fused multiply-adds: the AVX-512, AVX2 and baseline clones of the packet code
# (and the scalar reference) then round alike, so a frame is the same on every x86-64 CPU (the
# synthetic dive's SLAM results, which the tests check, depend on its pixels).
target_compile_options(egoexo_renderer PRIVATE -fno-math-errno -fno-trapping-math -ffp-contract=off)
target_link_libraries(egoexo_renderer PUBLIC egoexo_common PRIVATE embree TBB::tbb PkgConfig::TURBOJPEG assimp::assimp
  PkgConfig::EGL PkgConfig::GLES)

egoexo_test(renderer_test SOURCES tests/renderer_test.cc tests/eob_test.cc tests/mesh_file_test.cc
  tests/primary_packet_test.cc
  tests/egl_renderer_test.cc LIBS egoexo_renderer)
