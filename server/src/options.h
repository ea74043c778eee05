// Command-line options of egoexo-server. Every tunable has a default (commented) and is checked.
#pragma once

#include <string>

#include "demo_dive.h"
#include "egoexo/renderer/mesh_file.h"
#include "egoexo/renderer/renderer.h"
#include "input_dive.h"
#include "render_service.h"
#include "source_options.h"
#include "ws_server.h"

namespace egoexo::server {

struct ServerOptions {
  bool demo = true;        // --demo: the embedded synthetic dive (unless an input is given)
  InputOptions input;      // --images / --video, --calib, --fps, --poses, --realtime, ...
  std::string record_dir;  // --record DIR: keep the dive (recording.h) from the start
  std::string record_mcap;  // --record-mcap FILE: the same dive as MCAP, beside DIR (issue 25)
  // --recordings DIR: where the REC button of a pilot's or trainer's page records, a folder per
  // recording named by its UTC start time; empty (the default): $HOME/egoexo-recordings.
  std::string recordings_dir;
  // --qr ROLE: print that role's URL as a QR code (observer, trainer, pilot or none); auto, the
  // default: the observers' when stdout is a terminal and the server is reachable from others.
  std::string qr = "auto";
  std::string tokens_file;   // --tokens FILE: role tokens kept across restarts (tokens.h)
  std::string replay_dir;    // --replay DIR: serve a recorded dive
  NetworkOptions network;    // --bind, --port, --web-root, --max-clients
  RendererOptions renderer;  // --render-threads
  RenderServiceOptions render_service;  // --observer-render-share
  DemoOptions demo_options;             // --seed, --path, --camera-fps, --slam: the synthetic dive
  SourceOptions source;      // the camera mount, buffer and ground of every source (--config)
  std::string rov_model;     // --rov-model FILE; empty: the procedural vehicle
  MeshFileOptions rov_file;  // --rov-scale, and the config file's rov.rotate_deg
  int rov_points = 0;        // --rov-points N: EOB views draw N sampled points (paper: 10000)
                             // instead of the solid model; 0: the solid model
  std::string config_file;   // --config FILE (config_file.h)
  bool show_help = false;
  void Check() const;  // throws InputError
};

// Parses argv; throws InputError naming an unknown flag or a bad value.
ServerOptions ParseCommandLine(int argc, char** argv);
std::string UsageText();

}  // namespace egoexo::server
