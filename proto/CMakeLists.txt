add_library(egoexo_proto src/frame_header.cc src/messages.cc src/scene_states.cc)
target_include_directories(egoexo_proto PUBLIC include)
target_link_libraries(egoexo_proto PUBLIC egoexo_common PRIVATE nlohmann_json::nlohmann_json)

egoexo_test(proto_test SOURCES tests/frame_header_test.cc tests/messages_test.cc
  tests/scene_states_test.cc LIBS egoexo_proto nlohmann_json::nlohmann_json)
