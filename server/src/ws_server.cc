#include "ws_server.h"

#include <arpa/inet.h>
#include <libwebsockets.h>
#include <netinet/in.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <deque>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <unordered_map>
#include <variant>

#include "egoexo/common/error.h"
#include "egoexo/common/files.h"
#include "egoexo/common/time.h"
#include "egoexo/proto/frame_header.h"
#include "health.h"
#include "prometheus_text.h"
#include "scene_message.h"

namespace egoexo::server {

void NetworkOptions::Check() const {
  if (port < 0 || port > 65535) throw InputError("--port must be within [0, 65535]");
  if (!(clearance_m >= 0 && clearance_m <= 100))
    throw InputError("--clearance-m must be within [0, 100] metres");
  in_addr addr{};
  if (inet_pton(AF_INET, bind_address.c_str(), &addr) != 1) {
    throw InputError("--bind '" + bind_address + "' is not an IPv4 address (e.g. 127.0.0.1)");
  }
  for (const auto& [dir, what] : {std::pair{web_root, "web root"}, {proto_root, "proto root"}}) {
    if (!std::filesystem::is_directory(dir)) {
      throw InputError(std::string(what) + " '" + dir + "' is not a directory");
    }
    // libwebsockets follows symlinks when it serves a file: none may lead out of the folder,
    // or any client could read what it points at (issue 22). Checked at start.
    std::error_code ec;
    for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
         !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
      if (it->is_symlink() && !ResolvesInside(dir, it->path()))
        throw InputError(std::string(what) + " '" + dir + "' holds " + it->path().string() +
                         ", a symlink that leads out of it (or nowhere); the server would serve "
                         "what it points at");
    }
  }
  admission.Check();
  for (const proto::ViewLimits* l : {&limits, &observer_limits}) {
    if (!(l->max_mbit_s >= 0 && l->max_mbit_s <= 100000))
      throw InputError("a role's frame bandwidth must be within [0, 100000] Mbit/s (0: no limit)");
  }
  if (tls_cert_path.empty() != tls_key_path.empty())
    throw InputError("--tls-cert and --tls-key go together");
  for (const auto& [file, flag] :
       {std::pair{tls_cert_path, "--tls-cert"}, std::pair{tls_key_path, "--tls-key"}}) {
    std::error_code ec;
    if (!file.empty() && !std::filesystem::is_regular_file(file, ec))
      throw InputError(std::string(flag) + " '" + file + "' is not a readable file");
  }
  if (!(scene_json_hz > 0 && scene_json_hz <= 10))
    throw InputError("scene rate must be (0, 10] Hz");
}

namespace {

// Connection state, owned and touched by the network thread only.
struct Connection {
  uint64_t session_id = 0;
  std::string address;  // the peer's, for per-address limits and the log
  bool said_hello = false;
  proto::Role role = proto::Role::kObserver;
  std::string name;          // from its hello, sanitised
  std::string clients_sent;  // the last `clients` message it got (pilots and trainers)
  std::string rx;            // the message being assembled from fragments
  bool rx_too_large = false;
  bool rx_binary = false;
  std::deque<std::string> text_out;
  std::vector<uint8_t> tx;  // reused: LWS_PRE + payload
  uint64_t scene_version_sent = 0;
  size_t trajectory_sent = 0;      // trajectory points this client has (deltas after the first)
  uint64_t trajectory_epoch = 0;   // of the path those points belong to
  uint64_t past_version = 0;       // of the earlier maps' paths this client has
  uint64_t bookmarks_version = 0;  // of the replay's bookmarks this client has
  double stalled_since_s = 0;      // steady clock; 0: writing normally
  bool throttled = false;          // a frame waits because the client is behind
  double bucket = 1e9;             // flood control tokens (clamped to the burst on first use)
  double bucket_s = 0;             // steady clock of the last refill
  bool scene_pending = false;      // the newest scene JSON is due (latest wins, never queued)
  bool closing = false;
};

struct PerSession {
  Connection* conn;   // WebSocket connections
  std::string* body;  // HTTP API responses (/healthz)
  size_t body_sent;
};

// `view` within `limits`: scaled down to fit (aspect kept, as the page does with welcome's
// limits) and its rate capped. Parsing already bounded it by the pilot's limits.
proto::View CappedView(proto::View view, const proto::ViewLimits& limits) {
  const double scale = std::min(
      {1.0, double(limits.max_width) / view.width, double(limits.max_height) / view.height});
  if (scale < 1) {
    view.width = std::max(16, static_cast<int>(view.width * scale));
    view.height = std::max(16, static_cast<int>(view.height * scale));
  }
  view.max_fps = std::min(view.max_fps, limits.max_fps);
  return view;
}

// Who a client is, as every other client sees it in the scene ("trainer Ana").
std::string WhoIs(const Connection& c) {
  return std::string(proto::RoleName(c.role)) + " " + c.name;
}

// `text` for a log line or a close reason: printable ASCII kept, anything else (newlines, escape
// sequences, bytes of other encodings) as '?', at most 64 characters.
std::string Sanitized(const std::string& text) {
  std::string out;
  for (char ch : text.substr(0, 64)) out += (ch >= 0x20 && ch < 0x7f) ? ch : '?';
  return out;
}

// Checks that the address and port can be bound, to say why not before lws tries.
void CheckCanListen(const std::string& address, int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw InputError(std::string("cannot create a socket: ") + std::strerror(errno));
  const int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));  // as lws does
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_port = htons(static_cast<uint16_t>(port));
  inet_pton(AF_INET, address.c_str(), &sa.sin_addr);
  const int rc = bind(fd, reinterpret_cast<sockaddr*>(&sa), sizeof(sa));
  const int err = errno;
  close(fd);
  if (rc != 0) {
    const std::string where = address + ":" + std::to_string(port);
    if (err == EADDRINUSE) {
      throw InputError("cannot listen on " + where +
                       ": the port is already in use (stop the other server or pick --port)");
    }
    throw InputError("cannot listen on " + where + ": " + std::strerror(err));
  }
}

}  // namespace

struct WebSocketServer::Impl {
  NetworkOptions options;
  SessionTable* sessions;
  const Snapshot<SceneState>* scene;
  NetworkStats stats;
  lws_context* context = nullptr;
  lws_vhost* vhost = nullptr;
  int port = 0;
  std::unordered_map<uint64_t, lws*> wsi_by_session;
  std::unique_ptr<Admission> admission;  // slots, hello timeout, token lockout (admission.h)
  std::string scene_json;                // cached serialization of the newest scene
  std::shared_ptr<const std::vector<std::array<double, 3>>> scene_trajectory;
  uint64_t scene_trajectory_epoch = 0;
  std::shared_ptr<const PastMaps> scene_past;
  std::shared_ptr<const PlaybackStatus::Bookmarks> scene_bookmarks;  // replays only
  uint64_t scene_json_version = 0;
  // The 100 ms timer: lws hands back the list node, the first member of this standard-layout
  // struct, so the struct (and the server) is found without offsetof on Impl.
  struct Timer {
    lws_sorted_usec_list_t sul{};
    Impl* self = nullptr;
  } scene_timer;
  lws_protocols protocols[2]{};
  lws_http_mount mounts[4]{};
  std::function<std::string()> metrics_source;  // the other stages' lines for /metrics
  std::function<std::vector<std::pair<std::string, double>>()> stats_source;
  std::function<double()> render_progress_source;
  std::function<std::optional<proto::SceneSummary::Recording>()> recording_source;
  std::function<std::optional<Error>(bool start, const std::string& by)> record_handler;
  double scene_changed_s = 0;  // steady clock of the last new scene version (BroadcastScene)
  double clients_sent_s = 0;   // steady clock of the last BroadcastClients
  // Observers locked to a trainer's view (PushView with lock): who, and what they were sent.
  struct ClassLock {
    uint64_t from_session = 0;
    std::string from_name, text;
  };
  std::optional<ClassLock> lock;
  std::function<std::optional<Error>(const proto::Playback&, const std::string& by)>
      playback_handler;
  std::function<std::optional<Error>(const proto::Telemetry&)> telemetry_handler;
  // Rates for the scene message: totals one second ago, and when.
  std::vector<std::pair<std::string, double>> rate_base, rates;
  double rate_base_s = 0;

  void UpdateRates() {
    const double now = SteadySeconds();
    if (now - rate_base_s < 1.0) return;
    std::vector<std::pair<std::string, double>> totals =
        stats_source ? stats_source() : std::vector<std::pair<std::string, double>>{};
    totals.emplace_back("frames_sent", static_cast<double>(stats.frames_sent.load()));
    totals.emplace_back("bytes_sent", static_cast<double>(stats.bytes_sent.load()));
    rates.clear();
    if (rate_base.size() == totals.size()) {
      for (size_t i = 0; i < totals.size(); ++i) {
        rates.emplace_back(totals[i].first + "_per_s",
                           (totals[i].second - rate_base[i].second) / (now - rate_base_s));
      }
    }
    rates.emplace_back("clients_dropped_slow",
                       static_cast<double>(stats.clients_dropped_slow.load()));
    rate_base = std::move(totals);
    rate_base_s = now;
  }

  const std::string& TokenFor(proto::Role role) const {
    switch (role) {
      case proto::Role::kPilot:
        return options.pilot_token;
      case proto::Role::kTrainer:
        return options.trainer_token;
      case proto::Role::kObserver:
        return options.observer_token;
    }
    return options.observer_token;
  }

  static Impl* From(lws* wsi) { return static_cast<Impl*>(lws_context_user(lws_get_context(wsi))); }

  static int Callback(lws* wsi, lws_callback_reasons reason, void* user, void* in, size_t len) {
    auto* pss = static_cast<PerSession*>(user);
    switch (reason) {
      case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION:
        return From(wsi)->Filter(wsi);
      case LWS_CALLBACK_ESTABLISHED:
        return From(wsi)->Open(wsi, pss);
      case LWS_CALLBACK_CLOSED:
        From(wsi)->Closed(pss);
        return 0;
      case LWS_CALLBACK_RECEIVE:
        return pss->conn ? From(wsi)->Receive(wsi, pss->conn, in, len) : -1;
      case LWS_CALLBACK_SERVER_WRITEABLE:
        return pss->conn ? From(wsi)->Writeable(wsi, pss->conn) : -1;
      case LWS_CALLBACK_EVENT_WAIT_CANCELLED:
        if (lws_get_context(wsi) && lws_context_user(lws_get_context(wsi))) From(wsi)->OnWake();
        return 0;
      case LWS_CALLBACK_HTTP:
        return From(wsi)->Http(wsi, pss, static_cast<const char*>(in));
      case LWS_CALLBACK_HTTP_WRITEABLE:
        return HttpWrite(wsi, pss);
      case LWS_CALLBACK_HTTP_DROP_PROTOCOL:
        if (pss) {
          delete pss->body;
          pss->body = nullptr;
        }
        break;
      default:
        break;
    }
    return lws_callback_http_dummy(wsi, reason, user, in, len);
  }

  int Filter(lws* wsi) {
    char uri[64] = {0};
    if (lws_hdr_copy(wsi, uri, sizeof(uri), WSI_TOKEN_GET_URI) < 0 ||
        std::strcmp(uri, "/ws") != 0) {
      return 1;  // WebSockets only at /ws
    }
    return 0;
  }

  // A header's value ("" when absent), at most 255 bytes.
  static std::string Header(lws* wsi, lws_token_indexes token) {
    char value[256] = {0};
    if (lws_hdr_total_length(wsi, token) <= 0 || lws_hdr_copy(wsi, value, sizeof(value), token) < 0)
      return "";
    return value;
  }

  // Closes `wsi` with `reason` (a policy violation the client sees as the close reason).
  static void CloseWith(lws* wsi, Connection* c, const std::string& reason) {
    if (c) c->closing = true;
    lws_close_reason(wsi, LWS_CLOSE_STATUS_POLICY_VIOLATION,
                     reinterpret_cast<unsigned char*>(const_cast<char*>(reason.data())),
                     std::min<size_t>(reason.size(), 120));
    lws_callback_on_writable(wsi);
  }

  // The upgrade, accepted or refused with a reason: its Origin (browsers), then a slot.
  int Open(lws* wsi, PerSession* pss) {
    char peer[64] = {0};
    lws_get_peer_simple(wsi, peer, sizeof(peer));
    const std::string origin = Header(wsi, WSI_TOKEN_ORIGIN);
    std::string refusal;
    if (!OriginAllowed(origin, Header(wsi, WSI_TOKEN_HOST), options.admission.allowed_origins))
      refusal = "origin " + Sanitized(origin) + " is not allowed (see --allow-origin)";
    pss->conn = new Connection();
    pss->conn->address = peer;
    pss->conn->session_id = sessions->Add();
    if (refusal.empty()) {
      const Admission::Decision d =
          admission->Connect(pss->conn->session_id, peer, SteadySeconds());
      if (d.evict) {
        if (const auto it = wsi_by_session.find(d.evict); it != wsi_by_session.end()) {
          auto* other = static_cast<PerSession*>(lws_wsi_user(it->second));
          CloseWith(it->second, other ? other->conn : nullptr,
                    "closed to make room: no hello yet and the server is full");
        }
        admission->Closed(d.evict);  // its slot is given now, not when its close completes
      }
      if (!d.accept) refusal = d.reason;
    }
    wsi_by_session[pss->conn->session_id] = wsi;
    if (!refusal.empty()) {
      stats.clients_refused++;
      lwsl_warn("refusing a WebSocket from %s: %s\n", peer, refusal.c_str());
      CloseWith(wsi, pss->conn, refusal);
    }
    return 0;
  }

  // Closes connections whose hello is overdue (from the 100 ms timer).
  void CloseSilent() {
    for (uint64_t id : admission->Overdue(SteadySeconds())) {
      admission->Closed(id);
      const auto it = wsi_by_session.find(id);
      if (it == wsi_by_session.end()) continue;
      auto* pss = static_cast<PerSession*>(lws_wsi_user(it->second));
      stats.clients_refused++;
      CloseWith(it->second, pss ? pss->conn : nullptr,
                "no hello within " + std::to_string(int(options.admission.hello_timeout_s)) + " s");
    }
  }

  void Closed(PerSession* pss) {
    if (!pss || !pss->conn) return;
    if (lock && lock->from_session == pss->conn->session_id) ReleaseLock();
    admission->Closed(pss->conn->session_id);
    sessions->Remove(pss->conn->session_id);
    wsi_by_session.erase(pss->conn->session_id);
    delete pss->conn;
    pss->conn = nullptr;
    stats.clients_closed++;
  }

  // Queues a text message; a client that lets too many pile up is closed (returns false).
  bool QueueText(lws* wsi, Connection* c, std::string text) {
    if (c->text_out.size() >= options.max_queued_text) {
      c->closing = true;
      static const char kReason[] = "flood: too many queued messages";
      lws_close_reason(wsi, LWS_CLOSE_STATUS_POLICY_VIOLATION,
                       reinterpret_cast<unsigned char*>(const_cast<char*>(kReason)),
                       sizeof(kReason) - 1);
      return false;
    }
    c->text_out.push_back(std::move(text));
    lws_callback_on_writable(wsi);
    return true;
  }

  bool SendError(lws* wsi, Connection* c, const Error& e) {
    stats.errors_sent++;
    return QueueText(wsi, c, proto::SerializeError(e));
  }

  int Receive(lws* wsi, Connection* c, void* in, size_t len) {
    if (c->closing) return -1;
    if (lws_is_first_fragment(wsi)) {
      c->rx.clear();
      c->rx_too_large = false;
      c->rx_binary = lws_frame_is_binary(wsi);
    }
    if (!c->rx_too_large) {
      if (c->rx.size() + len > proto::kMaxTextMessageBytes) {
        c->rx_too_large = true;  // keep reading the rest, but drop it
        c->rx.clear();
        c->rx.shrink_to_fit();
      } else {
        c->rx.append(static_cast<const char*>(in), len);
      }
    }
    if (!lws_is_final_fragment(wsi) || lws_remaining_packet_payload(wsi) > 0) return 0;
    // A flood gets the session closed: a token bucket of `max_messages_per_s`, with a burst of
    // twice that (a page dragging its camera sends 60 a second).
    const double now = SteadySeconds();
    c->bucket = std::min(2.0 * options.max_messages_per_s,
                         c->bucket + (now - c->bucket_s) * options.max_messages_per_s);
    c->bucket_s = now;
    if (c->bucket < 1.0) {
      static const char kReason[] = "flood: too many messages";
      lws_close_reason(wsi, LWS_CLOSE_STATUS_POLICY_VIOLATION,
                       reinterpret_cast<unsigned char*>(const_cast<char*>(kReason)),
                       sizeof(kReason) - 1);
      c->closing = true;
      return -1;
    }
    c->bucket -= 1.0;
    bool ok;
    if (c->rx_too_large) {
      ok = SendError(wsi, c,
                     {"too_large",
                      "message exceeds " + std::to_string(proto::kMaxTextMessageBytes) + " bytes"});
    } else if (c->rx_binary) {
      ok = SendError(wsi, c, {"bad_type", "binary messages are not accepted from clients"});
    } else {
      ok = Handle(wsi, c, c->rx);
    }
    c->rx.clear();
    return ok ? 0 : -1;
  }

  bool Handle(lws* wsi, Connection* c, const std::string& text) {
    const uint64_t received_ns = WallClockNs();
    auto parsed = proto::ParseClientMessage(text, options.limits);
    if (!parsed.ok()) return SendError(wsi, c, parsed.error());
    const proto::ClientMessage& msg = parsed.value();
    if (const auto* hello = std::get_if<proto::Hello>(&msg)) {
      const std::string& needed = TokenFor(hello->role);
      if (!needed.empty()) {
        const double now = SteadySeconds();
        if (const auto left = admission->LockedOut(c->address, now)) {
          return SendError(
              wsi, c,
              {"forbidden", "too many wrong tokens from " + c->address + "; try again in " +
                                std::to_string(static_cast<int>(*left) + 1) + " s"});
        }
        if (!TokensEqual(hello->token.value_or(""), needed)) {
          admission->TokenFailed(c->address, now);
          return SendError(wsi, c,
                           {"forbidden", std::string("role '") + proto::RoleName(hello->role) +
                                             "' needs its token (the server prints its URL "
                                             "at start; --tokens FILE or EGOEXO_PILOT_TOKEN / "
                                             "EGOEXO_TRAINER_TOKEN keep it across restarts)"});
        }
      }
      const Admission::Decision slot = admission->Hello(c->session_id, hello->role);
      if (!slot.accept) {
        stats.clients_refused++;
        CloseWith(wsi, c, slot.reason);
        return true;
      }
      c->said_hello = true;
      c->role = hello->role;
      c->name = Sanitized(hello->name);
      sessions->SetRole(c->session_id, c->role);
      // The name as the client sent it could forge log lines: printable ASCII only.
      lwsl_user("session %llu: hello from '%s' as %s (%s)\n",
                static_cast<unsigned long long>(c->session_id), Sanitized(hello->name).c_str(),
                proto::RoleName(hello->role), c->address.c_str());
      if (!QueueText(wsi, c,
                     proto::SerializeWelcome(c->session_id, c->role, LimitsFor(c->role),
                                             static_cast<bool>(telemetry_handler),
                                             record_handler && c->role != proto::Role::kObserver)))
        return false;
      // A class locked to the trainer's view: a late observer joins it.
      if (lock && c->role == proto::Role::kObserver && !QueueText(wsi, c, lock->text)) return false;
      return SendSceneIfNew(wsi, c);
    }
    if (const auto* ping = std::get_if<proto::Ping>(&msg)) {
      return QueueText(wsi, c, proto::SerializePong(ping->t, WallClockNs()));
    }
    if (!c->said_hello) return SendError(wsi, c, {"bad_state", "send 'hello' first"});
    if (const auto* push = std::get_if<proto::PushView>(&msg)) return PushView(wsi, c, *push);
    if (const auto* record = std::get_if<proto::Record>(&msg)) {
      if (c->role == proto::Role::kObserver)
        return SendError(wsi, c, {"not_allowed", "only a pilot or a trainer may record"});
      if (!record_handler)
        return SendError(wsi, c,
                         {"unsupported", "this server does not record (a replay is a recording)"});
      if (const auto error = record_handler(record->start, WhoIs(*c)))
        return SendError(wsi, c, *error);
      scene_json_version = 0;  // every client sees REC (or its end) with the next scene message
      return true;
    }
    if (std::holds_alternative<proto::Playback>(msg)) {
      if (c->role == proto::Role::kObserver) {
        return SendError(wsi, c, {"not_allowed", "only a pilot or a trainer may control playback"});
      }
      if (!playback_handler) {
        return SendError(
            wsi, c,
            {"unsupported", "this dive is live: playback controls recorded dives (--replay DIR)"});
      }
      if (const auto error = playback_handler(std::get<proto::Playback>(msg), WhoIs(*c)))
        return SendError(wsi, c, *error);
      return true;
    }
    if (const auto* t = std::get_if<proto::Telemetry>(&msg)) {
      if (c->role != proto::Role::kPilot)
        return SendError(wsi, c, {"not_allowed", "only the pilot sends the vehicle's telemetry"});
      if (!telemetry_handler) {
        return SendError(wsi, c,
                         {"unsupported",
                          "this server takes no telemetry from the page (start it with "
                          "--telemetry page)"});
      }
      if (const auto error = telemetry_handler(*t)) return SendError(wsi, c, *error);
      return true;
    }
    const auto& view = std::get<proto::View>(msg);
    if (lock && c->role == proto::Role::kObserver &&
        !(view.mode == proto::ViewMode::kFollow &&
          view.follow_session == std::to_string(lock->from_session))) {
      return SendError(
          wsi, c,
          {"not_allowed", "the trainer (" + lock->from_name +
                              ") has locked observers to their view: follow "
                              "session " +
                              std::to_string(lock->from_session) + " until they release it"});
    }
    if (view.mode == proto::ViewMode::kFollow &&
        !sessions->CanFollow(c->session_id, view.follow_session.value_or("pilot"))) {
      return SendError(wsi, c,
                       {"not_found", "no session '" + view.follow_session.value_or("pilot") +
                                         "' to follow: give a connected client's session "
                                         "id or 'pilot' (followers cannot be followed)"});
    }
    const proto::ViewLimits& limits = LimitsFor(c->role);
    if (!sessions->SetView(c->session_id,
                           c->role == proto::Role::kObserver ? CappedView(view, limits) : view,
                           received_ns, limits.max_cameras)) {
      return SendError(wsi, c,
                       {"busy", std::string(proto::RoleName(c->role)) + "s hold all " +
                                    std::to_string(limits.max_cameras) +
                                    " cameras the server renders for them: follow the pilot "
                                    "(mode 'follow') or another client, or watch the camera "
                                    "(mode 'ego'); a camera frees when its client leaves or "
                                    "stops using it"});
    }
    return true;
  }

  const proto::ViewLimits& LimitsFor(proto::Role role) const {
    return role == proto::Role::kObserver ? options.observer_limits : options.limits;
  }

  bool WriteText(lws* wsi, Connection* c, const std::string& text) {
    c->tx.resize(LWS_PRE + text.size());
    std::memcpy(c->tx.data() + LWS_PRE, text.data(), text.size());
    return lws_write(wsi, c->tx.data() + LWS_PRE, text.size(), LWS_WRITE_TEXT) >=
           static_cast<int>(text.size());
  }

  bool WriteFrame(lws* wsi, Connection* c, const OutgoingFrame& out) {
    const EncodedFrame& f = *out.frame;
    proto::FrameHeader h;
    h.seq = out.seq;
    h.mode = f.mode;
    h.quality = static_cast<uint8_t>(f.quality);
    h.frame_number = out.frame_number;
    h.scene_version = f.scene_version;
    h.capture_time_ns = f.capture_time_ns;
    h.flags = f.flags;
    if (f.camera) {
      h.flags |= proto::kFrameFlagCamera;
      h.camera = *f.camera;
    }
    h.view_received_ns = out.view_received_ns;
    h.sent_ns = out.sent_ns;
    h.render_ms = f.render_ms;
    h.encode_ms = f.encode_ms;
    h.width = static_cast<uint16_t>(f.width);
    h.height = static_cast<uint16_t>(f.height);
    h.jpeg_bytes = static_cast<uint32_t>(f.jpeg.size());
    // The header carries per-session fields, so each session gets its own copy of the bytes.
    const size_t n = proto::kFrameHeaderBytes + f.jpeg.size();
    c->tx.resize(LWS_PRE + n);
    proto::SerializeFrameHeader(h, c->tx.data() + LWS_PRE);
    std::memcpy(c->tx.data() + LWS_PRE + proto::kFrameHeaderBytes, f.jpeg.data(), f.jpeg.size());
    if (lws_write(wsi, c->tx.data() + LWS_PRE, n, LWS_WRITE_BINARY) < static_cast<int>(n)) {
      return false;
    }
    stats.frames_sent++;
    stats.bytes_sent += n;
    return true;
  }

  // One message per writeable callback (lws's rule): replies first, then the scene, then a frame.
  int Writeable(lws* wsi, Connection* c) {
    if (c->closing) return -1;
    bool ok = true;
    bool wrote_text = true;
    if (!c->text_out.empty()) {
      ok = WriteText(wsi, c, c->text_out.front());
      c->text_out.pop_front();
    } else if (c->scene_pending) {
      c->scene_pending = false;
      if (c->trajectory_epoch != scene_trajectory_epoch) {
        // The path was replaced: send it whole (start 0 replaces what the client has).
        c->trajectory_epoch = scene_trajectory_epoch;
        c->trajectory_sent = 0;
      }
      std::string text = scene_json;
      const uint64_t past_version = scene_past ? scene_past->version : 0;
      if (c->past_version != past_version) {
        // The earlier maps' paths changed (a map ended and was placed): send them whole.
        c->past_version = past_version;
        std::vector<std::vector<std::array<double, 3>>> paths;
        if (scene_past)
          for (const auto& m : scene_past->maps) paths.push_back(m.path);
        text = proto::WithPastPaths(text, paths);
      }
      if (scene_bookmarks && c->bookmarks_version != scene_bookmarks->version) {
        c->bookmarks_version = scene_bookmarks->version;
        text = proto::WithBookmarks(text, scene_bookmarks->list);
      }
      if (scene_trajectory && scene_trajectory->size() > c->trajectory_sent) {
        text = proto::WithTrajectory(text, c->trajectory_sent, *scene_trajectory);
        c->trajectory_sent = scene_trajectory->size();
      }
      ok = WriteText(wsi, c, text);
    } else if (QueuedBytes(wsi) > options.max_queued_bytes) {
      // The client is not keeping up: leave the frame in its slot (newer ones replace it, and no
      // new one is rendered meanwhile); the backpressure timer looks again.
      c->throttled = true;
      wrote_text = false;
    } else if (auto out = sessions->TakeFrame(c->session_id)) {
      ok = WriteFrame(wsi, c, *out);
      wrote_text = false;
    } else {
      wrote_text = false;
    }
    if (!ok) return -1;
    // After a text message, come back: more text, or a frame that arrived meanwhile (its wake-up
    // may have been spent on this callback), may be waiting.
    if (wrote_text || !c->text_out.empty() || c->scene_pending) lws_callback_on_writable(wsi);
    return 0;
  }

  void OnWake() {
    for (uint64_t id : sessions->SessionsWithFrames()) {
      auto it = wsi_by_session.find(id);
      if (it != wsi_by_session.end()) lws_callback_on_writable(it->second);
    }
  }

  bool SendSceneIfNew(lws* wsi, Connection* c) {
    if (!c->said_hello || scene_json_version == 0 || c->scene_version_sent == scene_json_version) {
      return true;
    }
    c->scene_version_sent = scene_json_version;
    c->scene_pending = true;
    lws_callback_on_writable(wsi);
    return true;
  }

  // Bytes written to the socket that the client has not yet taken (the kernel's send queue).
  static int QueuedBytes(lws* wsi) {
    int queued = 0;
    const int fd = lws_get_socket_fd(wsi);
    if (fd < 0 || ioctl(fd, TIOCOUTQ, &queued) != 0) return 0;
    return queued;
  }

  // Backpressure, every 100 ms: a throttled client that caught up gets its frame; one that has
  // taken nothing for `max_stall_s` is closed, so that it holds no frames and costs no one
  // anything (docs/ARCHITECTURE.md: a client that stops reading is dropped; nobody else notices).
  void CheckBackpressure() {
    const double now = SteadySeconds();
    for (auto& [id, wsi] : wsi_by_session) {
      auto* pss = static_cast<PerSession*>(lws_wsi_user(wsi));
      if (!pss || !pss->conn || pss->conn->closing) continue;
      Connection* c = pss->conn;
      const bool backed_up = QueuedBytes(wsi) > options.max_queued_bytes ||
                             lws_send_pipe_choked(wsi) || lws_partial_buffered(wsi);
      if (backed_up) {
        if (c->stalled_since_s == 0) c->stalled_since_s = now;
        if (now - c->stalled_since_s > options.max_stall_s) {
          lwsl_warn("session %llu stopped reading for %.0f s: closing it\n",
                    static_cast<unsigned long long>(id), now - c->stalled_since_s);
          c->closing = true;
          stats.clients_dropped_slow++;
          lws_set_timeout(wsi, PENDING_TIMEOUT_CLOSE_SEND, LWS_TO_KILL_ASYNC);
        }
      } else {
        c->stalled_since_s = 0;
        if (c->throttled) {
          c->throttled = false;
          lws_callback_on_writable(wsi);
        }
      }
    }
  }

  static void OnSceneTimer(lws_sorted_usec_list_t* sul) {
    Impl* self = reinterpret_cast<Timer*>(sul)->self;
    self->CheckBackpressure();
    self->CloseSilent();
    self->BroadcastScene();
    self->BroadcastClients();
    lws_sul_schedule(self->context, 0, &self->scene_timer.sul, OnSceneTimer,
                     static_cast<lws_usec_t>(1e6 / self->options.scene_json_hz));
  }

  void BroadcastScene() {
    const auto state = scene->Get();
    if (!state || state->version == scene_json_version) return;
    scene_changed_s = SteadySeconds();
    UpdateRates();
    proto::SceneSummary summary =
        SummarizeScene(*state, static_cast<int>(wsi_by_session.size()), rates, options.clearance_m);
    if (recording_source) summary.recording = recording_source();
    scene_json = proto::SerializeScene(summary);
    scene_trajectory = state->trajectory;
    scene_trajectory_epoch = state->trajectory_epoch;
    scene_past = state->past_maps;
    scene_bookmarks = state->playback ? state->playback->bookmarks : nullptr;
    scene_json_version = state->version;
    for (auto& [id, wsi] : wsi_by_session) {
      auto* pss = static_cast<PerSession*>(lws_wsi_user(wsi));
      if (pss && pss->conn) SendSceneIfNew(wsi, pss->conn);
    }
  }

  // "Bring everyone to my view" (issue 23): a trainer's current view to every observer, and with
  // `lock` observers may only follow the trainer until it releases them or leaves.
  bool PushView(lws* wsi, Connection* c, const proto::PushView& push) {
    if (c->role != proto::Role::kTrainer)
      return SendError(wsi, c, {"not_allowed", "only a trainer brings everyone to their view"});
    if (push.release) {
      if (lock && lock->from_session == c->session_id) ReleaseLock();
      return true;
    }
    const std::optional<proto::View> view = sessions->ViewOf(c->session_id);
    if (!view || view->mode == proto::ViewMode::kFollow) {
      return SendError(wsi, c,
                       {"bad_state",
                        "send a view of your own first (not a follow): that is "
                        "the view everyone is brought to"});
    }
    const std::string text = proto::SerializePushedView(c->session_id, c->name, push.lock, *view);
    if (push.lock) {
      lock = ClassLock{c->session_id, c->name, text};
    } else if (lock && lock->from_session == c->session_id) {
      lock.reset();  // pushed again without a lock: the class is free
    }
    ForEachObserver([&](lws* owsi, Connection* o) { QueueText(owsi, o, text); });
    lwsl_user("session %llu: the trainer brought the observers to its view%s\n",
              static_cast<unsigned long long>(c->session_id), push.lock ? " (locked)" : "");
    return true;
  }

  void ReleaseLock() {
    const std::string text = proto::SerializeViewReleased(lock->from_session);
    lock.reset();
    ForEachObserver([&](lws* owsi, Connection* o) { QueueText(owsi, o, text); });
  }

  template <typename F>
  void ForEachObserver(F&& f) {
    for (const auto& [id, owsi] : wsi_by_session) {
      auto* pss = static_cast<PerSession*>(lws_wsi_user(owsi));
      if (pss && pss->conn && pss->conn->said_hello && pss->conn->role == proto::Role::kObserver)
        f(owsi, pss->conn);
    }
  }

  // Who is connected, to pilots and trainers when it changed (issue 23), at most 2 Hz.
  void BroadcastClients() {
    const double now = SteadySeconds();
    if (now - clients_sent_s < 0.5) return;
    clients_sent_s = now;
    const auto views = sessions->Views();
    std::vector<proto::ClientInfo> list;
    for (const auto& [id, wsi] : wsi_by_session) {
      auto* pss = static_cast<PerSession*>(lws_wsi_user(wsi));
      if (!pss || !pss->conn || !pss->conn->said_hello) continue;
      proto::ClientInfo info{id, pss->conn->name, pss->conn->role, std::nullopt, ""};
      if (const auto it = views.find(id); it != views.end()) {
        info.mode = it->second.mode;
        info.follows = it->second.follows;
      }
      list.push_back(std::move(info));
    }
    std::sort(list.begin(), list.end(),
              [](const auto& a, const auto& b) { return a.session < b.session; });
    const std::string text = proto::SerializeClients(list);
    for (const auto& [id, wsi] : wsi_by_session) {
      auto* pss = static_cast<PerSession*>(lws_wsi_user(wsi));
      if (!pss || !pss->conn) continue;
      Connection* c = pss->conn;
      if (!c->said_hello || c->role == proto::Role::kObserver || c->clients_sent == text) continue;
      c->clients_sent = text;
      QueueText(wsi, c, text);
    }
  }

  // /metrics: the network's counters, then the other stages'.
  std::string Metrics() const {
    const auto state = scene->Get();
    PrometheusText out;
    out.Add("egoexo_clients", "gauge", "Connected WebSocket clients.",
            static_cast<double>(wsi_by_session.size()))
        .Add("egoexo_frames_sent_total", "counter", "Binary frames written to clients.",
             static_cast<double>(stats.frames_sent.load()))
        .Add("egoexo_bytes_sent_total", "counter", "Bytes of binary frames written to clients.",
             static_cast<double>(stats.bytes_sent.load()))
        .Add("egoexo_errors_sent_total", "counter", "Error messages sent to clients.",
             static_cast<double>(stats.errors_sent.load()))
        .Add("egoexo_clients_closed_total", "counter", "WebSocket connections closed.",
             static_cast<double>(stats.clients_closed.load()))
        .Add("egoexo_clients_dropped_slow_total", "counter",
             "Clients closed because they stopped reading.",
             static_cast<double>(stats.clients_dropped_slow.load()))
        .Add("egoexo_clients_refused_total", "counter",
             "WebSocket clients refused or closed by the admission rules (server full, observer "
             "slots full, origin, no hello in time).",
             static_cast<double>(stats.clients_refused.load()))
        .Add("egoexo_scene_version", "gauge", "Version of the newest scene snapshot.",
             state ? static_cast<double>(state->version) : 0.0);
    if (metrics_source) out.Append(metrics_source());
    return out.str();
  }

  // The request's method's URI ("" when it is not that method).
  static std::string Uri(lws* wsi, lws_token_indexes method) {
    char uri[128] = {0};
    if (lws_hdr_total_length(wsi, method) <= 0 || lws_hdr_copy(wsi, uri, sizeof(uri), method) < 0)
      return "";
    return uri;
  }

  int Http(lws* wsi, PerSession* pss, const char* path) {
    // /healthz and /metrics (callback mounts) reach here, and whatever lws's file mounts do not
    // serve: another method, or a file that is not there. Those get 405 and 404 (issue 22: they
    // used to get 200 and the health JSON).
    (void)path;
    const std::string get = Uri(wsi, WSI_TOKEN_GET_URI), head = Uri(wsi, WSI_TOKEN_HEAD_URI);
    const std::string& uri = get.empty() ? head : get;
    if (uri.empty()) {
      return Respond(wsi, pss, HTTP_STATUS_METHOD_NOT_ALLOWED, "text/plain",
                     "method not allowed: this server answers GET and HEAD\n", false, true);
    }
    const bool head_only = get.empty();
    if (uri == "/metrics") {
      return Respond(wsi, pss, HTTP_STATUS_OK, "text/plain; version=0.0.4", Metrics(), head_only);
    }
    if (uri == "/healthz") {
      // Health that means something (issue 22): the render thread's progress (503 "stalled"
      // when it has not turned for max_render_stall_s: a render stuck, every view frozen) and
      // how long ago the scene last changed (a stopped input, or a paused replay).
      const auto state = scene->Get();
      HealthInputs in;
      in.render_s_since_progress = render_progress_source ? render_progress_source() : 0.0;
      in.clients = wsi_by_session.size();
      in.scene_version = state ? state->version : 0;
      in.frames_sent = stats.frames_sent.load();
      if (state) in.input_state = proto::ToString(state->tracking_state);
      in.scene_s_since_change = scene_changed_s > 0 ? SteadySeconds() - scene_changed_s : -1;
      const HealthReport report = MakeHealthReport(in, options.max_render_stall_s);
      return Respond(wsi, pss, report.http_status, "application/json", report.json, head_only);
    }
    return Respond(wsi, pss, HTTP_STATUS_NOT_FOUND, "text/plain",
                   "not found: " + Sanitized(uri) + "\n", head_only);
  }

  // Headers, then `body` from HttpWrite (none for HEAD: only its length is said).
  int Respond(lws* wsi, PerSession* pss, unsigned status, const char* type, std::string body,
              bool head_only, bool allow_header = false) {
    unsigned char headers[LWS_PRE + 512];
    unsigned char *p = headers + LWS_PRE, *end = headers + sizeof(headers) - 1;
    static const char kAllow[] = "GET, HEAD";
    if (lws_add_http_common_headers(wsi, status, type, body.size(), &p, end) ||
        lws_add_http_header_by_token(wsi, WSI_TOKEN_HTTP_CACHE_CONTROL,
                                     reinterpret_cast<const unsigned char*>("no-store"), 8, &p,
                                     end) ||
        (allow_header &&
         lws_add_http_header_by_token(wsi, WSI_TOKEN_HTTP_ALLOW,
                                      reinterpret_cast<const unsigned char*>(kAllow),
                                      sizeof(kAllow) - 1, &p, end)) ||
        lws_finalize_write_http_header(wsi, headers + LWS_PRE, &p, end)) {
      return 1;
    }
    if (head_only) return lws_http_transaction_completed(wsi) ? -1 : 0;
    pss->body = new std::string(std::move(body));
    pss->body_sent = 0;
    lws_callback_on_writable(wsi);
    return 0;
  }

  static int HttpWrite(lws* wsi, PerSession* pss) {
    if (!pss || !pss->body)
      return lws_callback_http_dummy(wsi, LWS_CALLBACK_HTTP_WRITEABLE, pss, nullptr, 0);
    std::vector<unsigned char> buf(LWS_PRE + pss->body->size());
    std::memcpy(buf.data() + LWS_PRE, pss->body->data(), pss->body->size());
    if (lws_write(wsi, buf.data() + LWS_PRE, pss->body->size(), LWS_WRITE_HTTP_FINAL) <
        static_cast<int>(pss->body->size())) {
      return 1;
    }
    delete pss->body;
    pss->body = nullptr;
    return lws_http_transaction_completed(wsi) ? -1 : 0;
  }
};

WebSocketServer::WebSocketServer(const NetworkOptions& options, SessionTable* sessions,
                                 const Snapshot<SceneState>* scene)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  if (options.port != 0) CheckCanListen(options.bind_address, options.port);
  Impl& s = *impl_;
  s.options = options;
  s.sessions = sessions;
  for (const proto::Role role :
       {proto::Role::kPilot, proto::Role::kTrainer, proto::Role::kObserver})
    sessions->SetRoleBandwidth(role, s.LimitsFor(role).max_mbit_s * 1e6 / 8);  // bytes/s
  s.scene = scene;
  s.admission = std::make_unique<Admission>(options.admission);

  s.protocols[0] = {"egoexo", Impl::Callback, sizeof(PerSession), 4096, 0, nullptr, 0};
  // Longest mount point wins in lws, so the order here only chains them.
  s.mounts[0].mountpoint = "/healthz";
  s.mounts[0].mountpoint_len = 8;
  s.mounts[0].origin = "egoexo";
  s.mounts[0].origin_protocol = LWSMPRO_CALLBACK;
  s.mounts[0].mount_next = &s.mounts[3];
  s.mounts[3].mountpoint = "/metrics";
  s.mounts[3].mountpoint_len = 8;
  s.mounts[3].origin = "egoexo";
  s.mounts[3].origin_protocol = LWSMPRO_CALLBACK;
  s.mounts[3].mount_next = &s.mounts[1];
  s.mounts[1].mountpoint = "/proto";
  s.mounts[1].mountpoint_len = 6;
  s.mounts[1].origin = s.options.proto_root.c_str();
  s.mounts[1].origin_protocol = LWSMPRO_FILE;
  s.mounts[1].mount_next = &s.mounts[2];
  s.mounts[2].mountpoint = "/";
  s.mounts[2].mountpoint_len = 1;
  s.mounts[2].origin = s.options.web_root.c_str();
  s.mounts[2].def = "index.html";
  s.mounts[2].origin_protocol = LWSMPRO_FILE;

  // Errors, warnings and our own session log lines; not lws's start-up notices.
  lws_set_log_level(LLL_ERR | LLL_WARN | LLL_USER, nullptr);
  // Keep-alive: a PING after 30 s without traffic, so that proxies (nginx closes idle sockets
  // after 60 s) keep the connection; a client silent for 75 s more is hung up.
  static const lws_retry_bo_t kKeepAlive = {nullptr, 0, 0, 30, 105, 0};
  lws_context_creation_info info{};
  info.retry_and_idle_policy = &kKeepAlive;
  info.port = options.port;
  info.iface = options.bind_address == "0.0.0.0" ? nullptr : s.options.bind_address.c_str();
  info.protocols = s.protocols;
  info.mounts = &s.mounts[0];
  info.user = &s;
  info.options = LWS_SERVER_OPTION_DISABLE_IPV6 | LWS_SERVER_OPTION_VALIDATE_UTF8;
  const bool tls = !options.tls_cert_path.empty();
  if (tls) {
    info.options |= LWS_SERVER_OPTION_DO_SSL_GLOBAL_INIT;
    info.ssl_cert_filepath = s.options.tls_cert_path.c_str();
    info.ssl_private_key_filepath = s.options.tls_key_path.c_str();
  }
  info.vhost_name = "egoexo";
  s.context = lws_create_context(&info);
  if (!s.context) {
    throw InputError(tls ? "cannot serve TLS with --tls-cert '" + options.tls_cert_path +
                               "' and --tls-key '" + options.tls_key_path +
                               "' (not a PEM certificate and its key?) on " + options.bind_address +
                               ":" + std::to_string(options.port)
                         : "cannot listen on " + options.bind_address + ":" +
                               std::to_string(options.port) + " (libwebsockets could not start)");
  }
  s.vhost = lws_get_vhost_by_name(s.context, "egoexo");
  s.port = s.vhost ? lws_get_vhost_listen_port(s.vhost) : -1;
  if (s.port <= 0) {
    lws_context_destroy(s.context);
    s.context = nullptr;
    throw InputError("cannot listen on " + options.bind_address + ":" +
                     std::to_string(options.port));
  }
  s.scene_timer.self = &s;
  lws_sul_schedule(s.context, 0, &s.scene_timer.sul, Impl::OnSceneTimer,
                   static_cast<lws_usec_t>(1e6 / options.scene_json_hz));
}

WebSocketServer::~WebSocketServer() {
  if (impl_->context) {
    lws_sul_cancel(&impl_->scene_timer.sul);
    lws_context_destroy(impl_->context);
  }
}

int WebSocketServer::port() const { return impl_->port; }

void WebSocketServer::Run(const std::atomic<bool>& stop) {
  while (!stop) {
    // Returns after activity or the next timer (the scene timer fires every 100 ms).
    if (lws_service(impl_->context, 0) < 0) break;
  }
}

void WebSocketServer::Wake() { lws_cancel_service(impl_->context); }

void WebSocketServer::SetMetricsSource(std::function<std::string()> source) {
  impl_->metrics_source = std::move(source);
}

void WebSocketServer::SetTelemetryHandler(
    std::function<std::optional<Error>(const proto::Telemetry&)> handler) {
  impl_->telemetry_handler = std::move(handler);
}

void WebSocketServer::SetRecordHandler(
    std::function<std::optional<Error>(bool start, const std::string& by)> handler) {
  impl_->record_handler = std::move(handler);
}

void WebSocketServer::SetPlaybackHandler(
    std::function<std::optional<Error>(const proto::Playback&, const std::string& by)> handler) {
  impl_->playback_handler = std::move(handler);
}

void WebSocketServer::SetRecordingSource(
    std::function<std::optional<proto::SceneSummary::Recording>()> recording_status) {
  impl_->recording_source = std::move(recording_status);
}

void WebSocketServer::SetRenderProgressSource(std::function<double()> seconds_since_progress) {
  impl_->render_progress_source = std::move(seconds_since_progress);
}

void WebSocketServer::SetStatsSource(
    std::function<std::vector<std::pair<std::string, double>>()> source) {
  impl_->stats_source = std::move(source);
}

const NetworkStats& WebSocketServer::stats() const { return impl_->stats; }

}  // namespace egoexo::server
