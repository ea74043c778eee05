// BlueOS's mavlink2rest WebSocket as a telemetry source (--mavlink2rest URL; docs/TELEMETRY.md):
// a libwebsockets client on its own thread, reconnecting every 2 s while the vehicle is away,
// whose JSON messages (telemetry/mavlink_json.h) feed the newest depth, attitude and range.
//
// Threading: construct and destroy on one thread; At() from the ingest thread.
#pragma once

#include <memory>
#include <string>

#include "egoexo/pipeline/telemetry_source.h"

namespace egoexo::server {

// `url`: ws://HOST[:PORT]/PATH (BlueOS: ws://blueos.local/mavlink2rest/ws/mavlink). Throws
// InputError for a URL it cannot use (wss: is not supported: BlueOS serves it on the vehicle's
// own network, unencrypted).
std::unique_ptr<pipeline::TelemetrySource> Mavlink2RestTelemetry(const std::string& url,
                                                                 uint8_t sysid);

}  // namespace egoexo::server
