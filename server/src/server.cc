#include "server.h"

#include <csignal>
#include <cstdio>

#include "egoexo/renderer/mesh_file.h"
#include "egoexo/renderer/procedural_rov.h"
#include "render_service.h"

namespace egoexo::server {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

}  // namespace

int RunServer(const ServerOptions& options) {
  Snapshot<SceneState> scene;  // scene source -> render + network threads
  WakeSignal render_wake;      // views, scene updates and freed frame slots wake the renderer
  SessionTable sessions(&render_wake);

  // Network thread (this one) owns every socket. Bound first, so a port in use fails at once.
  WebSocketServer network(options.network, &sessions, &scene);

  // Scene source: the synthetic dive (SLAM and ground fusion join here in later stages).
  std::fprintf(stderr, "building the synthetic dive (seed %u, path %s)...\n",
               options.demo_options.dive.world.seabed.seed, options.demo_options.dive.path.c_str());
  DemoDive dive(options.demo_options, &scene, &render_wake);

  // The vehicle: a mesh file, or the procedural BlueROV2-like model.
  std::shared_ptr<const Mesh> rov_mesh =
      options.rov_model.empty()
          ? MakeProceduralRov().mesh
          : std::make_shared<const Mesh>(LoadMeshFile(options.rov_model, options.rov_file));

  // Renderer: the static world once, the ROV as a moving instance.
  auto renderer = CreateEmbreeRenderer(options.renderer);
  for (const auto& mesh : dive.world().meshes())
    renderer->AddMesh(mesh, Isometry3::Identity(), Renderer::Motion::kStatic);
  const int rov = renderer->AddMesh(rov_mesh, Isometry3::Identity(), Renderer::Motion::kMovable);

  // EOB views: the ROV drawn into the buffered past camera frames, by its own small tracer.
  auto eob = std::make_unique<EobCompositor>(
      options.rov_points > 0
          ? std::make_shared<const Mesh>(SamplePointCloud(*rov_mesh, options.rov_points, 0.004f))
          : rov_mesh,
      options.renderer);

  // The render thread wakes the network thread when frames are ready.
  RenderService render(std::move(renderer), rov, std::move(eob), dive.camera(), &sessions, &scene,
                       &render_wake, [&network] { network.Wake(); });

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGPIPE, SIG_IGN);
  dive.Start();
  render.Start();
  std::printf("egoexo-server: serving the demo dive at http://%s:%d/\n",
              options.network.bind_address == "0.0.0.0" ? "localhost"
                                                        : options.network.bind_address.c_str(),
              network.port());
  std::fflush(stdout);
  network.Run(g_stop);
  std::fprintf(stderr, "egoexo-server: stopping (%llu frames sent)\n",
               static_cast<unsigned long long>(network.stats().frames_sent.load()));
  return 0;
}

}  // namespace egoexo::server
