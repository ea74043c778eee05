// HTTP (static files, /healthz) and the WebSocket endpoint /ws, on libwebsockets (hidden).
//
// Threading: the constructor and Run() belong to the network thread, which owns every socket.
// Wake() may be called from any thread (it interrupts the network thread's wait).
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>

#include "admission.h"
#include "egoexo/common/error.h"
#include "egoexo/common/snapshot.h"
#include "egoexo/proto/messages.h"
#include "scene_state.h"
#include "session_table.h"

namespace egoexo::server {

struct NetworkOptions {
  std::string bind_address = "127.0.0.1";  // "0.0.0.0" listens on every interface
  int port = 8080;                         // 0: the kernel picks a free port
  // HTTPS and WSS (libwebsockets' OpenSSL): a PEM certificate (chain) and its private key; both
  // empty: plain HTTP. Tokens cross the network in the hello, so remote sessions need one (or a
  // TLS proxy in front, docs/SECURITY.md).
  std::string tls_cert_path, tls_key_path;
  std::string web_root;      // served at /
  std::string proto_root;    // served at /proto (the page's protocol module)
  proto::ViewLimits limits;  // pilot and trainer
  // Observers (issue 22: four 1920x1080 observer views took the pilot from 30 to 4.6 fps): their
  // views are scaled down to fit and their rate capped, and together they hold at most 4
  // distinct rendered cameras (a class orbiting one dive: the rest follow or share a view) and
  // receive at most 24 Mbit/s of frames (issue 23: a class of 20 sharing one Wi-Fi link, about
  // a quarter of a busy 802.11ac access point's real throughput); welcome tells them so.
  proto::ViewLimits observer_limits{1280, 720, 15, 4, 24};
  // Connection slots (max clients, 2 kept for pilot and trainer), the hello timeout, connections
  // per address before hello, token lockout and allowed origins (admission.h).
  AdmissionOptions admission;
  size_t max_queued_text = 64;  // a client that lets more pile up is closed (flood)
  double scene_json_hz = 10.0;  // scene messages per second per client, at most
  // The scene's clearance alarm: the camera closer than this to the ground (metres; issue 23:
  // the dive demo's camera whites out 0.14 m above the floor). A page may warn earlier.
  double clearance_m = 0.5;
  // Tokens a hello must carry for each role; empty: none needed (observers by default).
  std::string pilot_token, trainer_token, observer_token;
  double max_stall_s = 5.0;           // a client unable to take data this long is closed
  int max_queued_bytes = 512 * 1024;  // no new frame while more than this waits unread
  double max_messages_per_s = 200;    // sustained rate of client messages; more is a flood
  double max_render_stall_s = 5;      // /healthz: a render thread silent this long is stalled
  void Check() const;                 // throws InputError
};

struct NetworkStats {
  std::atomic<uint64_t> frames_sent{0}, bytes_sent{0}, errors_sent{0}, clients_closed{0};
  std::atomic<uint64_t> clients_dropped_slow{0};
  std::atomic<uint64_t> clients_refused{0};  // at the upgrade or the hello (full, origin, token)
};

class WebSocketServer {
 public:
  // Binds and listens; throws InputError naming the address and the reason if it cannot.
  WebSocketServer(const NetworkOptions& options, SessionTable* sessions,
                  const Snapshot<SceneState>* scene);
  ~WebSocketServer();

  int port() const;  // the port really listened on
  // Serves until `stop` becomes true (checked at least every 100 ms).
  void Run(const std::atomic<bool>& stop);
  void Wake();
  // Lines in the Prometheus text format that /metrics adds after the network's (network thread
  // calls it; it must only read atomics). Set before Run().
  void SetMetricsSource(std::function<std::string()> source);
  // Counters of the other stages (name, running total) for the scene message's per-second rates
  // (network thread calls it; it must only read atomics). Set before Run().
  // Playback requests of pilots and trainers, with who asked ("trainer Ana") (network thread; it
  // must not block: a replay's bookmarks write one small file, without fsync). Without one,
  // they are answered `unsupported` (a live dive). Set before Run().
  // `record` requests of pilots and trainers: start (true) or stop, with who asked (network
  // thread; it must not block). Without one, they are answered `unsupported`, and welcome's
  // `can_record` is false. Set before Run().
  void SetRecordHandler(
      std::function<std::optional<Error>(bool start, const std::string& by)> handler);
  void SetPlaybackHandler(
      std::function<std::optional<Error>(const proto::Playback&, const std::string& by)> handler);
  // The pilot's `telemetry` messages (called on the network thread; it must not block). Without
  // a handler they are answered `unsupported`.
  void SetTelemetryHandler(std::function<std::optional<Error>(const proto::Telemetry&)> handler);
  void SetStatsSource(std::function<std::vector<std::pair<std::string, double>>()> source);
  // Seconds since the render thread last made progress (network thread calls it; it must only
  // read atomics): /healthz answers 503 "stalled" beyond `max_render_stall_s`. Set before Run().
  void SetRenderProgressSource(std::function<double()> seconds_since_progress);
  // The recorder's status for the scene message's "recording" (network thread calls it; it
  // must not block for long). Set before Run(); without one, scenes carry no "recording".
  void SetRecordingSource(
      std::function<std::optional<proto::SceneSummary::Recording>()> recording_status);
  const NetworkStats& stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace egoexo::server
