// GLSL ES 3.00 sources of the EGL backend: the same image formation as the Embree backend
// (renderer.h Shading; embree_renderer.cc Shade), per fragment instead of per ray. Internal.
#pragma once

namespace egoexo::render_internal {

// Most lamps a shaded fragment takes (the Shading's first kMaxGlSpots).
constexpr int kMaxGlSpots = 8;

// Mesh vertices: T_cam_mesh to the camera (OpenCV frame), then the pinhole. (A distorted camera
// is drawn as a pinhole render remapped through its rays: kRemapFragmentShader.)
extern const char* const kMeshVertexShader;
// Lit, textured, attenuated surface colour; blended over a background image in RenderOver.
extern const char* const kMeshFragmentShader;
// The distance to the fragment (metres, as float bits) for Intersect().
extern const char* const kPickFragmentShader;
// Full-screen pass: the water behind everything, or the background image of RenderOver.
extern const char* const kBackgroundVertexShader;
extern const char* const kBackgroundFragmentShader;
// Full-screen pass of a distorted camera: each pixel's undistorted ray (RayTable) looked up in a
// pinhole render, blended over RenderOver's background there.
extern const char* const kRemapFragmentShader;

}  // namespace egoexo::render_internal
