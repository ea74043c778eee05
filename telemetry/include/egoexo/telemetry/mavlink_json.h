// BlueOS's mavlink2rest JSON (docs/TELEMETRY.md "Inputs"): each WebSocket message is
// {"header": {"system_id", "component_id", "sequence"}, "message": {"type": "ATTITUDE", ...}} with
// the message's fields by their MAVLink names (a field named `type` is `mavtype`, as
// rust-mavlink writes it) and enums as {"type": "NAME"}. Untrusted text:
// everything is checked, nothing throws.
//
// Threading: pure functions, any thread.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "egoexo/telemetry/mavlink.h"

namespace egoexo::telemetry {

// The message in one mavlink2rest JSON text, when it is one this decoder uses (ATTITUDE,
// GLOBAL_POSITION_INT, VFR_HUD, SCALED_PRESSURE2, DISTANCE_SENSOR, RANGEFINDER) from system
// `sysid` (0: any). Otherwise nothing, and `why` (when given) says why: "bad_json",
// "other_system", "unused" (a message this decoder does not use), "bad_field".
std::optional<MavlinkMessage> FromMavlink2Rest(std::string_view text, uint8_t sysid,
                                               std::string* why = nullptr);

}  // namespace egoexo::telemetry
