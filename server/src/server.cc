#include "server.h"

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "egoexo/renderer/mesh_file.h"
#include "egoexo/renderer/procedural_rov.h"
#include "prometheus_text.h"
#include "recording.h"
#include "render_service.h"
#include "replay_dive.h"

namespace egoexo::server {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

// A token from the environment, or a fresh random one (printed at start so the pilot can use it).
std::string TokenFromEnvOrRandom(const char* variable, bool* generated) {
  if (const char* v = std::getenv(variable); v && *v) {
    *generated = false;
    return v;
  }
  std::random_device random;
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%08x%08x", random(), random());
  *generated = true;
  return buf;
}

}  // namespace

int RunServer(const ServerOptions& input_options) {
  ServerOptions options = input_options;
  bool pilot_generated = false, trainer_generated = false;
  options.network.pilot_token = TokenFromEnvOrRandom("EGOEXO_PILOT_TOKEN", &pilot_generated);
  options.network.trainer_token = TokenFromEnvOrRandom("EGOEXO_TRAINER_TOKEN", &trainer_generated);
  if (const char* v = std::getenv("EGOEXO_OBSERVER_TOKEN")) options.network.observer_token = v;
  Snapshot<SceneState> scene;  // scene source -> render + network threads
  WakeSignal render_wake;      // views, scene updates and freed frame slots wake the renderer
  SessionTable sessions(&render_wake);

  // Network thread (this one) owns every socket. Bound first, so a port in use fails at once.
  WebSocketServer network(options.network, &sessions, &scene);

  // Scene source: a recorded dive (its frames, SLAM and ground), or the synthetic one.
  // Declared before the sources: they feed it, so it must outlive them (also when unwinding).
  std::unique_ptr<Recorder> recorder;
  std::unique_ptr<DemoDive> demo;
  std::unique_ptr<InputDive> input;
  std::unique_ptr<ReplayDive> replay;
  CameraModel camera;
  std::string source;
  if (!options.replay_dir.empty()) {
    replay = std::make_unique<ReplayDive>(options.replay_dir, options.demo_options, &scene,
                                          &render_wake);
    source = replay->Describe();
    camera = replay->camera();
    network.SetPlaybackHandler(
        [&replay](const proto::Playback& request) { return replay->Control(request); });
  } else if (options.demo) {
    std::fprintf(stderr, "building the synthetic dive (seed %u, path %s)...\n",
                 options.demo_options.dive.world.seabed.seed,
                 options.demo_options.dive.path.c_str());
    demo = std::make_unique<DemoDive>(options.demo_options, &scene, &render_wake);
    camera = demo->camera();
    source = "the synthetic demo dive";
  } else {
    input = std::make_unique<InputDive>(options.input, options.demo_options, &scene, &render_wake);
    source = input->Describe();
    camera = input->camera();
  }
  std::fprintf(stderr, "input: %s\n", source.c_str());
  // Recording: every published state goes to the writer thread (a bounded queue).
  if (!options.record_dir.empty()) {
    recorder = std::make_unique<Recorder>(options.record_dir, source, camera);
    const auto observer = [&recorder](const std::shared_ptr<const SceneState>& state) {
      recorder->Submit(state);
    };
    if (demo) demo->SetObserver(observer);
    if (input) input->SetObserver(observer);
    recorder->Start();
    std::fprintf(stderr, "recording into %s\n", options.record_dir.c_str());
  }

  // The vehicle: a mesh file, or the procedural BlueROV2-like model.
  std::shared_ptr<const Mesh> rov_mesh =
      options.rov_model.empty()
          ? MakeProceduralRov().mesh
          : std::make_shared<const Mesh>(LoadMeshFile(options.rov_model, options.rov_file));

  // Renderer of the orbit views: the ROV as a moving instance; the render thread adds the fused
  // ground tiles and the trajectory as they come (what the pilot orbits is the reconstruction,
  // never the simulator's own world).
  // --renderer egl falls back to Embree, with the reason, if EGL cannot start.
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
  const std::string renderer_labels = "backend=\"" + renderer->name() + "\",device=\"" +
                                      PrometheusEscape(renderer->device()) + "\"";
  const int rov = renderer->AddMesh(rov_mesh, Isometry3::Identity(), Renderer::Motion::kMovable);

  // EOB views: the ROV drawn into the buffered past camera frames, by its own small renderer
  // (same backend as the orbit views).
  auto eob = std::make_unique<EobCompositor>(
      options.rov_points > 0
          ? std::make_shared<const Mesh>(SamplePointCloud(*rov_mesh, options.rov_points, 0.004f))
          : rov_mesh,
      renderer_options);

  // The render thread wakes the network thread when frames are ready.
  RenderService render(std::move(renderer), rov, std::move(eob), camera, &sessions, &scene,
                       &render_wake, [&network] { network.Wake(); });

  network.SetMetricsSource([&render, renderer_labels] {
    const RenderStats& s = render.stats();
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
        .Add("egoexo_renderer_info", "gauge", "The render backend.", 1, renderer_labels)
        .str();
  });
  network.SetStatsSource([&render, &scene, &input] {
    const auto state = scene.Get();
    std::vector<std::pair<std::string, double>> stats{
        {"renders", static_cast<double>(render.stats().renders.load())},
        {"camera_frames",
         state && state->camera ? static_cast<double>(state->camera->number) : 0.0},
    };
    // A live stream: frames that came, and those SLAM had no time for (dropped, newest wins).
    if (input && input->live()) {
      stats.emplace_back("input_frames", static_cast<double>(input->live()->received()));
      stats.emplace_back("input_dropped", static_cast<double>(input->live()->dropped()));
    }
    return stats;
  });
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGPIPE, SIG_IGN);
  if (demo) demo->Start();
  if (input) input->Start();
  if (replay) replay->Start();
  render.Start();
  std::printf("egoexo-server: serving the %s at http://%s:%d/\n",
              demo                   ? "demo dive"
              : replay               ? "replayed dive"
              : options.input.live() ? "live dive"
                                     : "recorded dive",
              options.network.bind_address == "0.0.0.0" ? "localhost"
                                                        : options.network.bind_address.c_str(),
              network.port());
  std::printf("  pilot:   http://%s:%d/?role=pilot&token=%s%s\n  trainer: token %s%s\n",
              options.network.bind_address == "0.0.0.0" ? "localhost"
                                                        : options.network.bind_address.c_str(),
              network.port(), options.network.pilot_token.c_str(),
              pilot_generated ? " (generated; set EGOEXO_PILOT_TOKEN to choose)" : "",
              options.network.trainer_token.c_str(),
              trainer_generated ? " (generated; set EGOEXO_TRAINER_TOKEN to choose)" : "");
  std::fflush(stdout);
  network.Run(g_stop);
  // The sources first (they feed the recorder), then the recorder (it writes what is queued).
  demo.reset();
  input.reset();
  replay.reset();
  if (recorder) {
    recorder.reset();
    std::fprintf(stderr, "egoexo-server: recording in %s closed\n", options.record_dir.c_str());
  }
  std::fprintf(stderr, "egoexo-server: stopping (%llu frames sent)\n",
               static_cast<unsigned long long>(network.stats().frames_sent.load()));
  return 0;
}

}  // namespace egoexo::server
