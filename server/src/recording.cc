#include "recording.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "egoexo/common/error.h"
#include "egoexo/common/files.h"
#include "egoexo/common/time.h"
#include "egoexo/common/transform.h"
#include "egoexo/renderer/jpeg.h"
#include "mcap_export.h"
#include "mcap_writer.h"

namespace egoexo::server {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

void AppendPose(std::string* line, const Isometry3& T) {
  const Eigen::Quaterniond q(T.linear());
  char buf[256];
  std::snprintf(buf, sizeof(buf), ",%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", T.translation().x(),
                T.translation().y(), T.translation().z(), q.x(), q.y(), q.z(), q.w());
  *line += buf;
}

// `text` appended to `f` as one line, all of it or none: on a failure the file is cut back to
// where it was, so that a later line never follows half of one (a replay would refuse it).
bool AppendLineChecked(FILE* f, const std::string& text) {
  const long at = std::ftell(f);
  const bool ok = std::fputs(text.c_str(), f) >= 0 && std::fflush(f) == 0;
  if (!ok && at >= 0) {
    const int why = errno;
    std::clearerr(f);
    if (ftruncate(fileno(f), at) == 0) std::fseek(f, at, SEEK_SET);
    errno = why;
  }
  return ok;
}

// A tile: its mesh in the world frame (x y z u v, triangles) and its texture.
bool WriteTile(const fs::path& dir, int64_t key, const Mesh& mesh, const Isometry3& T_world_mesh) {
  const std::string stem = TileStem(key);
  const bool ply_ok = WriteAtomically(dir / (stem + ".ply"), [&](const fs::path& p) {
    std::ofstream f(p);
    f << "ply\nformat ascii 1.0\ncomment egoexo ground tile (world frame), texture " << stem
      << ".png\nelement vertex " << mesh.positions.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty float u\nproperty "
         "float v\nelement face "
      << mesh.triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (size_t i = 0; i < mesh.positions.size(); ++i) {
      const Eigen::Vector3d q = T_world_mesh * mesh.positions[i].cast<double>();
      f << q.x() << ' ' << q.y() << ' ' << q.z() << ' ' << mesh.uvs[i].x() << ' ' << mesh.uvs[i].y()
        << '\n';
    }
    for (const auto& t : mesh.triangles) f << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
    f.close();  // a full disk may fail only here
    return !f.fail();
  });
  if (!ply_ok || !mesh.texture) return ply_ok;
  cv::Mat rgb(mesh.texture->height, mesh.texture->width, CV_8UC3,
              const_cast<uint8_t*>(mesh.texture->rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  // imwrite picks the format by the extension, so the temporary file keeps ".png".
  const fs::path tmp = dir / ("." + stem + ".tmp.png");
  std::error_code ec;
  if (!cv::imwrite(tmp.string(), bgr)) {
    fs::remove(tmp, ec);
    return false;
  }
  fs::rename(tmp, dir / (stem + ".png"), ec);
  return !ec;
}

}  // namespace

Recorder::Recorder(const std::string& dir, const std::string& source, const CameraModel& camera,
                   const std::string& mcap_path)
    : dir_(dir) {
  std::error_code exists_ec;
  if (fs::exists(dir, exists_ec) &&
      (!fs::is_directory(dir, exists_ec) || !fs::is_empty(dir, exists_ec) || exists_ec)) {
    throw InputError("--record '" + dir +
                     "' exists and is not an empty folder (nothing already "
                     "recorded is overwritten)");
  }
  if (!mcap_path.empty()) {
    mcap_ = std::make_unique<McapWriter>();
    if (!mcap_->Open(mcap_path)) throw InputError("--record-mcap: " + mcap_->error());
    mcap_dive_ = std::make_unique<McapDive>(mcap_.get(), camera);
  }
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "frames", ec);
  fs::create_directories(fs::path(dir) / "ground", ec);
  if (ec) {
    if (mcap_) std::remove(mcap_path.c_str());  // only its header: nothing recorded yet
    throw InputError("cannot create '" + dir + "': " + ec.message());
  }
  const auto& K = camera.K;
  const auto& d = camera.distortion;
  const json meta = {{"format", "egoexo-recording"},
                     {"version", kRecordingVersion},
                     {"source", source},
                     {"created_unix_s", static_cast<int64_t>(std::time(nullptr))},
                     {"camera",
                      {{"fx", K.fx},
                       {"fy", K.fy},
                       {"cx", K.cx},
                       {"cy", K.cy},
                       {"width", K.width},
                       {"height", K.height},
                       {"k1", d.k1},
                       {"k2", d.k2},
                       {"p1", d.p1},
                       {"p2", d.p2},
                       {"k3", d.k3}}}};
  std::ofstream(fs::path(dir) / "meta.json") << meta.dump(2) << "\n";
  frames_csv_ = std::fopen((fs::path(dir) / "frames.csv").c_str(), "w");
  trajectory_ = std::fopen((fs::path(dir) / "trajectory.txt").c_str(), "w");
  ground_csv_ = std::fopen((fs::path(dir) / "ground.csv").c_str(), "w");
  appear_csv_ = std::fopen((fs::path(dir) / "ground" / "appear.csv").c_str(), "w");
  if (!frames_csv_ || !trajectory_ || !ground_csv_ || !appear_csv_)
    throw InputError("cannot write into '" + dir + "'");
  std::fputs(
      "number,t_s,pose_valid,tracking_state,file,cam_tx,cam_ty,cam_tz,cam_qx,cam_qy,"
      "cam_qz,cam_qw,body_tx,body_ty,body_tz,body_qx,body_qy,body_qz,body_qw,altitude_m,"
      "altitude_source,map_id\n",
      frames_csv_);
  std::fputs("# timestamp tx ty tz qx qy qz qw (T_world_cam)\n", trajectory_);
  std::fputs(ground::MetricsCsvHeader().c_str(), ground_csv_);
  std::fflush(nullptr);
}

Recorder::~Recorder() {
  stop_ = true;
  queue_.Close();
  if (thread_.joinable()) thread_.join();
  if (queue_.dropped() > 0) {
    std::fprintf(stderr,
                 "egoexo-server: recording: %llu scene states were dropped (the disk did not "
                 "keep up)\n",
                 static_cast<unsigned long long>(queue_.dropped()));
  }
  for (FILE* f : {frames_csv_, trajectory_, ground_csv_, appear_csv_}) {
    if (f) std::fclose(f);
  }
  CloseMcap();
}

void Recorder::CloseMcap() {
  if (!mcap_) return;
  if (mcap_dive_) mcap_dive_->Finish();
  if (mcap_->Close()) {
    std::fprintf(stderr, "egoexo-server: recording: the MCAP is complete (%llu messages)\n",
                 static_cast<unsigned long long>(mcap_->messages()));
  } else {
    std::fprintf(stderr, "egoexo-server: recording: the MCAP is incomplete: %s\n",
                 mcap_->error().c_str());
  }
  mcap_dive_.reset();
  mcap_.reset();
}

void Recorder::WriteMcap(const SceneState& s, const RecordedFrame* frame) {
  if (!mcap_dive_) return;
  if (frame) {
    // The JPEG as it is (no copy of it per frame): base64 reads it in place.
    const auto& bytes = s.camera->jpeg->jpeg;
    mcap_dive_->Frame(*frame,
                      std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
    mcap_dive_->Telemetry(s);
  } else if (s.ground) {
    const double t_s = s.camera ? s.camera->t_s : 0.0;
    mcap_dive_->Metrics(s.ground->last);
    for (auto it = mcap_tiles_.begin(); it != mcap_tiles_.end();) {
      if (s.ground->tiles.count(it->first)) {
        ++it;
        continue;
      }
      mcap_dive_->RemoveTile(t_s, TileId(it->first));
      it = mcap_tiles_.erase(it);
    }
    for (const auto& [key, tile] : s.ground->tiles) {
      const auto it = mcap_tiles_.find(key);
      if (it != mcap_tiles_.end() && it->second == tile.revision) continue;
      mcap_dive_->Tile(t_s, TileId(key), *tile.mesh, s.ground->T_world_ground);
      mcap_tiles_[key] = tile.revision;
    }
  }
  if (!mcap_->error().empty()) {
    std::fprintf(stderr, "egoexo-server: recording: the MCAP stopped (%s); the folder goes on\n",
                 mcap_->error().c_str());
    mcap_dive_.reset();  // Close() reports it again at the end
  }
}

void Recorder::Start() {
  thread_ = std::thread([this] { Loop(); });
}

void Recorder::Submit(std::shared_ptr<const SceneState> state) {
  const uint64_t number = state->camera ? state->camera->number : 0;
  const uint64_t ground = state->ground ? state->ground->version : 0;
  if (number == submitted_number_ && ground == submitted_ground_ &&
      state->map.get() == submitted_map_) {
    return;  // nothing new to keep (the pointer compare is safe: the state holds the map)
  }
  submitted_number_ = number;
  submitted_ground_ = ground;
  submitted_map_ = state->map.get();
  queue_.Push(std::move(state));
}

void Recorder::Loop() {
  // Until stopped, and then until the queue is drained (Pop returns nothing once closed+empty).
  while (true) {
    auto state = queue_.Pop(std::chrono::milliseconds(100));
    if (!state) {
      if (!stop_) continue;
      if (map_pending_) WriteMap(*map_pending_);  // the final map
      return;
    }
    try {
      Write(**state);
    } catch (const std::exception& e) {  // no exception leaves the writer thread
      std::fprintf(stderr, "egoexo-server: recording: %s\n", e.what());
    }
  }
}

proto::SceneSummary::Recording Recorder::Status() const {
  std::lock_guard<std::mutex> lock(status_mutex_);
  return status_;
}

bool Recorder::Stopped(double now_s) {
  std::lock_guard<std::mutex> lock(status_mutex_);
  if (status_.writing || now_s >= retry_at_s_) return false;
  ++status_.frames_lost;
  return true;
}

void Recorder::Failed(const std::string& what, int error_number, double now_s) {
  std::lock_guard<std::mutex> lock(status_mutex_);
  ++status_.frames_lost;
  retry_at_s_ = now_s + 5.0;
  if (!status_.writing) return;  // said once, when it stopped
  status_.writing = false;
  status_.problem = "cannot write " + what + ": " + std::strerror(error_number);
  std::fprintf(stderr,
               "egoexo-server: recording stopped: %s; trying again every 5 s (frames meanwhile "
               "are not kept; what is on disk replays)\n",
               status_.problem.c_str());
}

void Recorder::Succeeded() {
  std::lock_guard<std::mutex> lock(status_mutex_);
  ++status_.frames_written;
  if (status_.writing) return;
  status_.writing = true;
  status_.problem.clear();
  std::fprintf(stderr, "egoexo-server: recording resumed (%llu frames were not kept)\n",
               static_cast<unsigned long long>(status_.frames_lost));
}

namespace {

// The state's camera frame as the recording keeps it (frames.csv's line, the MCAP's frame).
RecordedFrame RecordedFrameOf(const SceneState& s) {
  const CameraFrame& f = *s.camera;
  RecordedFrame r;
  r.number = f.number;
  r.t_s = f.t_s;
  r.pose_valid = f.pose_valid;
  r.tracking_state = s.tracking_state;
  r.T_world_cam = f.T_world_cam;
  r.T_world_body = s.T_world_body;
  if (std::isfinite(s.altitude_m)) {
    r.altitude_m = s.altitude_m;
    r.altitude_source = s.altitude_source;
  }
  r.map_id = s.slam ? s.slam->map_id : 0u;
  return r;
}

}  // namespace

void Recorder::WriteFrame(const SceneState& s) {
  const fs::path dir(dir_);
  const CameraFrame& f = *s.camera;
  const RecordedFrame r = RecordedFrameOf(s);
  const double now_s = SteadySeconds();
  if (Stopped(now_s)) return;  // the disk refused a write less than 5 s ago
  char name[32];
  std::snprintf(name, sizeof(name), "frames/%08llu.jpg", static_cast<unsigned long long>(f.number));
  // No line for a frame whose JPEG is not on disk (a replay must find every file).
  if (!WriteFileChecked(dir / name, f.jpeg->jpeg.data(), f.jpeg->jpeg.size())) {
    Failed(name, errno, now_s);
    return;
  }
  char head[160];
  std::snprintf(head, sizeof(head), "%llu,%.6f,%d,%s,%s", static_cast<unsigned long long>(r.number),
                r.t_s, r.pose_valid ? 1 : 0, proto::ToString(r.tracking_state), name);
  std::string line = head;
  AppendPose(&line, r.T_world_cam);
  AppendPose(&line, r.T_world_body);
  if (std::isfinite(r.altitude_m)) {
    char alt[64];
    std::snprintf(alt, sizeof(alt), ",%.6f,%s", r.altitude_m, proto::ToString(r.altitude_source));
    line += alt;
  } else {
    line += ",,";
  }
  line += ',';
  line += std::to_string(r.map_id);
  line += '\n';
  // Flushed per line: a crash loses no complete line; a refused one is cut back whole.
  if (!AppendLineChecked(frames_csv_, line)) {
    const int why = errno;
    std::error_code ec;
    fs::remove(dir / name, ec);
    Failed("frames.csv", why, now_s);
    return;
  }
  if (f.pose_valid) {
    const Eigen::Quaterniond q(f.T_world_cam.linear());
    const Eigen::Vector3d t = f.T_world_cam.translation();
    char row[256];
    std::snprintf(row, sizeof(row), "%.6f %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", f.t_s, t.x(),
                  t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    AppendLineChecked(trajectory_, row);  // derived from frames.csv: a lost row costs nothing
  }
  Succeeded();
  WriteMcap(s, &r);
}

void Recorder::Write(const SceneState& s) {
  if (s.camera && s.camera->number > last_number_ && s.camera->jpeg) {
    last_number_ = s.camera->number;
    WriteFrame(s);
  }
  const fs::path dir(dir_);
  // The SLAM map: at most every 2 s (it is rewritten whole); the last one when the writer stops.
  if (s.map && s.map != map_written_) map_pending_ = s.map;
  const double now_s = SteadySeconds();
  if (map_pending_ && now_s - map_written_s_ >= 2.0) {
    WriteMap(*map_pending_);
    map_written_ = map_pending_;
    map_pending_.reset();
    map_written_s_ = now_s;
  }
  if (s.ground && s.ground->version != ground_version_) {
    ground_version_ = s.ground->version;
    AppendLineChecked(ground_csv_, ground::MetricsCsvRow(s.ground->last));
    WriteMcap(s, nullptr);
    // Tiles that left the snapshot (a new SLAM map dropped them) leave the recording too.
    for (auto it = tile_revisions_.begin(); it != tile_revisions_.end();) {
      if (s.ground->tiles.count(it->first)) {
        ++it;
        continue;
      }
      const std::string stem = TileStem(it->first);
      std::error_code ec;
      fs::remove(dir / "ground" / (stem + ".ply"), ec);
      fs::remove(dir / "ground" / (stem + ".png"), ec);
      it = tile_revisions_.erase(it);
    }
    for (const auto& [key, tile] : s.ground->tiles) {
      const auto it = tile_revisions_.find(key);
      if (it != tile_revisions_.end() && it->second == tile.revision) continue;
      // A tile that cannot be written now is written with its next change (or when the
      // recording ends); the frames' stop line says why.
      if (!WriteTile(dir / "ground", key, *tile.mesh, s.ground->T_world_ground)) continue;
      if (it == tile_revisions_.end()) {
        char row[96];
        std::snprintf(row, sizeof(row), "%.6f,%d,%d\n", s.camera ? s.camera->t_s : 0.0,
                      static_cast<int32_t>(key >> 32), static_cast<int32_t>(key & 0xffffffff));
        AppendLineChecked(appear_csv_, row);
      }
      tile_revisions_[key] = tile.revision;
    }
  }
}

void Recorder::WriteMap(const SceneMap& map) {
  const fs::path dir(dir_);
  const bool ok =
      WriteAtomically(dir / "keyframes.txt",
                      [&](const fs::path& p) {
                        std::ofstream f(p);
                        f << "# SLAM map " << map.map_id
                          << ": keyframes, timestamp tx ty tz qx qy qz qw (T_world_cam)\n";
                        for (const auto& [t, T] : map.keyframes) {
                          const Eigen::Quaterniond q(T.linear());
                          f << t << ' ' << T.translation().x() << ' ' << T.translation().y() << ' '
                            << T.translation().z() << ' ' << q.x() << ' ' << q.y() << ' ' << q.z()
                            << ' ' << q.w() << '\n';
                        }
                        f.close();
                        return !f.fail();
                      }) &&
      WriteAtomically(dir / "map.ply", [&](const fs::path& p) {
        std::ofstream f(p);
        f << "ply\nformat ascii 1.0\ncomment egoexo SLAM map " << map.map_id
          << " (world frame)\nelement vertex " << map.points.size()
          << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
             "property uchar green\nproperty uchar blue\nproperty int observations\nend_header\n";
        for (const auto& q : map.points) {
          const Eigen::Vector3i c =
              (q.colour_rgb.cwiseMax(0.0f).cwiseMin(1.0f) * 255.0f).array().round().cast<int>();
          f << q.p_world.x() << ' ' << q.p_world.y() << ' ' << q.p_world.z() << ' ' << c.x() << ' '
            << c.y() << ' ' << c.z() << ' ' << q.observations << '\n';
        }
        f.close();
        return !f.fail();
      });
  (void)ok;  // rewritten whole every 2 s while the map changes: a refused one is not lost
}

namespace {

// Comma-separated fields, empty ones included ("a,,b," gives four).
std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> out(1);
  for (char c : line) {
    if (c == ',')
      out.emplace_back();
    else
      out.back() += c;
  }
  return out;
}

Isometry3 PoseFrom(const std::vector<std::string>& v, size_t at) {
  Isometry3 T = Isometry3::Identity();
  T.translation() = Eigen::Vector3d(std::stod(v[at]), std::stod(v[at + 1]), std::stod(v[at + 2]));
  Eigen::Quaterniond q(std::stod(v[at + 6]), std::stod(v[at + 3]), std::stod(v[at + 4]),
                       std::stod(v[at + 5]));
  // Written as unit quaternions to 9 digits; anything else (zero, 1e300, NaN) is damage, not a
  // rotation to be normalised into one.
  if (!(std::abs(q.norm() - 1) < 1e-4)) throw std::invalid_argument("not a unit quaternion");
  T.linear() = q.normalized().toRotationMatrix();
  return T;
}

// Limits on what a recording's files may claim (issue 22: a recording is untrusted input). A
// camera frame is at most 8192 pixels a side and 32 MiB; a ground tile's texture (64 px a side
// as we write them) at most 4096 a side, checked in the PNG header before anything is decoded.
constexpr int kMaxImageSide = 8192;
constexpr uint32_t kMaxTextureSide = 4096;

// FileInside, as the std::invalid_argument the frame-line parser reports with its line.
fs::path ConfinedFile(const fs::path& dir, const std::string& relative) {
  auto path = FileInside(dir, relative);
  if (!path.ok()) throw std::invalid_argument(path.error().message);
  return std::move(path).value();
}

// The first `n` bytes of `path` (fewer if it is shorter).
std::vector<uint8_t> Head(const fs::path& path, size_t n) {
  std::ifstream in(path, std::ios::binary);
  std::vector<uint8_t> bytes(n);
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(n));
  bytes.resize(static_cast<size_t>(std::max<std::streamsize>(0, in.gcount())));
  return bytes;
}

// The frame header is in the first kilobytes of our own JPEGs; a file with a large EXIF block
// first is read whole (within the size limit).
void CheckFrameFile(const fs::path& path, const std::string& name, const PinholeIntrinsics& K) {
  const uintmax_t bytes = fs::file_size(path);
  if (bytes > kMaxRecordedFrameBytes)
    throw std::invalid_argument(name + " is " + std::to_string(bytes >> 20) +
                                " MiB; a frame may be at most 32 MiB");
  std::vector<uint8_t> head = Head(path, 64 << 10);
  try {
    CheckFrameJpeg(head.data(), head.size(), name, K);
  } catch (const std::invalid_argument&) {
    if (head.size() == bytes) throw;
    head = Head(path, static_cast<size_t>(bytes));
    CheckFrameJpeg(head.data(), head.size(), name, K);
  }
}

// A PNG whose header (signature, then IHDR's big-endian width and height) states at most
// kMaxTextureSide a side. Throws InputError naming `name`.
void CheckPngHeader(const uint8_t* h, size_t size, const std::string& name) {
  static const uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (size < 24 || !std::equal(kSignature, kSignature + 8, h) ||
      std::string(h + 12, h + 16) != "IHDR")
    throw InputError(name + " is not a PNG");
  const auto be32 = [&](size_t at) {
    return (uint32_t(h[at]) << 24) | (uint32_t(h[at + 1]) << 16) | (uint32_t(h[at + 2]) << 8) |
           uint32_t(h[at + 3]);
  };
  const uint32_t w = be32(16), hh = be32(20);
  if (w == 0 || hh == 0 || w > kMaxTextureSide || hh > kMaxTextureSide)
    throw InputError(name + " is a " + std::to_string(w) + "x" + std::to_string(hh) +
                     " texture; a ground tile's may be at most 4096x4096");
}

// One tile: `name` (TX_TY.ply) and its texture in DIR/ground. Null for a damaged mesh (a tile
// being rewritten when the recording stopped); InputError for a file that is not ours to read.
std::shared_ptr<const Mesh> ReadTile(const fs::path& dir, const std::string& name) {
  fs::path ply;
  try {
    ply = ConfinedFile(dir, "ground/" + name);
  } catch (const std::invalid_argument& e) {
    throw InputError((dir / "ground").string() + ": " + e.what());
  }
  std::ifstream f(ply);
  std::string word;
  size_t nv = 0, nf = 0;
  std::string line;
  while (std::getline(f, line)) {
    std::istringstream ls(line);
    ls >> word;
    if (word == "element") {
      std::string what;
      size_t n;
      ls >> what >> n;
      (what == "vertex" ? nv : nf) = n;
    }
    if (word == "end_header") break;
  }
  auto mesh = std::make_shared<Mesh>();
  for (size_t i = 0; i < nv; ++i) {
    float x, y, z, u, v;
    if (!(f >> x >> y >> z >> u >> v)) return nullptr;
    // Finite and within 10,000 km, as every pose (IsUsablePose): Embree gets these vertices.
    const Eigen::Vector3f p(x, y, z);
    if (!p.allFinite() || p.cwiseAbs().maxCoeff() > 1e7f || !std::isfinite(u) || !std::isfinite(v))
      throw InputError(ply.string() + ": vertex " + std::to_string(i) +
                       " is not finite or too far");
    mesh->positions.emplace_back(x, y, z);
    mesh->uvs.emplace_back(u, v);
  }
  for (size_t i = 0; i < nf; ++i) {
    int n, a, b, c;
    if (!(f >> n >> a >> b >> c) || n != 3) return nullptr;
    if (a < 0 || b < 0 || c < 0 || size_t(a) >= nv || size_t(b) >= nv || size_t(c) >= nv)
      return nullptr;
    mesh->triangles.emplace_back(a, b, c);
  }
  fs::path png = ply;
  png.replace_extension(".png");
  std::error_code ec;
  if (fs::exists(fs::symlink_status(png, ec))) {  // a tile may have no texture
    try {
      ConfinedFile(dir, "ground/" + png.filename().string());
    } catch (const std::invalid_argument& e) {
      throw InputError((dir / "ground").string() + ": " + e.what());
    }
    const std::vector<uint8_t> head = Head(png, 24);
    CheckPngHeader(head.data(), head.size(), png.string());
    std::ifstream in(png, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    SetTileTexture(bytes, png.string(), mesh.get());
  }
  mesh->ComputeVertexNormals();
  return mesh;
}

// meta.json: the format, its version, the source and the camera (into `r`).
void ReadMeta(const fs::path& dir, const std::string& dir_text, Recording* r) {
  const fs::path meta_path = dir / "meta.json";
  std::ifstream meta_in(meta_path);
  if (!meta_in) throw InputError("'" + dir_text + "' is not a recording: no meta.json");
  const json meta = json::parse(meta_in, nullptr, false);
  if (meta.is_discarded() || !meta.is_object() || !meta.contains("format") ||
      !meta["format"].is_string() || meta["format"] != "egoexo-recording")
    throw InputError(meta_path.string() + " is not an egoexo recording");
  if (!meta.contains("version") || !meta["version"].is_number_integer())
    throw InputError(meta_path.string() + " has no integer 'version'");
  const int version = meta["version"].get<int>();
  if (version != kRecordingVersion) {
    throw InputError(meta_path.string() + " is a recording of format version " +
                     std::to_string(version) + "; this server reads version " +
                     std::to_string(kRecordingVersion));
  }
  r->source = meta.contains("source") && meta["source"].is_string()
                  ? meta["source"].get<std::string>()
                  : "";
  if (!meta.contains("camera") || !meta["camera"].is_object())
    throw InputError(meta_path.string() + " has no 'camera' object");
  r->camera = CameraFromJson(meta["camera"], meta_path.string());
}

}  // namespace

// The camera sizes every trailing-view image and projects the ROV into it: each value is
// checked before use (issue 22: a size of 0 or 1e10, or fx = 0, used to reach a CHECK).
CameraModel CameraFromJson(const json& c, const std::string& where) {
  const auto number = [&](const char* key, double lo, double hi) {
    if (!c.contains(key) || !c[key].is_number())
      throw InputError(where + ": camera." + key + " is missing or not a number");
    const double v = c[key].get<double>();
    if (!(v >= lo && v <= hi)) {
      char text[200];
      std::snprintf(text, sizeof(text), ": camera.%s is %g; it must be within [%g, %g]", key, v, lo,
                    hi);
      throw InputError(where + text);
    }
    return v;
  };
  const auto side = [&](const char* key) {
    if (!c.contains(key) || !c[key].is_number_integer())
      throw InputError(where + ": camera." + key + " is missing or not a whole number");
    return static_cast<int>(number(key, 16, kMaxImageSide));
  };
  CameraModel camera;
  PinholeIntrinsics& K = camera.K;
  K.width = side("width");
  K.height = side("height");
  K.fx = number("fx", 1, 1e5);
  K.fy = number("fy", 1, 1e5);
  K.cx = number("cx", -K.width, 2.0 * K.width);
  K.cy = number("cy", -K.height, 2.0 * K.height);
  camera.distortion = {number("k1", -100, 100), number("k2", -100, 100), number("p1", -100, 100),
                       number("p2", -100, 100), number("k3", -100, 100)};
  return camera;
}

void CheckFrameJpeg(const uint8_t* jpeg, size_t size, const std::string& name,
                    const PinholeIntrinsics& K) {
  thread_local JpegCodec codec;
  const auto wh = codec.Size(jpeg, size);
  if (!wh.ok()) throw std::invalid_argument(name + ": " + wh.error().message);
  const auto [w, h] = wh.value();
  if (w != K.width || h != K.height)
    throw std::invalid_argument(name + " is " + std::to_string(w) + "x" + std::to_string(h) +
                                ", but the recording's camera is " + std::to_string(K.width) + "x" +
                                std::to_string(K.height));
}

void SetTileTexture(const std::string& png, const std::string& name, Mesh* mesh) {
  CheckPngHeader(reinterpret_cast<const uint8_t*>(png.data()), png.size(), name);
  const cv::Mat bytes(1, static_cast<int>(png.size()), CV_8U, const_cast<char*>(png.data()));
  const cv::Mat bgr = cv::imdecode(bytes, cv::IMREAD_COLOR);
  if (bgr.empty()) return;  // a damaged texture: the tile is drawn untextured
  auto tex = std::make_shared<Texture>();
  tex->width = bgr.cols;
  tex->height = bgr.rows;
  tex->rgb.resize(static_cast<size_t>(bgr.cols) * bgr.rows * 3);
  cv::Mat rgb(bgr.rows, bgr.cols, CV_8UC3, tex->rgb.data());
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  mesh->texture = std::move(tex);
  Material m;
  m.albedo = Eigen::Vector3f::Ones();
  m.textured = true;
  mesh->materials = {m};
}

namespace {

// One frames.csv line's fields (throws std::invalid_argument naming what is wrong).
RecordedFrame ParseFrameLine(const std::vector<std::string>& v, const fs::path& dir,
                             const PinholeIntrinsics& K) {
  if (v.size() != 22) throw std::invalid_argument("fields");
  RecordedFrame f;
  f.number = std::stoull(v[0]);
  f.t_s = std::stod(v[1]);
  if (!std::isfinite(f.t_s)) throw std::invalid_argument("t_s is not finite");
  f.pose_valid = v[2] == "1";
  const auto tracking = proto::ParseSceneTracking(v[3]);
  if (!tracking) throw std::invalid_argument("unknown tracking state '" + v[3] + "'");
  f.tracking_state = *tracking;
  f.file = v[4];
  f.T_world_cam = PoseFrom(v, 5);
  f.T_world_body = PoseFrom(v, 12);
  // Every view is drawn from these: a NaN or 1e300 used to reach LookAt's CHECK (issue 22).
  if (!IsUsablePose(f.T_world_cam))
    throw std::invalid_argument("the camera pose is not finite, too far or not a rotation");
  if (!IsUsablePose(f.T_world_body))
    throw std::invalid_argument("the vehicle pose is not finite, too far or not a rotation");
  if (!v[19].empty()) {
    f.altitude_m = std::stod(v[19]);
    if (!std::isfinite(f.altitude_m)) throw std::invalid_argument("altitude_m is not finite");
    const auto source = proto::ParseAltitudeSource(v[20]);
    if (!source) throw std::invalid_argument("unknown altitude source '" + v[20] + "'");
    f.altitude_source = *source;
  }
  f.map_id = static_cast<uint32_t>(std::stoul(v[21]));
  CheckFrameFile(ConfinedFile(dir, f.file), f.file, K);
  return f;
}

// frames.csv: every frame, in time order; a damaged last line (a recording cut off) is counted
// and left out, any other damaged line is an error naming it.
void ReadFrames(const fs::path& dir, const std::string& dir_text, Recording* r) {
  std::ifstream csv(dir / "frames.csv");
  if (!csv) throw InputError("'" + dir_text + "' has no frames.csv");
  std::string line;
  std::getline(csv, line);  // header
  std::vector<std::string> lines;
  while (std::getline(csv, line)) lines.push_back(line);
  for (size_t i = 0; i < lines.size(); ++i) {
    try {
      RecordedFrame f = ParseFrameLine(Split(lines[i]), dir, r->camera.K);
      if (!r->frames.empty() && f.t_s < r->frames.back().t_s) throw std::invalid_argument("time");
      r->frames.push_back(std::move(f));
    } catch (const std::exception& e) {
      if (i + 1 == lines.size()) {
        ++r->truncated_lines;
        break;
      }
      throw InputError((dir / "frames.csv").string() + " line " + std::to_string(i + 2) +
                       " is malformed (" + e.what() + ")");
    }
  }
  if (r->frames.empty()) throw InputError("'" + dir_text + "' holds no frames");
}

// ground/: the fused tiles, each with the time it first appeared (ground/appear.csv; a tile
// missing from that list appears at the start).
void ReadGround(const fs::path& dir, Recording* r) {
  auto ground = std::make_shared<ground::GroundSnapshot>();
  ground->version = 1;
  std::map<std::string, double> appear_s;
  {
    std::ifstream appear(dir / "ground" / "appear.csv");
    std::string row;
    while (std::getline(appear, row)) {
      const auto v = Split(row);
      if (v.size() != 3) continue;  // an incomplete last line
      try {
        appear_s.emplace(v[1] + "_" + v[2], std::stod(v[0]));
      } catch (const std::exception&) {
      }
    }
  }
  int64_t other = 0;  // keys for files not named TX_TY, after every tile key
  std::error_code ec;
  // By name, so that the tiles' order (and a replay's pixels) does not depend on the file system.
  std::vector<fs::path> plys;
  for (const auto& entry : fs::directory_iterator(dir / "ground", ec)) {
    if (entry.path().extension() == ".ply") plys.push_back(entry.path());
  }
  std::sort(plys.begin(), plys.end());
  for (const fs::path& ply : plys) {
    if (auto mesh = ReadTile(dir, ply.filename().string())) {
      ground->triangles += mesh->num_triangles();
      const auto it = appear_s.find(ply.stem().string());
      const double t = it != appear_s.end() ? it->second : -INFINITY;
      ground::GroundTileMesh tile{1, mesh};
      r->ground_by_time.emplace_back(t, tile);
      const std::optional<int64_t> key = TileKeyOf(ply.stem().string());
      ground->tiles[key ? *key : INT64_MAX - other++] = std::move(tile);
    }
  }
  std::stable_sort(r->ground_by_time.begin(), r->ground_by_time.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  if (!ground->tiles.empty()) r->ground = std::move(ground);
}

// ground.csv (optional: a recording without a ground has none): the metrics of each ground
// keyframe. NaN is written as "nan" and read back as NaN; anything else must be finite. A damaged
// last line is left out, another damaged line is an error naming it.
void ReadGroundMetrics(const fs::path& dir, Recording* r) {
  std::ifstream csv(dir / "ground.csv");
  if (!csv) return;
  std::string line;
  std::getline(csv, line);
  const std::string path = (dir / "ground.csv").string();
  std::string header = ground::MetricsCsvHeader();
  header.pop_back();  // its newline
  if (line != header) throw InputError(path + " does not start with the ground metrics' header");
  std::vector<std::string> lines;
  while (std::getline(csv, line)) lines.push_back(line);
  for (size_t i = 0; i < lines.size(); ++i) {
    const auto v = Split(lines[i]);
    try {
      if (v.size() != 21) throw std::invalid_argument(std::to_string(v.size()) + " fields, not 21");
      const auto number = [&v](size_t k, bool nan_ok) {
        const double x = std::stod(v[k]);
        if (!std::isfinite(x) && !(nan_ok && std::isnan(x)))
          throw std::invalid_argument("field " + std::to_string(k + 1) + " is not finite");
        return x;
      };
      ground::FrameMetrics m;
      m.frame_index = std::stoull(v[0]);
      m.t_s = number(1, false);
      m.map_id = static_cast<uint32_t>(std::stoul(v[2]));
      m.points = std::stoi(v[3]);
      m.candidates = std::stoi(v[4]);
      m.success = v[5] == "1";
      m.inliers = std::stoi(v[6]);
      m.inlier_fraction = number(7, true);
      if (m.inlier_fraction < 0 || m.inlier_fraction > 1)
        throw std::invalid_argument("inlier_fraction outside [0, 1]");
      m.rmse_u = number(8, true);
      m.normal_drift_deg = number(9, true);
      m.altitude_u = number(10, true);
      m.altitude_drift_u = number(11, true);
      m.ms = number(16, false);
      if (!r->ground_metrics.empty() && m.t_s < r->ground_metrics.back().t_s)
        throw std::invalid_argument("time goes back");
      // The recorder writes the latest keyframe's row whenever the ground changes: once each.
      if (!r->ground_metrics.empty() && r->ground_metrics.back().frame_index == m.frame_index)
        r->ground_metrics.back() = m;
      else
        r->ground_metrics.push_back(m);
    } catch (const std::exception& e) {
      if (i + 1 == lines.size()) break;  // a recording cut off mid-line
      throw InputError(path + " line " + std::to_string(i + 2) + " is malformed (" + e.what() +
                       ")");
    }
  }
}

}  // namespace

Recording ReadRecording(const std::string& dir_text) {
  const fs::path dir(dir_text);
  Recording r;
  r.dir = dir_text;
  r.bookmarks_path = (dir / "bookmarks.json").string();
  ReadMeta(dir, dir_text, &r);
  ReadFrames(dir, dir_text, &r);
  ReadGround(dir, &r);
  ReadGroundMetrics(dir, &r);
  return r;
}

}  // namespace egoexo::server
