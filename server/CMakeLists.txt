add_library(egoexo_server_lib STATIC
  src/session_table.cc src/resolution_budget.cc src/bookmarks.cc src/admission.cc src/health.cc src/tokens.cc src/terminal_qr.cc src/trailing_choice.cc src/frame_history.cc src/scene_source.cc src/source_options.cc src/demo_dive.cc src/ground_worker.cc src/input_dive.cc src/mavlink2rest.cc src/recording.cc src/mcap_writer.cc src/mcap_export.cc src/mcap_reader.cc src/mcap_recording.cc src/recording_control.cc src/replay_dive.cc src/render_service.cc src/ws_server.cc src/prometheus_text.cc src/scene_message.cc src/options.cc src/config_file.cc
  src/server.cc)
target_include_directories(egoexo_server_lib PUBLIC src)
target_compile_definitions(egoexo_server_lib PRIVATE EGOEXO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(egoexo_server_lib
  PUBLIC egoexo_pipeline egoexo_proto egoexo_renderer egoexo_sim egoexo_slam egoexo_ground
  egoexo_ground_slam
  PRIVATE PkgConfig::LWS nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc opencv_videoio
  opencv_objdetect)

add_executable(egoexo-server src/main.cc)
target_link_libraries(egoexo-server PRIVATE egoexo_server_lib)

# Recorded dives in other tools' formats (MCAP for Foxglove).
add_executable(egoexo-export tools/egoexo_export.cc)
target_link_libraries(egoexo-export PRIVATE egoexo_server_lib)

egoexo_test(server_test SOURCES tests/session_table_test.cc tests/resolution_budget_test.cc tests/bookmarks_test.cc tests/options_test.cc tests/recording_test.cc tests/recording_control_test.cc tests/render_service_test.cc tests/admission_test.cc tests/health_test.cc tests/tokens_test.cc tests/terminal_qr_test.cc tests/scene_message_test.cc tests/trailing_choice_test.cc
            tests/frame_history_test.cc tests/mcap_test.cc
            LIBS egoexo_server_lib nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc)
