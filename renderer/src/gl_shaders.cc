#include "gl_shaders.h"

namespace egoexo::render_internal {

// Each source goes after "#version 300 es" and the program's defines (LinkProgram).
//
// Pixel centres: OpenCV puts pixel (u, v)'s centre at (u, v); GL rasterises window pixel (i, j)
// at (i + 0.5, j + 0.5). So u -> ndc x = 2 (u + 0.5) / W - 1 (u_proj.z holds 2 (cx + 0.5) / W - 1).
// Image row v is GL window row v (y is not flipped; faces are two-sided, so winding is free) and
// glReadPixels returns rows top-down in image order. Depth: an infinite far plane,
// z_clip = z - 2 near, w = z.
const char* const kMeshVertexShader = R"(
layout(location = 0) in vec3 a_position;  // mesh frame, metres
layout(location = 1) in vec3 a_normal;    // mesh frame (zero when the mesh has none)
layout(location = 2) in vec2 a_uv;
uniform mat4 u_T_cam_mesh;
uniform vec4 u_proj;     // 2 fx / W, 2 fy / H, 2 (cx + 0.5) / W - 1, 2 (cy + 0.5) / H - 1
uniform float u_near_m;
out vec3 v_p_cam;
out vec3 v_n_cam;
out vec2 v_uv;
void main() {
  vec3 p_cam = (u_T_cam_mesh * vec4(a_position, 1.0)).xyz;
  v_p_cam = p_cam;
  v_n_cam = mat3(u_T_cam_mesh) * a_normal;
  v_uv = a_uv;
  gl_Position = vec4(u_proj.x * p_cam.x + u_proj.z * p_cam.z,
                     u_proj.y * p_cam.y + u_proj.w * p_cam.z, p_cam.z - 2.0 * u_near_m, p_cam.z);
}
)";

// The Embree backend's Shade(), term by term, in the camera frame (the light, the lamps and the
// world's up turned into it on the CPU: one transform per vertex, none per fragment): two-sided
// normal, ambient + downwelling Lambert + headlight + lamps (smooth cone, inverse square,
// attenuated), albedo times the texture at the mip level of the pixel's footprint (bilinear in
// that level), then the water: I = J e^(-beta d) + B (1 - e^(-beta d)), B = water (0.75 + 0.35
// dir_z). MAX_DISTANCE (a finite Shading::max_distance_m) adds a discard, which costs llvmpipe its
// early depth test: only that variant has it.
const char* const kMeshFragmentShader = R"(
precision highp float;
precision highp int;
in vec3 v_p_cam;
in vec3 v_n_cam;
in vec2 v_uv;
uniform bool u_has_normals;
uniform vec3 u_albedo;
uniform float u_emission;
uniform bool u_textured;
uniform sampler2D u_texture;
uniform vec3 u_light_cam;  // toward the downwelling light, normalised
uniform vec3 u_up_cam;     // the world's +z
uniform vec3 u_water;
uniform float u_ambient;
uniform float u_diffuse;
uniform float u_headlight;
uniform float u_beta_per_m;
uniform float u_transmission_max_m;  // e^(-beta d) is taken as 0 beyond (Transmission)
uniform float u_max_distance_m;      // rays stop here: nothing drawn beyond
uniform int u_num_spots;
uniform vec3 u_spot_position[8];  // camera frame
uniform vec3 u_spot_axis[8];
uniform vec3 u_spot_params[8];  // cos_outer, 1 / (cos_inner - cos_outer), intensity
uniform bool u_over;            // RenderOver: blend with the background image
uniform sampler2D u_background;
uniform float u_opacity;
out vec4 o_color;
void main() {
  float distance_m = length(v_p_cam);
  // Derivatives before any discard (undefined after a non-uniform one).
  vec3 face_n = cross(dFdx(v_p_cam), dFdy(v_p_cam));
#ifdef MAX_DISTANCE
  if (!(distance_m < u_max_distance_m)) discard;
#endif
  vec3 dir = v_p_cam / distance_m;
  vec3 albedo = u_albedo;
  if (u_textured) {
    // The mip level from the screen-space footprint (one per 2x2 quad: llvmpipe's fast path; a
    // level per fragment from the distance, as the Embree backend does, cost 22 % of a frame of
    // the demo seabed). The bias of -0.5 turns the nearest level into floor(log2), as Embree's.
    albedo *= texture(u_texture, clamp(v_uv, 0.0, 1.0), -0.5).rgb;
  }
  vec3 color;
  if (u_emission > 0.0) {
    color = albedo * u_emission;
  } else {
    vec3 n = u_has_normals ? v_n_cam : face_n;
    n = normalize(n);
    if (dot(n, dir) > 0.0) n = -n;
    float light = u_ambient + u_diffuse * max(0.0, dot(n, u_light_cam)) +
                  u_headlight * max(0.0, -dot(n, dir));
    for (int i = 0; i < u_num_spots; ++i) {
      vec3 l = u_spot_position[i] - v_p_cam;
      float d2 = max(dot(l, l), 1e-4);
      float inv_d = inversesqrt(d2);
      l *= inv_d;
      float cos_axis = -dot(l, u_spot_axis[i]);
      if (cos_axis <= u_spot_params[i].x) continue;
      float t = min(1.0, (cos_axis - u_spot_params[i].x) * u_spot_params[i].y);
      float cone = t * t * (3.0 - 2.0 * t);
      float lamp_d = d2 * inv_d;
      float lamp_t = lamp_d < u_transmission_max_m ? exp(-u_beta_per_m * lamp_d) : 0.0;
      light += u_spot_params[i].z * cone * max(0.0, dot(n, l)) * inv_d * inv_d * lamp_t;
    }
    color = albedo * light;
  }
  float transmission = distance_m < u_transmission_max_m ? exp(-u_beta_per_m * distance_m) : 0.0;
  vec3 rgb =
      transmission * color + (1.0 - transmission) * u_water * (0.75 + 0.35 * dot(dir, u_up_cam));
  rgb = clamp(rgb, 0.0, 1.0);
  if (u_over) {
    vec3 bg = texelFetch(u_background, ivec2(gl_FragCoord.xy), 0).rgb;
    rgb = u_opacity * rgb + (1.0 - u_opacity) * bg;
  }
  o_color = vec4(rgb, 1.0);
}
)";

const char* const kPickFragmentShader = R"(
precision highp float;
precision highp int;
in vec3 v_p_cam;
in vec3 v_n_cam;
in vec2 v_uv;
out uint o_distance_bits;
void main() { o_distance_bits = floatBitsToUint(length(v_p_cam)); }
)";

// One triangle covering the viewport, from gl_VertexID (no vertex buffer).
const char* const kBackgroundVertexShader = R"(
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 1.0, 1.0);
}
)";

// The water seen along each pixel's ray, or the background image.
const char* const kBackgroundFragmentShader = R"(
precision highp float;
uniform bool u_over;
uniform sampler2D u_background;
uniform mat3 u_R_world_cam;
uniform vec4 u_K;  // fx, fy, cx, cy
uniform vec3 u_water;
out vec4 o_color;
void main() {
  if (u_over) {
    o_color = vec4(texelFetch(u_background, ivec2(gl_FragCoord.xy), 0).rgb, 1.0);
    return;
  }
  vec2 uv = gl_FragCoord.xy - 0.5;  // OpenCV pixel coordinates
  vec3 dir = normalize(u_R_world_cam * vec3((uv - u_K.zw) / u_K.xy, 1.0));
  o_color = vec4(clamp(u_water * (0.75 + 0.35 * dir.z), 0.0, 1.0), 1.0);
}
)";

// The pinhole render holds premultiplied colour (alpha: coverage; with the water drawn, alpha is
// 1 everywhere). Pixels without a ray show the background image, or the water on the axis.
const char* const kRemapFragmentShader = R"(
precision highp float;
uniform highp sampler2D u_rays;  // RGB32F: x / z, y / z, valid
uniform sampler2D u_pinhole;
uniform vec4 u_K_pinhole;        // fx, fy, cx, cy of the pinhole render
uniform vec2 u_pinhole_size;
uniform bool u_over;
uniform sampler2D u_background;
uniform float u_opacity;
uniform vec3 u_no_ray;           // the water along the optical axis
out vec4 o_color;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec3 ray = texelFetch(u_rays, p, 0).xyz;
  vec3 bg = u_over ? texelFetch(u_background, p, 0).rgb : u_no_ray;
  if (ray.z == 0.0) {
    o_color = vec4(bg, 1.0);
    return;
  }
  vec2 uv = u_K_pinhole.xy * ray.xy + u_K_pinhole.zw;  // OpenCV pixel of the pinhole render
  vec4 s = texture(u_pinhole, (uv + 0.5) / u_pinhole_size);
  vec3 rgb = u_over ? u_opacity * s.rgb + (1.0 - u_opacity * s.a) * bg : s.rgb;
  o_color = vec4(rgb, 1.0);
}
)";

}  // namespace egoexo::render_internal
