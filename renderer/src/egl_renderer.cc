// EGL/OpenGL ES 3 backend: the Embree backend's scene and image formation drawn by rasterization
// into an offscreen framebuffer (egl_context.h: a GPU's EGL device or Mesa's llvmpipe), read back
// through pixel buffer objects. One GL context per renderer, current only inside its calls.
//
// Each mesh is uploaded once (AddMesh: interleaved position/normal/uv, triangles grouped by
// material, its texture with the same mip levels as Embree's); moving, hiding and removing are
// cheap. Render(): the water (or RenderOver's background) as a full-screen pass, the meshes with
// the depth test, then glReadPixels into a pixel buffer object. Submit() returns once the draw is
// queued; Collect() maps the buffer when the frame is done, so the caller encodes the previous
// frame meanwhile (two buffers alternate).
#include <GLES3/gl3.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "egl_context.h"
#include "egoexo/common/error.h"
#include "egoexo/renderer/renderer.h"
#include "gl_shaders.h"
#include "ray_table.h"
#include "texture_sampler.h"

namespace egoexo {
namespace {

using render_internal::EglContext;
using render_internal::kMaxGlSpots;

constexpr float kNearM = 0.01f;       // near plane of renders (metres)
constexpr float kPickNearM = 0.001f;  // near plane of Intersect()

// `source` after "#version 300 es" and `defines` (gl_shaders.h).
GLuint CompileShader(GLenum type, const char* source, const char* defines, const char* what) {
  const GLuint shader = glCreateShader(type);
  const char* parts[3] = {"#version 300 es\n", defines, source};
  glShaderSource(shader, 3, parts, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = {};
    glGetShaderInfoLog(shader, sizeof(log), nullptr, log);
    glDeleteShader(shader);
    throw InputError(std::string("EGL backend: the ") + what + " shader does not compile: " + log);
  }
  return shader;
}

GLuint LinkProgram(const char* vertex, const char* fragment, const char* what,
                   const char* defines = "") {
  const GLuint vs = CompileShader(GL_VERTEX_SHADER, vertex, defines, what);
  const GLuint fs = CompileShader(GL_FRAGMENT_SHADER, fragment, defines, what);
  const GLuint program = glCreateProgram();
  glAttachShader(program, vs);
  glAttachShader(program, fs);
  glLinkProgram(program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048] = {};
    glGetProgramInfoLog(program, sizeof(log), nullptr, log);
    glDeleteProgram(program);
    throw InputError(std::string("EGL backend: the ") + what + " program does not link: " + log);
  }
  return program;
}

// Column-major 4x4 floats of a rigid transform (composed in double, so camera-relative
// coordinates keep their precision far from the world origin).
std::array<float, 16> ToGl(const Isometry3& T) {
  std::array<float, 16> m;
  const Eigen::Matrix4f f = T.matrix().cast<float>();
  std::memcpy(m.data(), f.data(), sizeof(m));
  return m;
}

std::array<float, 9> ToGl(const Eigen::Matrix3d& R) {
  std::array<float, 9> m;
  const Eigen::Matrix3f f = R.cast<float>();
  std::memcpy(m.data(), f.data(), sizeof(m));
  return m;
}

// The options, checked before any EGL call.
render_internal::EglContextOptions CheckedContextOptions(const RendererOptions& options) {
  options.Check();
  return render_internal::EglContextOptions{options.egl_platform, options.num_threads};
}

struct GlMesh {
  std::shared_ptr<const Mesh> mesh;
  GLuint vao = 0, vertex_buffer = 0, index_buffer = 0, texture = 0;
  struct Range {
    GLsizei first = 0, count = 0;  // indices
    uint16_t material = 0;
  };
  std::vector<Range> ranges;  // triangles of one material each
  Isometry3 T_world_mesh = Isometry3::Identity();
  bool has_normals = false;
  bool movable = false;
  bool visible = true;
  bool removed = false;
};

class EglRenderer final : public Renderer {
 public:
  explicit EglRenderer(const RendererOptions& options) : context_(CheckedContextOptions(options)) {
    EglContext::Current current(&context_);
    if (!current.ok()) throw InputError("EGL backend: its context cannot be made current");
    glDisable(GL_DITHER);  // on by default in OpenGL ES: exact, repeatable 8-bit output
    mesh_program_ = LinkProgram(render_internal::kMeshVertexShader,
                                render_internal::kMeshFragmentShader, "mesh");
    mesh_program_clipped_ =
        LinkProgram(render_internal::kMeshVertexShader, render_internal::kMeshFragmentShader,
                    "mesh (max distance)", "#define MAX_DISTANCE\n");
    pick_program_ = LinkProgram(render_internal::kMeshVertexShader,
                                render_internal::kPickFragmentShader, "pick");
    background_program_ = LinkProgram(render_internal::kBackgroundVertexShader,
                                      render_internal::kBackgroundFragmentShader, "background");
    remap_program_ = LinkProgram(render_internal::kBackgroundVertexShader,
                                 render_internal::kRemapFragmentShader, "remap");
    // Framebuffers are textures and renderbuffers drawn through the viewport: the least limit.
    GLint max_renderbuffer = 0, max_texture = 0, max_viewport[2] = {0, 0};
    glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_renderbuffer);
    glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_texture);
    glGetIntegerv(GL_MAX_VIEWPORT_DIMS, max_viewport);
    max_size_ = std::min({4096, max_renderbuffer, max_texture, max_viewport[0], max_viewport[1]});
    if (max_size_ < 1920) {
      throw InputError("EGL backend: framebuffers of at most " + std::to_string(max_size_) +
                       " pixels (views go up to 1920)");
    }
    glGenVertexArrays(1, &empty_vao_);
    glGenTextures(1, &background_texture_);
    glGenBuffers(2, pbo_.data());
    if (glGetError() != GL_NO_ERROR) throw InputError("EGL backend: GL set-up failed");
  }

  ~EglRenderer() override {
    EglContext::Current current(&context_);
    if (!current.ok()) return;  // the context is gone, and its objects with it
    for (GlMesh& m : meshes_) Release(&m);
    glDeleteProgram(mesh_program_);
    glDeleteProgram(mesh_program_clipped_);
    glDeleteProgram(pick_program_);
    glDeleteProgram(background_program_);
    glDeleteProgram(remap_program_);
    if (ray_texture_) glDeleteTextures(1, &ray_texture_);
    DeleteTarget(&pinhole_target_);
    glDeleteVertexArrays(1, &empty_vao_);
    glDeleteTextures(1, &background_texture_);
    glDeleteBuffers(2, pbo_.data());
    for (Target& t : targets_) DeleteTarget(&t);
    DeleteTarget(&pick_target_);
  }

  std::string name() const override { return "egl"; }
  std::string device() const override { return context_.description(); }

  int AddMesh(std::shared_ptr<const Mesh> mesh, const Isometry3& T_world_mesh,
              Motion motion) override {
    EGOEXO_CHECK(mesh != nullptr);
    EglContext::Current current(&context_);
    GlMesh m;
    m.mesh = mesh;
    m.movable = motion == Motion::kMovable;
    m.T_world_mesh = T_world_mesh;
    if (current.ok()) Upload(*mesh, &m);  // else it is never drawn: frames are black anyway
    int handle = static_cast<int>(meshes_.size());
    if (!free_handles_.empty()) {
      handle = free_handles_.back();
      free_handles_.pop_back();
      meshes_[handle] = std::move(m);
    } else {
      meshes_.push_back(std::move(m));
    }
    return handle;
  }

  // The mesh's vertices, triangles (grouped by material) and texture into GL objects.
  void Upload(const Mesh& mesh_ref, GlMesh* out) {
    const Mesh* mesh = &mesh_ref;
    GlMesh& m = *out;
    m.has_normals = mesh->normals.size() == mesh->positions.size();
    // Interleaved vertices: position, normal, uv (32 bytes).
    const size_t n = mesh->positions.size();
    const bool has_uvs = mesh->uvs.size() == n;
    std::vector<float> vertices(n * 8, 0.0f);
    for (size_t i = 0; i < n; ++i) {
      float* v = &vertices[8 * i];
      for (int k = 0; k < 3; ++k) v[k] = mesh->positions[i][k];
      if (m.has_normals) {
        for (int k = 0; k < 3; ++k) v[3 + k] = mesh->normals[i][k];
      }
      if (has_uvs) {
        v[6] = mesh->uvs[i].x();
        v[7] = mesh->uvs[i].y();
      }
    }
    // Triangles grouped by material (a counting sort): one draw call per material.
    const size_t num_materials = mesh->materials.size();
    std::vector<GLsizei> per_material(num_materials + 1, 0);
    auto material_of = [&](size_t t) -> uint16_t {
      return mesh->material_ids.empty() ? 0 : mesh->material_ids[t];
    };
    for (size_t t = 0; t < mesh->triangles.size(); ++t) {
      EGOEXO_CHECK(material_of(t) < num_materials);
      ++per_material[material_of(t) + 1];
    }
    for (size_t k = 1; k <= num_materials; ++k) per_material[k] += per_material[k - 1];
    std::vector<uint32_t> indices(mesh->triangles.size() * 3);
    std::vector<GLsizei> next(per_material.begin(), per_material.end() - 1);
    for (size_t t = 0; t < mesh->triangles.size(); ++t) {
      const GLsizei slot = next[material_of(t)]++;
      for (int k = 0; k < 3; ++k) {
        const int vi = mesh->triangles[t][k];
        EGOEXO_CHECK(vi >= 0 && static_cast<size_t>(vi) < n);
        indices[3 * slot + k] = static_cast<uint32_t>(vi);
      }
    }
    for (size_t k = 0; k < num_materials; ++k) {
      const GLsizei count = per_material[k + 1] - per_material[k];
      if (count > 0) m.ranges.push_back({3 * per_material[k], 3 * count, uint16_t(k)});
    }
    glGenVertexArrays(1, &m.vao);
    glBindVertexArray(m.vao);
    glGenBuffers(1, &m.vertex_buffer);
    glBindBuffer(GL_ARRAY_BUFFER, m.vertex_buffer);
    glBufferData(GL_ARRAY_BUFFER, vertices.size() * sizeof(float), vertices.data(), GL_STATIC_DRAW);
    glGenBuffers(1, &m.index_buffer);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, m.index_buffer);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, indices.size() * sizeof(uint32_t), indices.data(),
                 GL_STATIC_DRAW);
    for (int a = 0; a < 3; ++a) glEnableVertexAttribArray(a);
    const GLsizei stride = 8 * sizeof(float);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, nullptr);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride,
                          reinterpret_cast<const void*>(3 * sizeof(float)));
    glVertexAttribPointer(2, 2, GL_FLOAT, GL_FALSE, stride,
                          reinterpret_cast<const void*>(6 * sizeof(float)));
    glBindVertexArray(0);
    if (mesh->texture && has_uvs && !mesh->triangles.empty()) UploadTexture(*mesh, &m);
    ReportGlError("AddMesh");
  }

  void SetMeshPose(int handle, const Isometry3& T_world_mesh) override {
    GlMesh& m = At(handle);
    EGOEXO_CHECK(m.movable);  // as Embree: static meshes are placed once
    m.T_world_mesh = T_world_mesh;
  }

  void RemoveMesh(int handle) override {
    GlMesh& m = At(handle);
    EglContext::Current current(&context_);
    if (current.ok()) Release(&m);
    m = GlMesh{};
    m.removed = true;
    free_handles_.push_back(handle);
  }

  void SetMeshVisible(int handle, bool visible) override {
    EGOEXO_CHECK(handle >= 0 && static_cast<size_t>(handle) < meshes_.size());
    meshes_[handle].visible = visible;  // as Embree: also on a removed slot (no effect)
  }

  void SetShading(const Shading& shading) override { shading_ = shading; }

  std::optional<float> Intersect(const Eigen::Vector3f& origin_world,
                                 const Eigen::Vector3f& dir_world) override {
    // A one-pixel render along the ray whose fragment writes its distance (kPickFragmentShader).
    EglContext::Current current(&context_);
    if (!current.ok()) return std::nullopt;
    const Eigen::Vector3d z = dir_world.cast<double>().normalized();
    const Eigen::Vector3d helper =
        std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    const Eigen::Vector3d x = helper.cross(z).normalized();
    RenderCamera camera;
    camera.T_world_cam.linear() << x, z.cross(x), z;
    camera.T_world_cam.translation() = origin_world.cast<double>();
    camera.K.fx = camera.K.fy = 1e6;  // the pixel is a 1-microradian cone around the ray
    camera.K.cx = camera.K.cy = 0;
    camera.K.width = camera.K.height = 1;
    if (!EnsureTarget(1, 1, GL_R32UI, &pick_target_)) return std::nullopt;
    glBindFramebuffer(GL_FRAMEBUFFER, pick_target_.fbo);
    glViewport(0, 0, 1, 1);
    const GLuint miss[4] = {0xFFFFFFFFu, 0, 0, 0};
    glClearBufferuiv(GL_COLOR, 0, miss);
    glClearDepthf(1.0f);
    glDepthMask(GL_TRUE);  // before the clear: glClear leaves a masked depth buffer alone
    glClear(GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glUseProgram(pick_program_);
    SetCameraUniforms(pick_program_, camera, kPickNearM);
    DrawMeshes(pick_program_, camera, /*shade=*/false);
    GLuint bits[4] = {};
    glReadPixels(0, 0, 1, 1, GL_RGBA_INTEGER, GL_UNSIGNED_INT, bits);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    ReportGlError("Intersect");
    if (bits[0] == 0xFFFFFFFFu) return std::nullopt;
    float distance_m;
    std::memcpy(&distance_m, &bits[0], sizeof(distance_m));
    return distance_m;
  }

  void Render(const RenderCamera& camera, ImageRgb8* out) override {
    EGOEXO_CHECK(pending_ == 0);  // Collect() the submitted views first
    Submit(camera);
    Collect(out);
  }

  void RenderOver(const RenderCamera& camera, const ImageRgb8& background, float opacity,
                  ImageRgb8* out) override {
    EGOEXO_CHECK(background.width == camera.K.width && background.height == camera.K.height);
    EGOEXO_CHECK(&background != out);
    EGOEXO_CHECK(pending_ == 0);  // Collect() the submitted views first
    SubmitImpl(camera, &background, std::clamp(opacity, 0.0f, 1.0f));
    Collect(out);
  }

  void Submit(const RenderCamera& camera) override { SubmitImpl(camera, nullptr, 1.0f); }

  void Collect(ImageRgb8* out) override {
    EGOEXO_CHECK(pending_ > 0);  // a Submit() first
    EglContext::Current current(&context_);
    const int index = (next_pbo_ + 2 - pending_) % 2;
    --pending_;
    const int width = pbo_size_[index][0], height = pbo_size_[index][1];
    out->Resize(width, height);
    if (!current.ok() || !pbo_drawn_[index]) {  // reported where it failed
      std::fill(out->rgb.begin(), out->rgb.end(), 0);
      return;
    }
    glBindBuffer(GL_PIXEL_PACK_BUFFER, pbo_[index]);
    // Mapping waits for this frame only (the other buffer's may still be drawing).
    const auto* rgba = static_cast<const uint8_t*>(glMapBufferRange(
        GL_PIXEL_PACK_BUFFER, 0, static_cast<GLsizeiptr>(width) * height * 4, GL_MAP_READ_BIT));
    if (rgba) {
      const size_t pixels = static_cast<size_t>(width) * height;
      uint8_t* dst = out->rgb.data();
      for (size_t i = 0; i < pixels; ++i) {
        dst[3 * i] = rgba[4 * i];
        dst[3 * i + 1] = rgba[4 * i + 1];
        dst[3 * i + 2] = rgba[4 * i + 2];
      }
      glUnmapBuffer(GL_PIXEL_PACK_BUFFER);
    } else {
      std::fill(out->rgb.begin(), out->rgb.end(), 0);
    }
    glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
    ReportGlError("Collect");
  }

 private:
  struct Target {
    GLuint fbo = 0, color = 0, depth = 0;
    int width = 0, height = 0;
  };

  GlMesh& At(int handle) {
    EGOEXO_CHECK(handle >= 0 && static_cast<size_t>(handle) < meshes_.size());
    EGOEXO_CHECK(!meshes_[handle].removed);
    return meshes_[handle];
  }

  static void Release(GlMesh* m) {
    if (m->vao) glDeleteVertexArrays(1, &m->vao);
    if (m->vertex_buffer) glDeleteBuffers(1, &m->vertex_buffer);
    if (m->index_buffer) glDeleteBuffers(1, &m->index_buffer);
    if (m->texture) glDeleteTextures(1, &m->texture);
  }

  static void DeleteTarget(Target* t) {
    if (t->fbo) glDeleteFramebuffers(1, &t->fbo);
    if (t->color) glDeleteTextures(1, &t->color);
    if (t->depth) glDeleteRenderbuffers(1, &t->depth);
    *t = Target{};
  }

  // GL errors at run time are reported (once per place), never thrown across the render thread.
  void ReportGlError(const char* where) {
    const GLenum e = glGetError();
    if (e == GL_NO_ERROR) return;
    if (reported_.insert(where).second) {
      std::fprintf(stderr, "egoexo: EGL backend: GL error 0x%x in %s\n", e, where);
    }
  }

  void UploadTexture(const Mesh& mesh, GlMesh* m) {
    const std::vector<Texture> levels = render_internal::BuildMipLevels(*mesh.texture);
    const int last_level = static_cast<int>(levels.size()) - 1;
    glGenTextures(1, &m->texture);
    glActiveTexture(GL_TEXTURE0);  // a scratch unit: every pass binds what it samples
    glBindTexture(GL_TEXTURE_2D, m->texture);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    for (size_t l = 0; l < levels.size(); ++l) {
      glTexImage2D(GL_TEXTURE_2D, static_cast<GLint>(l), GL_RGB8, levels[l].width, levels[l].height,
                   0, GL_RGB, GL_UNSIGNED_BYTE, levels[l].rgb.data());
    }
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, last_level);
    // Bilinear inside one level, as the Embree sampler (the shader's bias makes it floor(log2)).
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glBindTexture(GL_TEXTURE_2D, 0);
  }

  // A framebuffer with a colour texture (sampled by the remap pass) and a float depth buffer.
  // False (reported) if the framebuffer cannot be made: too large, out of memory.
  bool EnsureTarget(int width, int height, GLenum color_format, Target* t) {
    if (t->fbo && t->width == width && t->height == height) return true;
    DeleteTarget(t);
    if (width > max_size_ || height > max_size_) {
      ReportOnce("a framebuffer larger than this GL allows");
      return false;
    }
    glActiveTexture(GL_TEXTURE0);  // a scratch unit: every pass binds what it samples
    glGenFramebuffers(1, &t->fbo);
    glGenTextures(1, &t->color);
    glGenRenderbuffers(1, &t->depth);
    glBindTexture(GL_TEXTURE_2D, t->color);
    glTexStorage2D(GL_TEXTURE_2D, 1, color_format, width, height);
    const GLint filter = color_format == GL_RGBA8 ? GL_LINEAR : GL_NEAREST;
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, filter);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, filter);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glBindTexture(GL_TEXTURE_2D, 0);
    glBindRenderbuffer(GL_RENDERBUFFER, t->depth);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, width, height);
    glBindFramebuffer(GL_FRAMEBUFFER, t->fbo);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, t->color, 0);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, t->depth);
    const bool complete = glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    if (!complete) {
      ReportGlError("framebuffer");
      ReportOnce("an incomplete framebuffer (out of memory?)");
      DeleteTarget(t);
      return false;
    }
    t->width = width;
    t->height = height;
    return true;
  }

  void ReportOnce(const char* what) {
    if (reported_.insert(what).second) {
      std::fprintf(stderr, "egoexo: EGL backend: %s: such frames are black\n", what);
    }
  }

  GLint Loc(GLuint program, const char* name) const { return glGetUniformLocation(program, name); }

  // The projection every mesh program shares (an ideal pinhole).
  void SetCameraUniforms(GLuint program, const RenderCamera& camera, float near_m) {
    const PinholeIntrinsics& K = camera.K;
    glUniform4f(Loc(program, "u_proj"), static_cast<float>(2 * K.fx / K.width),
                static_cast<float>(2 * K.fy / K.height),
                static_cast<float>(2 * (K.cx + 0.5) / K.width - 1),
                static_cast<float>(2 * (K.cy + 0.5) / K.height - 1));
    glUniform1f(Loc(program, "u_near_m"), near_m);
  }

  // The program that shades meshes under the current Shading.
  GLuint MeshProgram() const {
    return std::isfinite(shading_.max_distance_m) ? mesh_program_clipped_ : mesh_program_;
  }

  // Light, lamps and the world's up in the frame of `camera` (the shader works in it).
  void SetShadingUniforms(GLuint p, const RenderCamera& camera, const ImageRgb8* background,
                          float opacity) {
    const Eigen::Matrix3f R_cam_world = camera.T_world_cam.linear().transpose().cast<float>();
    const Eigen::Vector3f light = R_cam_world * shading_.light_dir_world.normalized();
    glUniform3f(Loc(p, "u_light_cam"), light.x(), light.y(), light.z());
    const Eigen::Vector3f up = R_cam_world.col(2);
    glUniform3f(Loc(p, "u_up_cam"), up.x(), up.y(), up.z());
    const Eigen::Vector3f& w = shading_.water_rgb;
    glUniform3f(Loc(p, "u_water"), w.x(), w.y(), w.z());
    glUniform1f(Loc(p, "u_ambient"), shading_.ambient);
    glUniform1f(Loc(p, "u_diffuse"), shading_.diffuse);
    glUniform1f(Loc(p, "u_headlight"), shading_.headlight);
    const float beta = shading_.beta_per_m;
    glUniform1f(Loc(p, "u_beta_per_m"), beta);
    // As render_internal::Transmission: nothing is left past 0.1 % of the light.
    glUniform1f(Loc(p, "u_transmission_max_m"), std::log(1000.0f) / std::max(beta, 1e-4f));
    glUniform1f(Loc(p, "u_max_distance_m"), shading_.max_distance_m);
    const Isometry3 T_cam_world = camera.T_world_cam.inverse();
    const int spots = std::min<int>(static_cast<int>(shading_.spots.size()), kMaxGlSpots);
    if (static_cast<int>(shading_.spots.size()) > kMaxGlSpots) {
      ReportOnce("more than 8 lamps (the first 8 light the scene)");
    }
    glUniform1i(Loc(p, "u_num_spots"), spots);
    for (int i = 0; i < spots; ++i) {
      const SpotLight& s = shading_.spots[i];
      char name[32];  // uniform array elements ("u_spot_axis[2]")
      auto element = [&](const char* array) {
        std::snprintf(name, sizeof(name), "%s[%d]", array, i);
        return Loc(p, name);
      };
      const Eigen::Vector3f position =
          (T_cam_world * s.position_world.cast<double>()).cast<float>();
      const Eigen::Vector3f axis = R_cam_world * s.direction_world.normalized();
      const float cos_outer = std::cos(s.outer_deg * static_cast<float>(M_PI) / 180.0f);
      const float cos_inner = std::cos(s.inner_deg * static_cast<float>(M_PI) / 180.0f);
      glUniform3f(element("u_spot_position"), position.x(), position.y(), position.z());
      glUniform3f(element("u_spot_axis"), axis.x(), axis.y(), axis.z());
      glUniform3f(element("u_spot_params"), cos_outer,
                  1.0f / std::max(cos_inner - cos_outer, 1e-4f), s.intensity);
    }
    glUniform1i(Loc(p, "u_over"), background ? 1 : 0);
    glUniform1f(Loc(p, "u_opacity"), opacity);
    glUniform1i(Loc(p, "u_texture"), 0);
    glUniform1i(Loc(p, "u_background"), 1);
  }

  // Draws every visible mesh with `program` (the shading uniforms already set).
  void DrawMeshes(GLuint program, const RenderCamera& camera, bool shade) {
    const Isometry3 T_cam_world = camera.T_world_cam.inverse();
    const GLint loc_cam_mesh = Loc(program, "u_T_cam_mesh");
    const GLint loc_normals = Loc(program, "u_has_normals");
    const GLint loc_albedo = Loc(program, "u_albedo");
    const GLint loc_emission = Loc(program, "u_emission");
    const GLint loc_textured = Loc(program, "u_textured");
    glActiveTexture(GL_TEXTURE0);
    for (const GlMesh& m : meshes_) {
      if (m.removed || !m.visible || m.ranges.empty()) continue;
      const auto cam_mesh = ToGl(T_cam_world * m.T_world_mesh);
      glUniformMatrix4fv(loc_cam_mesh, 1, GL_FALSE, cam_mesh.data());
      if (shade) {
        glUniform1i(loc_normals, m.has_normals ? 1 : 0);
        glBindTexture(GL_TEXTURE_2D, m.texture);
      }
      glBindVertexArray(m.vao);
      for (const GlMesh::Range& r : m.ranges) {
        if (shade) {
          const Material& mat = m.mesh->materials[r.material];
          glUniform3f(loc_albedo, mat.albedo.x(), mat.albedo.y(), mat.albedo.z());
          glUniform1f(loc_emission, mat.emission);
          glUniform1i(loc_textured, mat.textured && m.texture ? 1 : 0);
        }
        glDrawElements(GL_TRIANGLES, r.count, GL_UNSIGNED_INT,
                       reinterpret_cast<const void*>(static_cast<uintptr_t>(r.first) * 4));
      }
    }
    glBindVertexArray(0);
  }

  void UploadBackground(const ImageRgb8& background) {
    glActiveTexture(GL_TEXTURE1);
    glBindTexture(GL_TEXTURE_2D, background_texture_);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    if (background_size_[0] != background.width || background_size_[1] != background.height) {
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, background.width, background.height, 0, GL_RGB,
                   GL_UNSIGNED_BYTE, background.rgb.data());
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      background_size_ = {background.width, background.height};
    } else {
      glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, background.width, background.height, GL_RGB,
                      GL_UNSIGNED_BYTE, background.rgb.data());
    }
  }

  // Draws `view` (a pinhole) into `target`: first the water (`water`), the background image
  // (`background`, RenderOver's, blended with the meshes at `opacity`) or nothing (transparent),
  // then the meshes.
  void DrawPinhole(const RenderCamera& view, bool water, const ImageRgb8* background, float opacity,
                   Target* target) {
    glBindFramebuffer(GL_FRAMEBUFFER, target->fbo);
    glViewport(0, 0, target->width, target->height);
    glClearColor(0, 0, 0, 0);
    glClearDepthf(1.0f);
    glDepthMask(GL_TRUE);  // glClear leaves a masked depth buffer alone
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    if (background) {  // unit 1 for the background and mesh programs
      glActiveTexture(GL_TEXTURE1);
      glBindTexture(GL_TEXTURE_2D, background_texture_);
    }
    if (water || background) {
      glDisable(GL_DEPTH_TEST);
      glDepthMask(GL_FALSE);
      const GLuint b = background_program_;
      glUseProgram(b);
      glUniform1i(Loc(b, "u_over"), background ? 1 : 0);
      glUniform1i(Loc(b, "u_background"), 1);
      const auto R_world_cam = ToGl(view.T_world_cam.linear());
      glUniformMatrix3fv(Loc(b, "u_R_world_cam"), 1, GL_FALSE, R_world_cam.data());
      const PinholeIntrinsics& K = view.K;
      glUniform4f(Loc(b, "u_K"), float(K.fx), float(K.fy), float(K.cx), float(K.cy));
      const Eigen::Vector3f& w = shading_.water_rgb;
      glUniform3f(Loc(b, "u_water"), w.x(), w.y(), w.z());
      glBindVertexArray(empty_vao_);
      glDrawArrays(GL_TRIANGLES, 0, 3);
    }
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    const GLuint program = MeshProgram();
    glUseProgram(program);
    SetCameraUniforms(program, view, kNearM);
    SetShadingUniforms(program, view, background, opacity);
    DrawMeshes(program, view, /*shade=*/true);
  }

  // The pinhole camera (same pose) whose image covers every valid ray of the distorted `camera`,
  // at twice its focal length where the size allows (bilinear remapping then blurs little).
  RenderCamera PinholeCover(const RenderCamera& camera) const {
    const Eigen::Vector2f lo = rays_.min_xy, hi = rays_.max_xy;
    const double extent_x = std::max(1e-3f, hi.x() - lo.x()) * camera.K.fx;
    const double extent_y = std::max(1e-3f, hi.y() - lo.y()) * camera.K.fy;
    const double scale = std::min({2.0, (max_size_ - 4) / extent_x, (max_size_ - 4) / extent_y});
    RenderCamera pinhole;
    pinhole.T_world_cam = camera.T_world_cam;
    pinhole.K.fx = camera.K.fx * scale;
    pinhole.K.fy = camera.K.fy * scale;
    pinhole.K.cx = -lo.x() * pinhole.K.fx + 1.5;  // a pixel and a half of margin
    pinhole.K.cy = -lo.y() * pinhole.K.fy + 1.5;
    pinhole.K.width = static_cast<int>(std::ceil(extent_x * scale)) + 4;
    pinhole.K.height = static_cast<int>(std::ceil(extent_y * scale)) + 4;
    return pinhole;
  }

  void UploadRays() {
    const PinholeIntrinsics& K = rays_.K;
    std::vector<float> texels(static_cast<size_t>(K.width) * K.height * 3);
    for (size_t i = 0; i < rays_.rays.size(); ++i) {
      const Eigen::Vector3f& r = rays_.rays[i];
      texels[3 * i] = rays_.valid[i] ? r.x() / r.z() : 0.0f;
      texels[3 * i + 1] = rays_.valid[i] ? r.y() / r.z() : 0.0f;
      texels[3 * i + 2] = rays_.valid[i] ? 1.0f : 0.0f;
    }
    if (!ray_texture_) glGenTextures(1, &ray_texture_);
    glActiveTexture(GL_TEXTURE2);
    glBindTexture(GL_TEXTURE_2D, ray_texture_);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB32F, K.width, K.height, 0, GL_RGB, GL_FLOAT,
                 texels.data());
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  }

  void SubmitImpl(const RenderCamera& camera, const ImageRgb8* background, float opacity) {
    EGOEXO_CHECK(pending_ < 2);  // Collect() the older frame first
    EglContext::Current current(&context_);
    const PinholeIntrinsics& K = camera.K;
    EGOEXO_CHECK(K.width > 0 && K.height > 0);
    // Two frames in flight draw into two framebuffers: the second never waits for the first's
    // read-back.
    const int index = next_pbo_;
    next_pbo_ = (next_pbo_ + 1) % 2;
    // The framebuffer: not the one a pending frame was drawn into; else one of this size (views
    // of two sizes, one after the other, keep one each).
    auto fits = [&](const Target& t) { return t.width == K.width && t.height == K.height; };
    current_target_ = pending_ == 1                             ? 1 - pbo_target_[1 - index]
                      : !fits(targets_[0]) && fits(targets_[1]) ? 1
                                                                : 0;
    ++pending_;
    pbo_size_[index] = {K.width, K.height};
    pbo_drawn_[index] = false;  // until it is (Collect() returns black otherwise)
    pbo_target_[index] = current_target_;
    Target& target = targets_[current_target_];
    if (!current.ok() || !EnsureTarget(K.width, K.height, GL_RGBA8, &target)) return;
    if (background) UploadBackground(*background);
    if (camera.distortion.IsZero()) {
      DrawPinhole(camera, !background, background, opacity, &target);
    } else {
      // A distorted camera: its rays are not a projective image, so draw the pinhole image that
      // covers them (meshes over the water, or over nothing for RenderOver), then look each
      // pixel's ray up in it (the same rays the Embree backend traces).
      if (rays_.Update(K, camera.distortion) || !ray_texture_) UploadRays();
      const RenderCamera pinhole = PinholeCover(camera);
      if (!EnsureTarget(pinhole.K.width, pinhole.K.height, GL_RGBA8, &pinhole_target_)) return;
      DrawPinhole(pinhole, !background, nullptr, 1.0f, &pinhole_target_);
      glBindFramebuffer(GL_FRAMEBUFFER, target.fbo);
      glViewport(0, 0, K.width, K.height);
      glDisable(GL_DEPTH_TEST);
      glDepthMask(GL_FALSE);
      const GLuint r = remap_program_;
      glUseProgram(r);
      glActiveTexture(GL_TEXTURE1);
      glBindTexture(GL_TEXTURE_2D, background_texture_);
      glActiveTexture(GL_TEXTURE2);
      glBindTexture(GL_TEXTURE_2D, ray_texture_);
      glActiveTexture(GL_TEXTURE3);
      glBindTexture(GL_TEXTURE_2D, pinhole_target_.color);
      glUniform1i(Loc(r, "u_background"), 1);
      glUniform1i(Loc(r, "u_rays"), 2);
      glUniform1i(Loc(r, "u_pinhole"), 3);
      glUniform4f(Loc(r, "u_K_pinhole"), float(pinhole.K.fx), float(pinhole.K.fy),
                  float(pinhole.K.cx), float(pinhole.K.cy));
      glUniform2f(Loc(r, "u_pinhole_size"), float(pinhole.K.width), float(pinhole.K.height));
      glUniform1i(Loc(r, "u_over"), background ? 1 : 0);
      glUniform1f(Loc(r, "u_opacity"), opacity);
      const Eigen::Vector3f axis = camera.T_world_cam.linear().col(2).cast<float>();
      const Eigen::Vector3f no_ray =
          (shading_.water_rgb * (0.75f + 0.35f * axis.z())).cwiseMax(0.0f).cwiseMin(1.0f);
      glUniform3f(Loc(r, "u_no_ray"), no_ray.x(), no_ray.y(), no_ray.z());
      glBindVertexArray(empty_vao_);
      glDrawArrays(GL_TRIANGLES, 0, 3);
      glBindTexture(GL_TEXTURE_2D, 0);
    }

    // The frame's read-back into its pixel buffer object: a GPU copies while the caller goes on
    // (Collect() maps it). llvmpipe copies here, once its threads have drawn the frame; reading
    // in Collect() instead measured slower on 2 cores (docs/BENCHMARKS.md).
    ReadInto(index);
    pbo_drawn_[index] = true;
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glFlush();  // start the work now; Collect() waits for it
    ReportGlError("Render");
  }

  // glReadPixels of frame `index` into its pixel buffer object.
  void ReadInto(int index) {
    const int width = pbo_size_[index][0], height = pbo_size_[index][1];
    glBindFramebuffer(GL_FRAMEBUFFER, targets_[pbo_target_[index]].fbo);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, pbo_[index]);
    const GLsizeiptr bytes = static_cast<GLsizeiptr>(width) * height * 4;
    if (pbo_bytes_[index] != bytes) {
      glBufferData(GL_PIXEL_PACK_BUFFER, bytes, nullptr, GL_STREAM_READ);
      pbo_bytes_[index] = bytes;
    }
    glPixelStorei(GL_PACK_ALIGNMENT, 4);
    glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  }

  EglContext context_;
  GLuint mesh_program_ = 0, pick_program_ = 0, background_program_ = 0;
  GLuint mesh_program_clipped_ = 0;  // with Shading::max_distance_m
  GLuint empty_vao_ = 0;
  GLuint background_texture_ = 0;
  std::array<int, 2> background_size_{0, 0};
  std::array<Target, 2> targets_;  // alternate between frames in flight
  int current_target_ = 0;
  std::array<int, 2> pbo_target_{0, 0};  // the target each pending frame was drawn into
  std::array<bool, 2> pbo_drawn_{false, false};
  Target pick_target_, pinhole_target_;
  GLuint remap_program_ = 0;
  GLuint ray_texture_ = 0;          // rays_ as RGB32F
  render_internal::RayTable rays_;  // of the last distorted camera
  double max_size_ = 4096;          // largest framebuffer side used
  std::array<GLuint, 2> pbo_{0, 0};
  std::array<GLsizeiptr, 2> pbo_bytes_{0, 0};
  std::array<std::array<int, 2>, 2> pbo_size_{};
  int next_pbo_ = 0;  // the buffer the next Submit() reads into
  int pending_ = 0;   // submitted, not yet collected
  std::vector<GlMesh> meshes_;
  std::vector<int> free_handles_;
  Shading shading_;
  std::set<std::string> reported_;
};

}  // namespace

std::unique_ptr<Renderer> CreateEglRenderer(const RendererOptions& options) {
  return std::make_unique<EglRenderer>(options);
}

}  // namespace egoexo
