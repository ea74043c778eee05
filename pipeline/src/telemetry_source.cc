#include "egoexo/pipeline/telemetry_source.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <thread>

#include "egoexo/common/error.h"
#include "egoexo/common/time.h"
#include "egoexo/telemetry/attitude.h"

namespace egoexo::pipeline {
namespace {

constexpr double kLiveMaxAge_s = 1.0;  // a live sample older than this is not used

class FileSource : public TelemetrySource {
 public:
  FileSource(const std::string& path, std::optional<double> offset_s, uint8_t sysid)
      : path_(path),
        log_(telemetry::ReadTelemetryFile(path, sysid, telemetry::TelemetryLogOptions{})),
        offset_s_(offset_s) {
    std::fprintf(stderr, "egoexo-server: telemetry '%s': %s\n", path.c_str(),
                 log_.Describe().c_str());
  }

  TelemetrySample At(double frame_t_s) override {
    if (!offset_s_) Align(frame_t_s);
    TelemetrySample s;
    if (!offset_s_) return s;
    const double t = frame_t_s + *offset_s_;
    s.depth_m = log_.DepthAt(t);
    s.q_world_body = log_.AttitudeAt(t);
    s.range_m = log_.RangeAt(t);
    s.age_s = t >= log_.begin_s() && t <= log_.end_s() ? 0.0 : std::abs(t - log_.end_s());
    if (s.empty() && !told_outside_) {
      told_outside_ = true;
      std::fprintf(stderr,
                   "egoexo-server: telemetry '%s' has no sample at frame time %.3f s (telemetry "
                   "time %.3f s; it covers %.3f .. %.3f s): the scale and up hold their last "
                   "values\n",
                   path_.c_str(), frame_t_s, t, log_.begin_s(), log_.end_s());
    }
    return s;
  }

  std::string Describe() const override {
    char text[160];
    std::snprintf(
        text, sizeof(text), "telemetry %s (%s)", path_.c_str(),
        offset_s_ ? ("offset " + std::to_string(*offset_s_) + " s").c_str() : "not aligned yet");
    return text;
  }

 private:
  // The first frame decides how the clocks relate (see FileTelemetry).
  void Align(double first_frame_t_s) {
    const double begin = log_.begin_s(), end = log_.end_s();
    constexpr double kSlack_s = 60.0;
    if (first_frame_t_s >= begin - kSlack_s && first_frame_t_s <= end + kSlack_s) {
      offset_s_ = 0.0;
      std::fprintf(stderr, "egoexo-server: telemetry aligned to the frames by their timestamps\n");
    } else if (std::abs(first_frame_t_s) < 1e6) {
      offset_s_ = begin - first_frame_t_s;
      std::fprintf(stderr,
                   "egoexo-server: the frames' clock starts at %.3f s and the telemetry's at "
                   "%.3f s: the telemetry's first sample is taken as the first frame's time "
                   "(give --telemetry-offset S if they did not start together)\n",
                   first_frame_t_s, begin);
    } else if (!told_far_) {
      told_far_ = true;
      std::fprintf(stderr,
                   "egoexo-server: telemetry '%s' covers UNIX time %.0f .. %.0f s, but the first "
                   "frame is at %.0f s (%.1f hours away): no telemetry is used; give "
                   "--telemetry-offset S (telemetry time minus frame time)\n",
                   path_.c_str(), begin, end, first_frame_t_s,
                   std::abs(first_frame_t_s - begin) / 3600.0);
    }
  }

  std::string path_;
  telemetry::TelemetryLog log_;
  std::optional<double> offset_s_;
  bool told_far_ = false, told_outside_ = false;
};

class SimSource : public TelemetrySource {
 public:
  explicit SimSource(const sim::SimulatedTelemetry* telemetry) : telemetry_(telemetry) {}
  TelemetrySample At(double frame_t_s) override {
    const auto row = telemetry_->At(frame_t_s);
    TelemetrySample s;
    s.depth_m = row.depth_m;
    if (row.rpy_rad) {
      s.q_world_body = Eigen::Quaterniond(telemetry::R_world_body_FromNedEuler(
          (*row.rpy_rad)[0], (*row.rpy_rad)[1], (*row.rpy_rad)[2]));
    }
    s.range_m = row.altitude_m;
    s.age_s = 0;
    return s;
  }
  std::string Describe() const override { return "the simulator's telemetry"; }

 private:
  const sim::SimulatedTelemetry* telemetry_;
};

// The newest value of each sensor with its arrival time (steady clock), for live links.
class Latest {
 public:
  void Depth(double depth_m) { Set(&depth_, depth_m); }
  void Attitude(const Eigen::Quaterniond& q) {
    std::lock_guard<std::mutex> lock(mutex_);
    attitude_ = {SteadySeconds(), q};
    last_s_ = attitude_->first;
  }
  void Range(double range_m) { Set(&range_, range_m); }
  TelemetrySample Now() const {
    std::lock_guard<std::mutex> lock(mutex_);
    const double now = SteadySeconds();
    TelemetrySample s;
    if (depth_ && now - depth_->first < kLiveMaxAge_s) s.depth_m = depth_->second;
    if (attitude_ && now - attitude_->first < kLiveMaxAge_s) s.q_world_body = attitude_->second;
    if (range_ && now - range_->first < kLiveMaxAge_s && std::isfinite(range_->second))
      s.range_m = range_->second;
    s.age_s = std::isfinite(last_s_) ? now - last_s_ : INFINITY;
    return s;
  }
  // One decoded MAVLink message (the same rules as a tlog's; the Bar30's raw pressure is not
  // used live: ArduSub's own depth comes with it).
  void Add(const telemetry::MavlinkMessage& message) {
    const auto v = telemetry::ValuesOf(message);
    if (v.depth_m) Depth(*v.depth_m);
    if (v.rpy_rad) {
      Attitude(Eigen::Quaterniond(
          telemetry::R_world_body_FromNedEuler((*v.rpy_rad)[0], (*v.rpy_rad)[1], (*v.rpy_rad)[2])));
    }
    if (v.range_m) Range(*v.range_m);
  }

 private:
  void Set(std::optional<std::pair<double, double>>* slot, double value) {
    std::lock_guard<std::mutex> lock(mutex_);
    *slot = std::make_pair(SteadySeconds(), value);
    last_s_ = slot->value().first;
  }
  mutable std::mutex mutex_;
  std::optional<std::pair<double, double>> depth_, range_;
  std::optional<std::pair<double, Eigen::Quaterniond>> attitude_;
  double last_s_ = NAN;
};

class UdpSource : public TelemetrySource {
 public:
  UdpSource(const std::string& spec, uint8_t sysid) : spec_(spec), parser_(sysid) {
    const std::string prefix = "udp:";
    const auto colon = spec.rfind(':');
    if (spec.rfind(prefix, 0) != 0 || colon == std::string::npos || colon < prefix.size()) {
      throw InputError("--mavlink '" + spec +
                       "': expected udp:ADDR:PORT (e.g. udp:0.0.0.0:14550, where ArduSub or "
                       "BlueOS sends MAVLink)");
    }
    const std::string addr = spec.substr(prefix.size(), colon - prefix.size());
    char* end = nullptr;
    const long port = std::strtol(spec.c_str() + colon + 1, &end, 10);
    if (*end || port < 0 || port > 65535)
      throw InputError("--mavlink '" + spec + "': the port must be a number in [0, 65535]");
    sockaddr_in sa{};
    sa.sin_family = AF_INET;
    sa.sin_port = htons(static_cast<uint16_t>(port));
    if (inet_pton(AF_INET, addr.c_str(), &sa.sin_addr) != 1)
      throw InputError("--mavlink '" + spec + "': '" + addr + "' is not an IPv4 address");
    fd_ = socket(AF_INET, SOCK_DGRAM, 0);
    if (fd_ < 0)
      throw InputError(std::string("--mavlink: cannot create a socket: ") + std::strerror(errno));
    if (bind(fd_, reinterpret_cast<sockaddr*>(&sa), sizeof(sa)) != 0) {
      const std::string why = std::strerror(errno);
      close(fd_);
      throw InputError("--mavlink '" + spec + "': cannot listen there: " + why);
    }
    socklen_t len = sizeof(sa);
    getsockname(fd_, reinterpret_cast<sockaddr*>(&sa), &len);
    port_ = ntohs(sa.sin_port);
    std::fprintf(stderr, "egoexo-server: MAVLink telemetry on udp %s:%d\n", addr.c_str(), port_);
    thread_ = std::thread([this] { Receive(); });
  }
  ~UdpSource() override {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    close(fd_);
  }

  TelemetrySample At(double) override { return latest_.Now(); }
  std::string Describe() const override {
    return "MAVLink telemetry on udp port " + std::to_string(port_);
  }
  void AppendStats(std::vector<std::pair<std::string, double>>* stats) const override {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats->emplace_back("telemetry_frames", static_cast<double>(stats_.frames));
    stats->emplace_back("telemetry_dropped",
                        static_cast<double>(stats_.crc_failed + stats_.truncated + stats_.too_long +
                                            stats_.other_system));
  }

 private:
  // The receiving thread: untrusted datagrams, each parsed on its own; nothing thrown escapes.
  void Receive() {
    std::vector<uint8_t> buffer(65536);
    while (!stop_) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 100) <= 0) continue;
      const ssize_t n = recv(fd_, buffer.data(), buffer.size(), 0);
      if (n <= 0) continue;
      const auto frames = parser_.FeedDatagram(buffer.data(), static_cast<size_t>(n));
      for (const auto& frame : frames)
        if (const auto m = telemetry::Decode(frame)) latest_.Add(*m);
      std::lock_guard<std::mutex> lock(stats_mutex_);
      stats_ = parser_.stats();
    }
  }

  std::string spec_;
  int fd_ = -1;
  int port_ = 0;
  telemetry::MavlinkParser parser_;  // receiving thread only
  Latest latest_;
  mutable std::mutex stats_mutex_;
  telemetry::MavlinkStats stats_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

class Pushed : public PushedTelemetry {
 public:
  void Push(const TelemetrySample& s) override {
    if (s.depth_m) latest_.Depth(*s.depth_m);
    if (s.q_world_body) latest_.Attitude(*s.q_world_body);
    if (s.range_m) latest_.Range(*s.range_m);
  }
  TelemetrySample At(double) override { return latest_.Now(); }
  std::string Describe() const override { return "telemetry from the pilot's page"; }

 private:
  Latest latest_;
};

}  // namespace

std::unique_ptr<TelemetrySource> FileTelemetry(const std::string& path,
                                               std::optional<double> offset_s, uint8_t sysid) {
  return std::make_unique<FileSource>(path, offset_s, sysid);
}

std::unique_ptr<TelemetrySource> SimulatorTelemetry(const sim::SimulatedTelemetry* telemetry) {
  return std::make_unique<SimSource>(telemetry);
}

std::unique_ptr<TelemetrySource> MavlinkUdpTelemetry(const std::string& spec, uint8_t sysid) {
  return std::make_unique<UdpSource>(spec, sysid);
}

std::unique_ptr<PushedTelemetry> MakePushedTelemetry() { return std::make_unique<Pushed>(); }

}  // namespace egoexo::pipeline
