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
    std::fprintf(stderr, "egoexo: telemetry '%s': %s\n", path.c_str(), log_.Describe().c_str());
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
                   "egoexo: telemetry '%s' has no sample at frame time %.3f s (telemetry "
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
      std::fprintf(stderr, "egoexo: telemetry aligned to the frames by their timestamps\n");
    } else if (std::abs(first_frame_t_s) < 1e6) {
      offset_s_ = begin - first_frame_t_s;
      std::fprintf(stderr,
                   "egoexo: the frames' clock starts at %.3f s and the telemetry's at "
                   "%.3f s: the telemetry's first sample is taken as the first frame's time "
                   "(give --telemetry-offset S if they did not start together)\n",
                   first_frame_t_s, begin);
    } else if (!told_far_) {
      told_far_ = true;
      std::fprintf(stderr,
                   "egoexo: telemetry '%s' covers UNIX time %.0f .. %.0f s, but the first "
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
    std::fprintf(stderr, "egoexo: MAVLink telemetry on udp %s:%d\n", addr.c_str(), port_);
    thread_ = std::thread([this] { Receive(); });
  }
  ~UdpSource() override {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    close(fd_);
  }

  TelemetrySample At(double t) override { return latest_.At(t); }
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
  LatestTelemetry latest_{""};
  mutable std::mutex stats_mutex_;
  telemetry::MavlinkStats stats_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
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

struct LatestTelemetry::State {
  mutable std::mutex mutex;
  std::optional<std::pair<double, double>> depth, range;  // (arrival, value)
  std::optional<std::pair<double, Eigen::Quaterniond>> attitude;
  double last_s = NAN;
  void Set(std::optional<std::pair<double, double>>* slot, double value) {
    std::lock_guard<std::mutex> lock(mutex);
    *slot = std::make_pair(SteadySeconds(), value);
    last_s = slot->value().first;
  }
};

LatestTelemetry::LatestTelemetry(std::string description)
    : state_(std::make_unique<State>()), description_(std::move(description)) {}
LatestTelemetry::~LatestTelemetry() = default;

void LatestTelemetry::Depth(double depth_m) {
  if (std::isfinite(depth_m)) state_->Set(&state_->depth, depth_m);
}
void LatestTelemetry::Range(double range_m) { state_->Set(&state_->range, range_m); }
void LatestTelemetry::Attitude(const Eigen::Quaterniond& q) {
  std::lock_guard<std::mutex> lock(state_->mutex);
  state_->attitude = std::make_pair(SteadySeconds(), q.normalized());
  state_->last_s = state_->attitude->first;
}

void LatestTelemetry::Add(const telemetry::MavlinkMessage& message) {
  // The Bar30's raw pressure is not used live: ArduSub's own depth comes with it.
  const auto v = telemetry::ValuesOf(message);
  if (v.depth_m) Depth(*v.depth_m);
  if (v.rpy_rad) {
    Attitude(Eigen::Quaterniond(
        telemetry::R_world_body_FromNedEuler((*v.rpy_rad)[0], (*v.rpy_rad)[1], (*v.rpy_rad)[2])));
  }
  if (v.range_m) Range(*v.range_m);
}

TelemetrySample LatestTelemetry::At(double) {
  std::lock_guard<std::mutex> lock(state_->mutex);
  const double now = SteadySeconds();
  TelemetrySample s;
  const auto fresh = [&](double t) { return now - t < kLiveMaxAge_s; };
  if (state_->depth && fresh(state_->depth->first)) s.depth_m = state_->depth->second;
  if (state_->attitude && fresh(state_->attitude->first)) s.q_world_body = state_->attitude->second;
  if (state_->range && fresh(state_->range->first) && state_->range->second > 0 &&
      std::isfinite(state_->range->second))
    s.range_m = state_->range->second;
  s.age_s = std::isfinite(state_->last_s) ? now - state_->last_s : INFINITY;
  return s;
}

}  // namespace egoexo::pipeline
