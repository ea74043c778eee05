#include "server.h"

#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "egoexo/common/time.h"
#include "egoexo/renderer/mesh_file.h"
#include "egoexo/renderer/procedural_rov.h"
#include "prometheus_text.h"
#include "recording_control.h"
#include "render_service.h"
#include "scene_source.h"
#include "terminal_qr.h"
#include "tokens.h"

namespace egoexo::server {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

// --record DIR: every state the source publishes goes to the writer thread (a bounded queue).
// The recordings (issue 23): --record DIR from the start, and the pages' REC button into
// --recordings (default $HOME/egoexo-recordings). None for a replay: it is a recording already.
std::unique_ptr<RecordingControl> MakeRecordingControl(const ServerOptions& options,
                                                       SceneSource* source) {
  if (source->HasPlayback()) return nullptr;
  std::string recordings = options.recordings_dir;
  if (recordings.empty()) {
    const char* home = std::getenv("HOME");
    recordings = std::string(home && *home ? home : ".") + "/egoexo-recordings";
  }
  auto control =
      std::make_unique<RecordingControl>(recordings, source->Describe(), source->camera());
  source->SetObserver(
      [c = control.get()](const std::shared_ptr<const SceneState>& state) { c->Submit(state); });
  if (!options.record_dir.empty()) {
    // A folder that cannot be recorded into is a start-up error, as before the REC button.
    if (const auto error = control->Start(options.record_dir, "--record", options.record_mcap))
      throw InputError(error->message);
  }
  std::fprintf(stderr, "recordings from the page (REC): %s\n", recordings.c_str());
  return control;
}

// The render thread: the orbit renderer (the ROV as a moving instance; the render thread adds
// the fused ground tiles and the trajectory as they come: what the pilot orbits is the
// reconstruction, never the simulator's own world) and the EOB compositor, of one backend.
// --renderer egl falls back to Embree, with the reason, if EGL cannot start. `labels` gets the
// backend's Prometheus labels.
std::unique_ptr<RenderService> MakeRenderService(const ServerOptions& options,
                                                 const CameraModel& camera, SessionTable* sessions,
                                                 const Snapshot<SceneState>* scene,
                                                 WakeSignal* wake, std::function<void()> on_frames,
                                                 std::string* labels) {
  // The vehicle: a mesh file, or the procedural BlueROV2-like model.
  std::shared_ptr<const Mesh> rov_mesh =
      options.rov_model.empty()
          ? MakeProceduralRov().mesh
          : std::make_shared<const Mesh>(LoadMeshFile(options.rov_model, options.rov_file));
  RendererOptions renderer_options = options.renderer;
  std::string fallback_reason;
  auto renderer = CreateRenderer(renderer_options, &fallback_reason);
  if (!fallback_reason.empty()) {
    std::fprintf(stderr,
                 "egoexo-server: the EGL backend cannot start (%s); rendering with Embree\n",
                 fallback_reason.c_str());
    renderer_options.backend = RendererBackend::kEmbree;
  }
  std::fprintf(stderr, "renderer: %s (%s)\n", renderer->name().c_str(), renderer->device().c_str());
  *labels = "backend=\"" + renderer->name() + "\",device=\"" +
            PrometheusEscape(renderer->device()) + "\"";
  const int rov = renderer->AddMesh(rov_mesh, Isometry3::Identity(), Renderer::Motion::kMovable);
  // EOB views: the ROV drawn into the buffered past camera frames, by its own small renderer.
  auto eob = std::make_unique<EobCompositor>(
      options.rov_points > 0
          ? std::make_shared<const Mesh>(SamplePointCloud(*rov_mesh, options.rov_points, 0.004f))
          : rov_mesh,
      renderer_options);
  Eigen::AlignedBox3d box_body;
  for (const Eigen::Vector3f& p : rov_mesh->positions) box_body.extend(p.cast<double>());
  auto service =
      std::make_unique<RenderService>(std::move(renderer), rov, std::move(eob), camera, sessions,
                                      scene, wake, std::move(on_frames), options.render_service);
  service->SetVehicleBox(box_body);  // the trailing view's "auto" frame
  return service;
}

// /metrics lines of the render thread.
std::string RenderMetrics(const RenderStats& s, const std::string& labels) {
  return PrometheusText()
      .Add("egoexo_renders_total", "counter",
           "Distinct images rendered (shared by identical views).",
           static_cast<double>(s.renders.load()))
      .Add("egoexo_frames_delivered_total", "counter",
           "Frames handed to sessions (a shared render counts once per session).",
           static_cast<double>(s.frames.load()))
      .Add("egoexo_render_seconds_total", "counter", "Time spent rendering.",
           s.render_us.load() * 1e-6)
      .Add("egoexo_encode_seconds_total", "counter", "Time spent JPEG-encoding.",
           s.encode_us.load() * 1e-6)
      .Add("egoexo_observer_renders_postponed_total", "counter",
           "Observer views deferred because observers had used their share of render time.",
           static_cast<double>(s.observer_postponed.load()))
      .Add("egoexo_refused_poses_total", "counter",
           "Drawn scene versions whose vehicle pose no view could be drawn from (NaN, too far, "
           "not a rotation): shown without the vehicle.",
           static_cast<double>(s.refused_poses.load()))
      .Add("egoexo_render_cached_frames", "gauge",
           "Frames kept for identical views of the drawn scene (at most 64 orbit and 64 trailing).",
           static_cast<double>(s.cached_frames.load()))
      .Add("egoexo_render_cached_bytes", "gauge", "The memory the kept frames' JPEGs hold.",
           static_cast<double>(s.cached_bytes.load()))
      .Add("egoexo_render_load", "gauge",
           "The render thread's busy share of the last 0.5 s (dynamic resolution steps down above "
           "0.85).",
           s.load_permille.load() / 1000.0)
      .Add("egoexo_render_scale_observers", "gauge",
           "Each side's scale of observers' moving orbit views (1: full resolution).",
           s.observer_scale_permille.load() / 1000.0)
      .Add("egoexo_render_scale_priority", "gauge",
           "Each side's scale of the pilot's and trainer's moving orbit views.",
           s.priority_scale_permille.load() / 1000.0)
      .Add("egoexo_render_reduced_frames_total", "counter",
           "Orbit frames rendered with fewer pixels than asked (the view moved while the render "
           "thread was behind).",
           static_cast<double>(s.reduced_frames.load()))
      .Add("egoexo_render_cancelled_total", "counter",
           "Orbit renders abandoned between tiles because their view was replaced meanwhile.",
           static_cast<double>(s.cancelled_renders.load()))
      .Add("egoexo_renderer_info", "gauge", "The render backend.", 1, labels)
      .str();
}

// --qr ROLE: that role's URL as a QR code, for a phone to scan (students: the observers' page).
// A phone cannot reach 127.0.0.1, so the code names this machine's network address when the
// server listens on every interface, and is left out (with the reason) on loopback.
void PrintQr(const ServerOptions& options, const RoleTokens& tokens, const char* scheme, int port) {
  std::string role = options.qr;
  if (role == "auto") role = isatty(STDOUT_FILENO) ? "observer" : "none";
  if (role == "none") return;
  const std::string& bind = options.network.bind_address;
  if (bind.rfind("127.", 0) == 0) {
    if (options.qr != "auto")
      std::printf(
          "  (no QR code: the server listens on %s, which a phone cannot reach; "
          "--bind 0.0.0.0 serves the network)\n",
          bind.c_str());
    return;
  }
  const std::string host = bind == "0.0.0.0" ? FirstLanAddress() : bind;
  if (host.empty()) {
    std::printf("  (no QR code: this machine has no network address but loopback)\n");
    return;
  }
  std::string url = std::string(scheme) + "://" + host + ":" + std::to_string(port) + "/";
  if (role == "pilot") url += "?role=pilot&token=" + tokens.pilot;
  if (role == "trainer") url += "?role=trainer&token=" + tokens.trainer;
  if (role == "observer" && !tokens.observer.empty()) url += "?token=" + tokens.observer;
  const std::vector<std::string> lines = TerminalQr(url);
  if (lines.empty()) return;
  std::printf("  scan for the %s's page (%s):\n", role.c_str(), url.c_str());
  for (const std::string& line : lines) std::printf("    %s\n", line.c_str());
}

void PrintUrls(const ServerOptions& options, const RoleTokens& tokens, const char* kind, int port) {
  const char* host = options.network.bind_address == "0.0.0.0"
                         ? "localhost"
                         : options.network.bind_address.c_str();
  const char* scheme = options.network.tls_cert_path.empty() ? "http" : "https";
  // Where a role's token came from, and how to keep it across restarts.
  auto from = [&](const std::string& source, const char* variable) -> std::string {
    if (source == "generated")
      return std::string(" (generated; --tokens FILE or ") + variable + " keeps it)";
    if (source == "file")
      return " (" + options.tokens_file + (tokens.file_created ? ", new)" : ")");
    return "";
  };
  std::printf("egoexo-server: serving the %s at %s://%s:%d/\n", kind, scheme, host, port);
  std::printf("  pilot:    %s://%s:%d/?role=pilot&token=%s%s\n", scheme, host, port,
              tokens.pilot.c_str(), from(tokens.pilot_from, "EGOEXO_PILOT_TOKEN").c_str());
  std::printf("  trainer:  %s://%s:%d/?role=trainer&token=%s%s\n", scheme, host, port,
              tokens.trainer.c_str(), from(tokens.trainer_from, "EGOEXO_TRAINER_TOKEN").c_str());
  if (tokens.observer.empty()) {
    std::printf("  observer: %s://%s:%d/\n", scheme, host, port);
  } else {
    std::printf("  observer: %s://%s:%d/?token=%s\n", scheme, host, port, tokens.observer.c_str());
  }
  PrintQr(options, tokens, scheme, port);
  std::fflush(stdout);
}

}  // namespace

int RunServer(const ServerOptions& input_options) {
  ServerOptions options = input_options;
  const RoleTokens tokens = ChooseTokens(options.tokens_file);
  options.network.pilot_token = tokens.pilot;
  options.network.trainer_token = tokens.trainer;
  options.network.observer_token = tokens.observer;
  Snapshot<SceneState> scene;  // scene source -> render + network threads
  WakeSignal render_wake;      // views, scene updates and freed frame slots wake the renderer
  SessionTable sessions(&render_wake);

  // Network thread (this one) owns every socket. Bound first, so a port in use fails at once.
  WebSocketServer network(options.network, &sessions, &scene);

  // Scene source: a recorded dive, a file or live input, or the synthetic one. The recordings
  // are declared before it: the source feeds them, so they must outlive it (also when unwinding).
  std::unique_ptr<RecordingControl> recordings;
  std::unique_ptr<SceneSource> source = OpenSceneSource(options, &scene, &render_wake);
  std::fprintf(stderr, "input: %s\n", source->Describe().c_str());
  recordings = MakeRecordingControl(options, source.get());

  // Render thread: wakes the network thread when frames are ready.
  std::string renderer_labels;
  std::unique_ptr<RenderService> render = MakeRenderService(
      options, source->camera(), &sessions, &scene, &render_wake, [&network] { network.Wake(); },
      &renderer_labels);
  network.SetMetricsSource(
      [&render, renderer_labels] { return RenderMetrics(render->stats(), renderer_labels); });
  if (recordings) {
    network.SetRecordingSource(
        [r = recordings.get()]() -> std::optional<proto::SceneSummary::Recording> {
          return r->Status();
        });
    network.SetRecordHandler(
        [r = recordings.get()](bool start, const std::string& by) -> std::optional<Error> {
          if (start) return r->Start("", by);
          const Expected<std::string> stopped = r->Stop();
          if (!stopped.ok()) return stopped.error();
          std::fprintf(stderr, "egoexo-server: recording into %s stopped by %s\n",
                       stopped.value().c_str(), by.c_str());
          return std::nullopt;
        });
  }
  network.SetRenderProgressSource([&render] {
    const int64_t loop_us = render->stats().loop_us.load();
    return loop_us == 0 ? 0.0 : SteadySeconds() - loop_us * 1e-6;
  });
  network.SetStatsSource([&render, &scene, &source] {
    const auto state = scene.Get();
    std::vector<std::pair<std::string, double>> stats{
        {"renders", static_cast<double>(render->stats().renders.load())},
        {"camera_frames",
         state && state->camera ? static_cast<double>(state->camera->number) : 0.0},
    };
    source->AppendStats(&stats);
    return stats;
  });
  if (source->TakesPageTelemetry()) {
    network.SetTelemetryHandler(
        [&source](const proto::Telemetry& t) { return source->PushTelemetry(t); });
  }
  if (source->HasPlayback()) {
    network.SetPlaybackHandler([&source](const proto::Playback& request, const std::string& by) {
      return source->Control(request, by);
    });
  }

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGPIPE, SIG_IGN);
  // A file size limit (ulimit -f) makes a write fail with EFBIG, which the recorder reports and
  // survives, instead of ending the server.
  std::signal(SIGXFSZ, SIG_IGN);
  source->Start();
  render->Start();
  PrintUrls(options, tokens, source->Kind(), network.port());
  network.Run(g_stop);

  // The source first (it feeds the recorder), then the recorder (it writes what is queued).
  source.reset();
  recordings.reset();
  std::fprintf(stderr, "egoexo-server: stopping (%llu frames sent)\n",
               static_cast<unsigned long long>(network.stats().frames_sent.load()));
  return 0;
}

}  // namespace egoexo::server
