// The per-packet steps around the ray tracer for 4x4-pixel packets of primary rays: making the
// rays of a pinhole camera, turning Embree's hits into unit directions and distances for the
// shader, and writing the shaded colours as 8-bit pixels. Loops over the 16 lanes in
// structure-of-arrays form, built for AVX-512, AVX2 and the baseline (picked at run time), like
// the packet shader. Also the screen rectangle of a mesh's box, which decides which packets trace
// the movable meshes at all. Internal to renderer/; pure functions, any thread.
#pragma once

#include <embree3/rtcore.h>

#include <Eigen/Core>
#include <cstdint>

#include "egoexo/common/camera.h"
#include "egoexo/common/image.h"
#include "egoexo/common/transform.h"
#include "packet_shader.h"

namespace egoexo::render_internal {

// The rays of a pinhole camera: the world ray through pixel (x, y) is
// dir_origin + x * dir_dx + y * dir_dy (R_world_cam K^-1 [x, y, 1], not unit length).
struct PinholeRays {
  float origin_world[3];
  float dir_origin[3], dir_dx[3], dir_dy[3];
  float max_distance_m;  // rays end here (Shading::max_distance_m)
};

PinholeRays MakePinholeRays(const Isometry3& T_world_cam, const PinholeIntrinsics& K,
                            float max_distance_m);

// Fills `packet` with the rays of pixels (px + i % 4, py + i / 4); lanes at or beyond x_end or
// y_end are invalid (valid[i] = 0, else -1, as rtcIntersect16 wants).
void MakePinholePacket(const PinholeRays& rays, int px, int py, int x_end, int y_end,
                       RTCRayHit16* packet, int valid[16]);

// Unit directions and distances to the hit in metres (infinite on a miss: tfar is then the
// ray's end, which the shader treats as water beyond the transmission table).
void PacketHitsToRays(const RTCRayHit16& packet, PacketRays* rays);

// Writes lanes with write[i] of rgb[channel][lane] (linear, clamped to [0, 1] here) as 8-bit
// pixels of `out` at (px + i % 4, py + i / 4).
void StorePacket(const float rgb[3][16], const bool write[16], int px, int py, ImageRgb8* out);

// As StorePacket over a background image: lanes with hit[i] are blended over it with
// `opacity`, the others take the background pixel.
void BlendPacket(const float rgb[3][16], const bool write[16], const bool hit[16],
                 const ImageRgb8& background, float opacity, int px, int py, ImageRgb8* out);

// A rectangle of pixels [x0, x1) x [y0, y1).
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool Overlaps(int x, int y, int w, int h) const {
    return x < x1 && x + w > x0 && y < y1 && y + h > y0;
  }
};

// The pixels a box can cover in a camera's image: the bounding rectangle of its 8 corners'
// projections, grown by a pixel, clamped to the image; the whole image when some corners are
// within `near_m` of the camera plane or behind it (the projection is unbounded there). Empty
// (x0 >= x1) when the box is off-screen or wholly behind the camera. `box_*_mesh` in the mesh
// frame, which T_world_mesh places.
PixelRect ScreenRectOfBox(const Eigen::Vector3f& box_min_mesh, const Eigen::Vector3f& box_max_mesh,
                          const Isometry3& T_world_mesh, const Isometry3& T_world_cam,
                          const PinholeIntrinsics& K, float near_m = 0.01f);

}  // namespace egoexo::render_internal
