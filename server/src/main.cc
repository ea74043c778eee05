// egoexo-server: see --help, README.md and docs/ARCHITECTURE.md.
#include <cstdio>

#include "egoexo/common/error.h"
#include "options.h"
#include "server.h"

int main(int argc, char** argv) {
  try {
    const auto options = egoexo::server::ParseCommandLine(argc, argv);
    if (options.show_help) {
      std::fputs(egoexo::server::UsageText().c_str(), stdout);
      return 0;
    }
    return egoexo::server::RunServer(options);
  } catch (const egoexo::InputError& e) {
    std::fprintf(stderr, "egoexo-server: error: %s\n", e.what());
    return 2;
  }
}
