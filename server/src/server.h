// RunServer: builds the pipeline of docs/ARCHITECTURE.md's data-flow diagram and serves until
// SIGINT/SIGTERM.
#pragma once

#include "options.h"

namespace egoexo::server {

// Runs on the calling thread, which becomes the network thread. Throws InputError for bad
// start-up input (a port in use, a missing web root). Returns the exit code.
int RunServer(const ServerOptions& options);

}  // namespace egoexo::server
