# The vehicle's telemetry (docs/TELEMETRY.md): a MAVLink v1/v2 decoder written from the message
# definitions, the tlog and CSV formats, time series interpolated to frame times, and ArduSub's
# attitude in the scene's frames. Uses common only.
add_library(egoexo_telemetry src/mavlink.cc src/attitude.cc src/telemetry_log.cc
  src/telemetry_files.cc src/mavlink_json.cc)
target_include_directories(egoexo_telemetry PUBLIC include)
target_link_libraries(egoexo_telemetry PUBLIC egoexo_common Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json)

add_executable(egoexo-telemetry tools/egoexo_telemetry.cc)
target_link_libraries(egoexo-telemetry PRIVATE egoexo_telemetry nlohmann_json::nlohmann_json)

egoexo_test(telemetry_test SOURCES tests/mavlink_test.cc tests/telemetry_log_test.cc
  tests/mavlink_json_test.cc
  LIBS egoexo_telemetry)
