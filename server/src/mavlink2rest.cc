#include "mavlink2rest.h"

#include <libwebsockets.h>

#include <atomic>
#include <cstdio>
#include <mutex>
#include <thread>

#include "egoexo/common/error.h"
#include "egoexo/common/time.h"
#include "egoexo/telemetry/mavlink_json.h"

namespace egoexo::server {
namespace {

constexpr size_t kMaxMessageBytes = 64 * 1024;
constexpr double kReconnect_s = 2.0;

class Client : public pipeline::TelemetrySource {
 public:
  Client(const std::string& url, uint8_t sysid)
      : url_(url), sysid_(sysid), latest_("mavlink2rest " + url) {
    const std::string scheme = "ws://";
    if (url.rfind(scheme, 0) != 0) {
      throw InputError("--mavlink2rest '" + url +
                       "': expected ws://HOST[:PORT]/PATH (BlueOS: "
                       "ws://blueos.local/mavlink2rest/ws/mavlink)");
    }
    const std::string rest = url.substr(scheme.size());
    const auto slash = rest.find('/');
    const std::string authority = rest.substr(0, slash);
    path_ = slash == std::string::npos ? "/" : rest.substr(slash);
    const auto colon = authority.rfind(':');
    host_ = authority.substr(0, colon);
    port_ = 80;
    if (colon != std::string::npos) {
      char* end = nullptr;
      const long port = std::strtol(authority.c_str() + colon + 1, &end, 10);
      if (*end || port < 1 || port > 65535)
        throw InputError("--mavlink2rest '" + url + "': the port must be in [1, 65535]");
      port_ = static_cast<int>(port);
    }
    if (host_.empty()) throw InputError("--mavlink2rest '" + url + "': no host");
    lws_set_log_level(LLL_ERR, nullptr);
    protocols_[0] = {"egoexo-mavlink2rest", &Client::Callback, 0, kMaxMessageBytes, 0, this, 0};
    protocols_[1] = {nullptr, nullptr, 0, 0, 0, nullptr, 0};
    lws_context_creation_info info{};
    info.port = CONTEXT_PORT_NO_LISTEN;
    info.protocols = protocols_;
    info.options = LWS_SERVER_OPTION_DISABLE_IPV6;
    context_ = lws_create_context(&info);
    if (!context_) throw InputError("--mavlink2rest: cannot create a WebSocket client");
    std::fprintf(stderr, "egoexo-server: mavlink2rest telemetry from %s\n", url.c_str());
    thread_ = std::thread([this] { Run(); });
  }

  ~Client() override {
    stop_ = true;
    lws_cancel_service(context_);
    if (thread_.joinable()) thread_.join();
    lws_context_destroy(context_);
  }

  pipeline::TelemetrySample At(double t) override { return latest_.At(t); }
  std::string Describe() const override { return "mavlink2rest telemetry from " + url_; }
  void AppendStats(std::vector<std::pair<std::string, double>>* stats) const override {
    stats->emplace_back("telemetry_frames", static_cast<double>(used_.load()));
    stats->emplace_back("telemetry_dropped", static_cast<double>(dropped_.load()));
  }

 private:
  // The client thread: connect, read, reconnect; nothing thrown escapes it.
  void Run() {
    double next_try_s = 0;
    while (!stop_) {
      if (!connected_ && !connecting_ && SteadySeconds() >= next_try_s) {
        Connect();
        next_try_s = SteadySeconds() + kReconnect_s;
      }
      lws_service(context_, 100);
    }
  }

  void Connect() {
    lws_client_connect_info i{};
    i.context = context_;
    i.address = host_.c_str();
    i.port = port_;
    i.path = path_.c_str();
    i.host = host_.c_str();
    i.origin = host_.c_str();
    i.protocol = nullptr;
    i.local_protocol_name = protocols_[0].name;
    i.userdata = this;
    connecting_ = true;
    if (!lws_client_connect_via_info(&i)) connecting_ = false;
  }

  void Receive(const char* data, size_t size, bool final) {
    if (message_.size() + size > kMaxMessageBytes) {
      ++dropped_;  // too large for any message we use: dropped whole
      overflow_ = true;
    } else if (!overflow_) {
      message_.append(data, size);
    }
    if (!final) return;
    if (!overflow_) {
      std::string why;
      if (const auto m = telemetry::FromMavlink2Rest(message_, sysid_, &why)) {
        latest_.Add(*m);
        ++used_;
      } else if (why != "unused") {
        ++dropped_;
      }
    }
    message_.clear();
    overflow_ = false;
  }

  static int Callback(lws* wsi, lws_callback_reasons reason, void* user, void* in, size_t len) {
    auto* self = static_cast<Client*>(lws_get_protocol(wsi) ? lws_get_protocol(wsi)->user : user);
    if (!self) return 0;
    switch (reason) {
      case LWS_CALLBACK_CLIENT_ESTABLISHED:
        self->connected_ = true;
        self->connecting_ = false;
        std::fprintf(stderr, "egoexo-server: mavlink2rest connected (%s)\n", self->url_.c_str());
        break;
      case LWS_CALLBACK_CLIENT_RECEIVE:
        self->Receive(static_cast<const char*>(in), len, lws_is_final_fragment(wsi));
        break;
      case LWS_CALLBACK_CLIENT_CONNECTION_ERROR:
        if (!self->told_error_) {
          std::fprintf(stderr, "egoexo-server: mavlink2rest %s: %s; retrying every %.0f s\n",
                       self->url_.c_str(), in ? static_cast<const char*>(in) : "cannot connect",
                       kReconnect_s);
          self->told_error_ = true;
        }
        self->connected_ = false;
        self->connecting_ = false;
        break;
      case LWS_CALLBACK_CLIENT_CLOSED:
        std::fprintf(stderr, "egoexo-server: mavlink2rest closed; reconnecting\n");
        self->connected_ = false;
        self->connecting_ = false;
        break;
      default:
        break;
    }
    return 0;
  }

  std::string url_, host_, path_;
  int port_ = 80;
  uint8_t sysid_;
  pipeline::LatestTelemetry latest_;
  lws_protocols protocols_[2];
  lws_context* context_ = nullptr;
  // Client thread only:
  bool connected_ = false, connecting_ = false, told_error_ = false, overflow_ = false;
  std::string message_;
  std::atomic<uint64_t> used_{0}, dropped_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace

std::unique_ptr<pipeline::TelemetrySource> Mavlink2RestTelemetry(const std::string& url,
                                                                 uint8_t sysid) {
  return std::make_unique<Client>(url, sysid);
}

}  // namespace egoexo::server
